// Shared set-up of the benchmarks: the product's default scenario (configs/default.toml,
// read through the daemon's own config reader so supervisor settings match pmilcd), with
// the trial stretched to N = 2000 ticks where a benchmark asks for it. Configure time only.
#pragma once

#include <cmath>
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/daemon/daemon_config.hpp"

#ifndef PMILC_BENCH_CONFIG
#define PMILC_BENCH_CONFIG "configs/default.toml"
#endif

namespace pmilc::bench {

inline daemon::DaemonConfig load_config() { return daemon::load_daemon_config(PMILC_BENCH_CONFIG); }

// Scenario of `kind` with a trial of `ticks` ticks (T_s = ticks·dt; the reference is 1 Hz,
// so T_s stays a whole number of periods for ticks a multiple of 1/dt = 1000).
inline config::Scenario scenario(core::ControllerKind kind, std::size_t ticks) {
  config::Scenario s = load_config().scenario;
  s.controller.kind = kind;
  s.reference.T_s = static_cast<double>(ticks) * s.controller.dt_s;
  return s;
}

// Inputs a law sees in closed loop near the reference: x = x_r + a few-mm / mm-per-s
// perturbation, inside the barriers kb1 = 10 mm, kb2 = 24 mm/s, so every branch of the
// law runs as in a real trial (no saturation shortcuts).
inline std::vector<core::TickInput> near_reference_inputs(const config::Scenario& s) {
  const core::ReferenceTrajectory ref = s.sampled_reference();
  std::vector<core::TickInput> in(ref.size());
  const double w = 2.0 * 3.14159265358979323846 * 3.0 / static_cast<double>(ref.size());
  for (std::size_t k = 0; k < ref.size(); ++k) {
    in[k].k = k;
    in[k].ref = ref[k];
    in[k].x.x1 = ref[k].x1 + 0.002 * std::sin(w * static_cast<double>(k));  // [m]
    in[k].x.x2 = ref[k].x2 + 0.005 * std::cos(w * static_cast<double>(k));  // [m/s]
  }
  return in;
}

// Google Benchmark calls a benchmark function several times (to pick the iteration count):
// build each expensive object once per process (NOILC: O(N³) at construction).
template <typename T, typename Make>
T& cached(core::ControllerKind kind, Make make) {
  static std::map<core::ControllerKind, std::unique_ptr<T>> cache;
  auto& slot = cache[kind];
  if (!slot) slot = make();
  return *slot;
}

// Supervisor limits widened (state, plausible range) and the trial-level trips off (sensor
// stuck, tracking error, valve not following), so no law trips and every timed tick takes
// the law's full path; the supervisor still runs every check.
inline void widen_supervisor(daemon::DaemonConfig& cfg) {
  cfg.supervisor.ks1_m = cfg.supervisor.ks2_mps = 1e3;
  cfg.supervisor.position_min_m = -1e3;
  cfg.supervisor.position_max_m = 1e3;
  cfg.supervisor.stuck_command_span_Pa = 0.0;  // 0 disables
  cfg.supervisor.stuck_reference_span_m = 0.0;
  cfg.supervisor.tracking_error_max_m = 0.0;
  cfg.supervisor.valve_follow_error_Pa = 0.0;
}

inline constexpr core::ControllerKind kAllLaws[] = {core::ControllerKind::rcilc_sampled, core::ControllerKind::rcilc_paper,
                                                    core::ControllerKind::pd_ilc, core::ControllerKind::inverse_ilc,
                                                    core::ControllerKind::noilc};

}  // namespace pmilc::bench
