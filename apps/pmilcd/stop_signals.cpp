#include "stop_signals.hpp"

#include <signal.h>

namespace pmilcd {

namespace {
std::atomic<bool>* g_stop = nullptr;
std::atomic<int> g_signal{0};

extern "C" void on_stop_signal(int sig) {  // async-signal-safe: two lock-free stores
  int none = 0;
  (void)g_signal.compare_exchange_strong(none, sig, std::memory_order_relaxed);
  if (g_stop) g_stop->store(true, std::memory_order_relaxed);
}

// Default action "terminate" (or "core" for QUIT/XCPU) and sendable from outside the process.
constexpr int kStopSignals[] = {SIGHUP,  SIGINT,  SIGQUIT, SIGTERM, SIGUSR1,  SIGUSR2, SIGALRM,
                                SIGVTALRM, SIGPROF, SIGXCPU, SIGPWR, SIGIO, SIGSTKFLT};
}  // namespace

void install_stop_signals(std::atomic<bool>* stop) {
  static_assert(std::atomic<int>::is_always_lock_free && std::atomic<bool>::is_always_lock_free);
  g_stop = stop;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // reads/writes in the workers carry on; the loop's sleep restarts on EINTR anyway
  for (const int s : kStopSignals) sigaction(s, &sa, nullptr);
  for (int s = SIGRTMIN; s <= SIGRTMAX; ++s) sigaction(s, &sa, nullptr);  // default: terminate
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
  sigaction(SIGXFSZ, &ign, nullptr);
}

int stop_signal() noexcept { return g_signal.load(std::memory_order_relaxed); }

}  // namespace pmilcd
