// The daemon's configuration: the study's scenario sections plus the daemon's own
// ([backend] [supervisor] [telemetry] [persistence] [realtime] [daemon] [commands]),
// read with the same strict TableReader (unknown keys are errors, one line each).
#pragma once

#include <cstdint>
#include <string>

#include "pmilc/config/reader.hpp"
#include "pmilc/config/scenario.hpp"
#include "pmilc/hw/hw_settings.hpp"
#include "pmilc/runtime/realtime.hpp"
#include "pmilc/supervisor/supervisor.hpp"
#include "pmilc/daemon/settings_hash.hpp"

namespace pmilc::daemon {

enum class BackendKind { sim, hw };
enum class MismatchPolicy { refuse, ignore };  // an intact state file written for other settings
enum class WarmStart { none, model_inverse };  // u_ilc of the first trial when no state is loaded

struct TelemetrySection {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";  // host-local by default (issue 7)
  std::string channel_prefix = "PMILC_";
  std::uint32_t decimation = 1;        // publish every n-th tick's state
  std::size_t ring_capacity = 8192;    // power of two [ticks]
};

struct PersistenceSection {
  std::string dir = "state";           // state directory (0700); relative paths: to the working directory
  std::string file = "learning.state"; // file name inside dir (0600)
  MismatchPolicy on_mismatch = MismatchPolicy::refuse;
  WarmStart warm_start = WarmStart::none;
};

struct RealtimeSection {
  bool enabled = false;                // also switched on by --realtime
  int priority = 80;                   // SCHED_FIFO 1..90
  // SCHED_FIFO of the I/O threads (LCM publish and command receive, the hw link's receive thread,
  // state saving) under --realtime: below the loop's, above SCHED_OTHER load; 0 = leave them alone.
  int io_priority = 60;
  int cpu = -1;                        // −1: no pinning
  bool lock_memory = true;             // mlockall
  runtime::RealtimePolicy policy = runtime::RealtimePolicy::enforce;  // when enabled
};

struct DaemonSection {
  std::int64_t trials = 0;             // 0: run until SIGINT/SIGTERM
  bool table = true;                   // live per-trial table on stdout
};

struct CommandsSection {
  bool enabled = false;                // PMILC_COMMAND ignored unless true
  std::string token_file;              // the HMAC secret; required when enabled; must be 0600/0400 and ours
  std::int64_t max_age_us = 5'000'000; // a command's utime within this of the daemon's clock (docs/lcm.md)
  std::int64_t reset_min_interval_ns = 2'000'000'000;  // RESET_TRIP applied at most once per this
};

struct DaemonConfig {
  config::Scenario scenario;
  BackendKind backend = BackendKind::sim;
  // [backend.hw], read (and checked) whenever present, so `--backend hw` may select it.
  // valve_min_Pa/valve_max_Pa/safe_pressure_Pa not given there come from [valve]/[supervisor].
  hw::HwSettings hw;
  bool has_hw_section = false;
  supervisor::SupervisorConfig supervisor;
  TelemetrySection telemetry;
  PersistenceSection persistence;
  RealtimeSection realtime;
  DaemonSection daemon;
  CommandsSection commands;
  std::string source_file;
};

// Reads every section, then doc.finish(). Throws config::ConfigError (one line).
[[nodiscard]] DaemonConfig read_daemon_config(const config::Document& doc);
[[nodiscard]] DaemonConfig load_daemon_config(const std::string& path);

// Empty if this config can drive the hardware backend, else one line saying why not:
// an estimator (the rig has no true state), stale_after_s ≥ max_sample_age_s.
[[nodiscard]] std::string hw_backend_problem(const DaemonConfig& c);

}  // namespace pmilc::daemon
