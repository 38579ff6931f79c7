#include "pmilc/hw/relink.hpp"

#include <pthread.h>

#include <chrono>
#include <cstdio>
#include <exception>

namespace pmilc::hw {

Relinker::Relinker(TransportSettings s) : s_(std::move(s)) {
  s_.connect_timeout_s = 0.0;  // one connect attempt per back-off step
  s_.capture_path.clear();     // a --can-log capture ends at the first link loss (it would be truncated)
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-relink");
    run();
  });
}

Relinker::~Relinker() {
  {
    std::lock_guard<std::mutex> l(m_);
    stop_.store(true);
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  delete ready_.exchange(nullptr);
  delete retired_.exchange(nullptr);
}

void Relinker::run() {
  std::int64_t backoff = kFirstBackoffNs;
  std::uint64_t attempts = 0;
  std::chrono::steady_clock::time_point lost{};
  while (!stop_.load()) {
    delete retired_.exchange(nullptr, std::memory_order_acq_rel);  // before the next ready_: one slot suffices
    if (wanted_.load(std::memory_order_acquire) && ready_.load(std::memory_order_acquire) == nullptr) {
      if (attempts == 0) {
        lost = std::chrono::steady_clock::now();
        std::fprintf(stderr, "pmilcd: hw link %s went down; reconnecting (back-off %.0f ms doubling to %.0f ms)\n",
                     s_.link.c_str(), static_cast<double>(kFirstBackoffNs) * 1e-6, static_cast<double>(kMaxBackoffNs) * 1e-6);
      }
      ++attempts;
      try {
        std::unique_ptr<FrameTransport> t = open_transport(s_);
        const double down_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - lost).count();
        wanted_.store(false, std::memory_order_release);
        ready_.store(t.release(), std::memory_order_release);
        reconnects_.fetch_add(1, std::memory_order_relaxed);
        std::fprintf(stderr,
                     "pmilcd: hw link %s reconnected after %.2f s (%llu attempts); the supervisor stays tripped "
                     "until a reset finds the cause cleared\n",
                     s_.link.c_str(), down_s, static_cast<unsigned long long>(attempts));
        attempts = 0;
        backoff = kFirstBackoffNs;
      } catch (const std::exception&) {
        backoff = std::min(backoff * 2, kMaxBackoffNs);
      }
    }
    std::unique_lock<std::mutex> l(m_);
    cv_.wait_for(l, std::chrono::nanoseconds(attempts > 0 ? backoff : kFirstBackoffNs), [this] { return stop_.load(); });
  }
}

}  // namespace pmilc::hw
