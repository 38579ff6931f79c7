// pmilcd: the real-time pneumatic-muscle learning controller daemon (thin main).
// Exit codes: see src/daemon/include/pmilc/daemon/daemon.hpp (0 ok, 2 bad input, 3 realtime refused).
#include <CLI/CLI.hpp>
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <string>

#include "cli_parse.hpp"
#include "pmilc/daemon/daemon.hpp"

#ifndef PMILC_VERSION_STRING
#define PMILC_VERSION_STRING "unknown"
#endif

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }  // only sets the flag
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilcd: drives a pneumatic muscle at 1 kHz with a learning controller (RCILC by default),\n"
               "trial after trial; publishes LCM telemetry; persists the learned buffers. Stops on SIGINT/SIGTERM\n"
               "(safe pressure, buffers saved, summary line, exit 0) or after --trials N."};
  pmilc::daemon::RunOptions o;
  std::string backend, state_dir, url, link;
  long long trials = -1;
  int cpu = -2, priority = -1;
  app.add_option("--config", o.config_path, "daemon TOML file (configs/default.toml)")->required();
  app.add_option("--backend", backend, "sim (simulated PM) or hw (rig)")->check(CLI::IsMember({"sim", "hw"}));
  app.add_option("--trials", trials, "stop after N trials (default: daemon.trials; 0 = until a signal)")
      ->check(CLI::Range(0LL, 1000000000LL));
  app.add_option("--state-dir", state_dir, "directory of the state file (overrides persistence.dir)");
  app.add_option("--lcm-url", url, "LCM URL (overrides telemetry.url), e.g. udpm://239.255.76.67:7667?ttl=0");
  app.add_option("--link", link,
                 "hw backend on this link (overrides backend.hw.link, implies --backend hw): "
                 "unix:/path (pmilc-rig), socketcan:IF or lcm");
  app.add_flag("--fresh", o.fresh, "ignore any state file and learn from zero (a corrupted one is kept as *.corrupt-<time>)");
  app.add_flag("--realtime", o.realtime, "mlockall + SCHED_FIFO (+ --cpu): enforced unless realtime.policy = \"ignore\"");
  app.add_option("--cpu", cpu, "pin the RT thread to this CPU (with --realtime)")->check(CLI::Range(-1, 1023));
  app.add_option("--priority", priority, "SCHED_FIFO priority 1..90 (with --realtime)")->check(CLI::Range(1, 90));
  app.add_flag("--quiet", o.quiet, "no live table (the final summary line stays)");
  app.set_version_flag("--version", std::string("pmilcd ") + PMILC_VERSION_STRING);
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilcd")) return *rc;
  if (!backend.empty()) o.backend = backend;
  if (trials >= 0) o.trials = trials;
  if (!state_dir.empty()) o.state_dir = state_dir;
  if (!url.empty()) o.lcm_url = url;
  if (app.count("--link") > 0) o.link = link;  // an empty spec is refused by the daemon (exit 2)
  if (cpu != -2) o.cpu = cpu;
  if (priority != -1) o.priority = priority;

  // SIGINT/SIGTERM only set an atomic flag (async-signal-safe); the main thread polls it.
  // Whichever thread the kernel picks, nothing is lost: the RT thread's clock_nanosleep
  // restarts on EINTR towards the same absolute deadline.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  o.stop = &g_stop;
  return pmilc::daemon::run(o);
}
