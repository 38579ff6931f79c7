#include "pmilc/daemon/daemon_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "pmilc/persistence/state_file.hpp"

namespace pmilc::daemon {

namespace {

using config::Range;
using config::TableReader;

supervisor::SupervisorConfig read_supervisor(const TableReader& t, const config::Scenario& s) {
  supervisor::SupervisorConfig c;
  // The constraints (9) come from [constraints]; the valve range from [valve]; P0 from [plant].
  c.ks1_m = s.constraints.ks1_m;
  c.ks2_mps = s.constraints.ks2_mps;
  c.valve_min_Pa = s.valve.min_Pa;
  c.valve_max_Pa = s.valve.max_Pa;
  c.margin1_m = t.number("margin1_m", c.margin1_m, Range::closed(0.0, s.constraints.ks1_m), "m");
  c.margin2_mps = t.number("margin2_mps", c.margin2_mps, Range::closed(0.0, s.constraints.ks2_mps), "m/s");
  c.barrier_policy = t.choice("barrier_policy", "count", {"count", "trip"}) == "trip" ? supervisor::BreachPolicy::trip
                                                                                      : supervisor::BreachPolicy::count;
  c.position_min_m = t.number("position_min_m", c.position_min_m, Range::any(), "m");
  c.position_max_m = t.number("position_max_m", c.position_max_m, Range::any(), "m");
  if (!(c.position_min_m < c.position_max_m))
    t.fail("position_max_m", "a position > position_min_m = " + config::format_number(c.position_min_m) + " m");
  const double stale_s = t.number("stale_after_s", 0.005, Range::open_closed(0.0, 10.0), "s");
  c.stale_after_ns = static_cast<std::int64_t>(stale_s * 1e9);
  c.command_policy = t.choice("command_policy", "clamp", {"clamp", "trip"}) == "trip" ? supervisor::RangePolicy::trip
                                                                                      : supervisor::RangePolicy::clamp;
  c.overrun_run_limit = static_cast<std::uint32_t>(t.integer("overrun_run_limit", 5, 1, 1000000));
  c.stuck_after_ns = static_cast<std::int64_t>(t.number("stuck_after_s", 0.05, Range::open_closed(0.0, 10.0), "s") * 1e9);
  c.stuck_command_span_Pa = t.number("stuck_command_span_Pa", c.stuck_command_span_Pa,
                                     Range::closed(0.0, s.valve.max_Pa - s.valve.min_Pa), "Pa");
  c.stuck_reference_span_m = t.number("stuck_reference_span_m", c.stuck_reference_span_m, Range::closed(0.0, 1.0), "m");
  c.tracking_error_max_m = t.number("tracking_error_max_m", c.tracking_error_max_m, Range::closed(0.0, 1.0), "m");
  c.tracking_window_ns =
      static_cast<std::int64_t>(t.number("tracking_window_s", 0.05, Range::open_closed(0.0, 10.0), "s") * 1e9);
  c.valve_follow_error_Pa = t.number("valve_follow_error_Pa", c.valve_follow_error_Pa,
                                     Range::closed(0.0, s.valve.max_Pa - s.valve.min_Pa), "Pa");
  c.valve_follow_window_ns =
      static_cast<std::int64_t>(t.number("valve_follow_window_s", 0.05, Range::open_closed(0.0, 10.0), "s") * 1e9);
  c.safe_pressure_Pa = t.number("safe_pressure_Pa", s.plant.P0_Pa, Range::closed(s.valve.min_Pa, s.valve.max_Pa), "Pa");
  c.history_capacity = static_cast<std::size_t>(t.integer("history_ticks", 512, 1, 100000));
  // A supervisor that trips at the first tick cannot run (issue 19 item 13): the plausible range
  // must hold the start and the whole reference, and the reference must start within the
  // tracking bound of where the muscle starts.
  const core::ReferenceTrajectory ref = s.sampled_reference();
  double lo = s.plant.initial_x1_m, hi = s.plant.initial_x1_m;
  for (const core::RefSample& r : ref.samples()) {
    lo = std::min(lo, r.x1);
    hi = std::max(hi, r.x1);
  }
  if (!(c.position_min_m < lo))
    t.fail("position_min_m", "a position below the start and the reference's minimum, " + config::format_number(lo) + " m");
  if (!(c.position_max_m > hi))
    t.fail("position_max_m", "a position above the start and the reference's maximum, " + config::format_number(hi) + " m");
  if (!ref.samples().empty()) {
    const double start_error = std::abs(ref.samples().front().x1 - s.plant.initial_x1_m);
    if (start_error > c.tracking_error_max_m)
      t.fail("tracking_error_max_m",
             "a bound ≥ |x_r1(0) − plant.initial_x1_m| = " + config::format_number(start_error) +
                 " m: the reference starts away from the muscle, so every trial would trip tracking-error at once "
                 "(or start the reference at the initial position)");
  }
  return c;
}

TelemetrySection read_telemetry(const TableReader& t) {
  TelemetrySection c;
  c.url = t.string("url", c.url);
  if (c.url.empty()) t.fail("url", "an LCM URL, e.g. udpm://239.255.76.67:7667?ttl=0 or memq://");
  c.channel_prefix = t.string("channel_prefix", c.channel_prefix);
  c.decimation = static_cast<std::uint32_t>(t.integer("decimation", 1, 1, 1000000));
  const auto cap = t.integer("ring_capacity", 8192, 2, 1 << 22);
  if ((cap & (cap - 1)) != 0) t.fail("ring_capacity", "a power of two in [2, 4194304] ticks");
  c.ring_capacity = static_cast<std::size_t>(cap);
  return c;
}

PersistenceSection read_persistence(const TableReader& t) {
  PersistenceSection c;
  c.dir = t.string("dir", c.dir);
  if (c.dir.empty()) t.fail("dir", "a directory path");
  c.file = t.string("file", c.file);
  if (c.file.empty() || c.file.find('/') != std::string::npos || c.file == "." || c.file == "..")
    t.fail("file", "a plain file name (no '/')");
  c.on_mismatch = t.choice("on_mismatch", "refuse", {"refuse", "ignore"}) == "ignore" ? MismatchPolicy::ignore
                                                                                      : MismatchPolicy::refuse;
  c.warm_start = t.choice("warm_start", "none", {"none", "model-inverse"}) == "model-inverse" ? WarmStart::model_inverse
                                                                                               : WarmStart::none;
  return c;
}

RealtimeSection read_realtime(const TableReader& t) {
  RealtimeSection c;
  c.enabled = t.boolean("enabled", false);
  c.priority = static_cast<int>(t.integer("priority", 80, 1, runtime::kMaxRealtimePriority));
  c.io_priority = static_cast<int>(t.integer("io_priority", std::min(60, c.priority - 1), 0, runtime::kMaxRealtimePriority - 1));
  if (c.io_priority != 0 && c.io_priority >= c.priority)
    t.fail("io_priority", "0 or 1.." + std::to_string(c.priority - 1) + " (below realtime.priority = " +
                              std::to_string(c.priority) + ": the I/O threads must not preempt the loop)");
  c.cpu = static_cast<int>(t.integer("cpu", -1, -1, 1023));
  c.lock_memory = t.boolean("lock_memory", true);
  c.policy = t.choice("policy", "enforce", {"enforce", "ignore"}) == "ignore" ? runtime::RealtimePolicy::ignore
                                                                               : runtime::RealtimePolicy::enforce;
  return c;
}

// [backend.hw] (pmilc_hw's reader); what [valve] and [supervisor] already say is inherited,
// and a safe pressure that disagrees with the supervisor's is refused (two "safe" valves).
hw::HwSettings read_hw(const TableReader& t, const config::Scenario& s, const supervisor::SupervisorConfig& sup) {
  hw::HwSettings h = hw::parse_hw_section(t);
  if (!t.has("valve_min_Pa")) h.valve_min_Pa = s.valve.min_Pa;
  if (!t.has("valve_max_Pa")) h.valve_max_Pa = s.valve.max_Pa;
  if (!t.has("safe_pressure_Pa")) {
    h.safe_pressure_Pa = sup.safe_pressure_Pa;
  } else if (h.safe_pressure_Pa != sup.safe_pressure_Pa) {
    t.fail("safe_pressure_Pa", "supervisor.safe_pressure_Pa = " + config::format_number(sup.safe_pressure_Pa) +
                                   " Pa (or leave it out: it is inherited)");
  }
  if (const std::string e = hw::validate(h); !e.empty())
    throw config::ConfigError("config error: " + s.source_file + ": [backend.hw]: " + e);
  return h;
}

}  // namespace

std::string hw_backend_problem(const DaemonConfig& c) {
  if (c.scenario.estimator.kind == config::EstimatorKind::plant_state)
    return "estimator.kind = \"plant-state\" is the simulator's true state; the rig needs \"finite-difference\" or "
           "\"kalman\"";
  // The supervisor's stale timer must not be tighter than the age the backend accepts: a
  // sample the backend calls fresh would otherwise trip the supervisor (hw author's rule).
  if (c.supervisor.stale_after_ns < c.hw.max_sample_age_ns)
    return "supervisor.stale_after_s = " + config::format_number(static_cast<double>(c.supervisor.stale_after_ns) * 1e-9) +
           " s is below backend.hw.max_sample_age_s = " +
           config::format_number(static_cast<double>(c.hw.max_sample_age_ns) * 1e-9) + " s; raise stale_after_s";
  return {};
}

DaemonConfig read_daemon_config(const config::Document& doc) {
  DaemonConfig c;
  c.source_file = doc.source_name();
  c.scenario = config::read_scenario(doc);
  const TableReader root = doc.root();
  const TableReader be = root.table("backend");
  const std::string backend = be.choice("kind", "sim", {"sim", "hw"});
  c.backend = backend == "hw" ? BackendKind::hw : BackendKind::sim;
  c.supervisor = read_supervisor(root.table("supervisor"), c.scenario);
  c.has_hw_section = be.has("hw");
  c.hw = read_hw(be.table("hw"), c.scenario, c.supervisor);
  c.telemetry = read_telemetry(root.table("telemetry"));
  c.persistence = read_persistence(root.table("persistence"));
  c.realtime = read_realtime(root.table("realtime"));
  const TableReader d = root.table("daemon");
  c.daemon.trials = d.integer("trials", 0, 0, 1'000'000'000);
  c.daemon.table = d.boolean("table", true);
  const TableReader cmd = root.table("commands");
  c.commands.enabled = cmd.boolean("enabled", false);
  c.commands.token_file = cmd.string("token_file", "");
  if (c.commands.enabled && c.commands.token_file.empty())
    cmd.fail("token_file", "a file holding the command secret (required when commands.enabled = true)");
  c.commands.max_age_us =
      static_cast<std::int64_t>(cmd.number("max_age_s", 5.0, config::Range::closed(0.1, 600.0), "s") * 1e6);
  c.commands.reset_min_interval_ns =
      static_cast<std::int64_t>(cmd.number("reset_min_interval_s", 2.0, config::Range::closed(0.1, 3600.0), "s") * 1e9);
  if (!c.commands.token_file.empty() && c.commands.token_file.front() != '/' && !doc.base_dir().empty())
    c.commands.token_file = doc.base_dir() + "/" + c.commands.token_file;
  doc.finish();
  return c;
}

DaemonConfig load_daemon_config(const std::string& path) { return read_daemon_config(config::Document::load_file(path)); }

}  // namespace pmilc::daemon
