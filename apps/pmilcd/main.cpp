// pmilcd: the real-time pneumatic-muscle learning controller daemon (thin main).
// Exit codes: see src/daemon/include/pmilc/daemon/daemon.hpp (0 ok, 2 bad input, 3 realtime refused,
// 4 a save failed, 5 a trial ran tripped); also in --help.
#include <CLI/CLI.hpp>
#include <signal.h>
#include <string.h>

#include <atomic>
#include <cstdio>
#include <string>

#include "cli_parse.hpp"
#include "pmilc/daemon/daemon.hpp"
#include "stop_signals.hpp"

#ifndef PMILC_VERSION_STRING
#define PMILC_VERSION_STRING "unknown"
#endif

namespace {
std::atomic<bool> g_stop{false};

// CLI11 reads 0x10, 0o20, 0b10000 as 16 and 016 as 14 (octal): an integer flag takes decimal digits
// only, without a leading zero (issue 19 item 14).
const CLI::Validator kDecimal(
    [](std::string& v) {
      const std::size_t start = !v.empty() && v[0] == '-' ? 1 : 0;
      const bool ok = v.size() > start && v.find_first_not_of("0123456789", start) == std::string::npos &&
                      (v[start] != '0' || v.size() == start + 1);
      return ok ? std::string() : "'" + v + "' is not a decimal integer";
    },
    "DECIMAL", "decimal");
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilcd: drives a pneumatic muscle at 1 kHz with a learning controller (RCILC by default),\n"
               "trial after trial; publishes LCM telemetry; persists the learned buffers. Stops on SIGINT/SIGTERM\n"
               "(safe pressure, buffers saved, summary line, exit 0) or after --trials N."};
  app.footer(
      "Exit status: 0 ok; 1 internal failure; 2 bad command line, config, secret or state file, unusable or\n"
      "locked state dir (one line, nothing started); 3 --realtime refused (policy enforce); 4 a state save\n"
      "failed; 5 a trial ran tripped (the supervisor held the safe pressure; not learned). docs/operations.md");
  pmilc::daemon::RunOptions o;
  std::string backend, state_dir, url, link, can_log;
  long long trials = -1;
  int cpu = -2, priority = -1;
  app.add_option("--config", o.config_path, "daemon TOML file (configs/default.toml)")->required();
  app.add_option("--backend", backend, "sim (simulated PM) or hw (rig)")->check(CLI::IsMember({"sim", "hw"}));
  app.add_option("--trials", trials, "stop after N trials (default: daemon.trials; 0 = until a signal)")
      ->check(kDecimal)
      ->check(CLI::Range(0LL, 1000000000LL));
  CLI::Option* state_dir_opt =
      app.add_option("--state-dir", state_dir, "directory of the state file (overrides persistence.dir)");
  app.add_option("--lcm-url", url, "LCM URL (overrides telemetry.url), e.g. udpm://239.255.76.67:7667?ttl=0");
  app.add_option("--link", link,
                 "hw backend on this link (overrides backend.hw.link, implies --backend hw): "
                 "unix:/path (pmilc-rig), socketcan:IF or lcm");
  app.add_option("--can-log", can_log, "hw backend: write every CAN frame sent and received to this candump .log "
                 "(cantools decode, python -m can.player)");
  app.add_flag("--fresh", o.fresh, "ignore any state file and learn from zero (a corrupted one is kept as *.corrupt-<time>)");
  app.add_flag("--carry-buffers", o.carry_buffers,
               "resume from a state file learned under other settings (same N, dt, controller kind): a deliberate "
               "change of gains, valve, sensor, estimator, constraints or backend keeps the learned buffers");
  app.add_flag("--realtime", o.realtime, "mlockall + SCHED_FIFO (+ --cpu): enforced unless realtime.policy = \"ignore\"");
  app.add_option("--cpu", cpu, "pin the RT thread to this CPU (with --realtime)")->check(kDecimal)->check(CLI::Range(-1, 1023));
  app.add_option("--priority", priority, "SCHED_FIFO priority 1..90 (with --realtime)")->check(kDecimal)->check(CLI::Range(1, 90));
  app.add_flag("--quiet", o.quiet, "no live table (the final summary line stays)");
  app.add_flag("--identify", o.identify, "run the identification experiment (<= 90 s, docs/hardware.md) instead of "
               "learning; the state file is neither read nor written; pmilc-identify fits the LCM log");
  app.add_flag("--allow-infeasible", o.allow_infeasible, "run although the reference is infeasible for [model]");
  app.set_version_flag("--version", std::string("pmilcd ") + PMILC_VERSION_STRING);
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilcd")) return *rc;
  if (!backend.empty()) o.backend = backend;
  if (trials >= 0) o.trials = trials;
  if (state_dir_opt->count() > 0) o.state_dir = state_dir;  // "" is refused, never "the config's dir"
  if (!url.empty()) o.lcm_url = url;
  if (app.count("--link") > 0) o.link = link;
  if (app.count("--can-log") > 0) o.can_log = can_log;  // an empty spec is refused by the daemon (exit 2)
  if (cpu != -2) o.cpu = cpu;
  if (priority != -1) o.priority = priority;

  // Every default-fatal signal from outside only sets an atomic flag (async-signal-safe); the
  // main thread polls it. Whichever thread the kernel picks, nothing is lost: the RT thread's
  // clock_nanosleep restarts on EINTR towards the same absolute deadline (stop_signals.hpp).
  pmilcd::install_stop_signals(&g_stop);
  o.stop = &g_stop;
  const int rc = pmilc::daemon::run(o);
  if (const int sig = pmilcd::stop_signal(); sig != 0) {
    const char* name = sigabbrev_np(sig);  // nullptr for the real-time signals
    std::fprintf(stderr, "pmilcd: stopped by SIG%s (%d)\n", name ? name : ("RTMIN+" + std::to_string(sig - SIGRTMIN)).c_str(), sig);
  }
  return rc;
}
