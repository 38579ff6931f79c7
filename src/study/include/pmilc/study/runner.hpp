// Runs N trials back to back (alignment condition, Assumption 3: no reset between trials)
// of one law on the simulated plant and measures each trial on the TRUE plant state.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <set>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"

namespace pmilc::study {

struct TrialMetrics {
  int iteration = 0;                 // 1-based trial index
  double max_abs_z1 = 0.0;           // [m]   z1 = x1 − x_r1 (true state)
  double max_abs_z1dot = 0.0;        // [m/s] ż1 = x2 − x_r2
  double max_abs_z2 = 0.0;           // [m/s] z2 = x2 − σ, σ of II.B with kb1, κ1 of [controller.rcilc]
  double max_abs_x1 = 0.0;           // [m]
  double max_abs_x2 = 0.0;           // [m/s]
  std::int64_t constraint_violations = 0;  // ticks with |x1| ≥ ks1 or |x2| ≥ ks2 (9)
  std::int64_t barrier_breaches = 0;       // ticks with |z1| ≥ kb1 or |z2| ≥ kb2 (14)
  double max_abs_u = 0.0;            // commanded |u| = |P_cmd − P0| [Pa]
  double max_abs_u_applied = 0.0;    // |P_applied − P0| [Pa]
  double saturated_fraction = 0.0;   // share of ticks with P_cmd outside the valve range
  double tv_u = 0.0;                 // Σ|u_k − u_{k−1}| over the trial [Pa]
  double rms_z1 = 0.0;               // [m]
  bool has_cef = false;              // E_T, dE computed (RCILC laws)
  double E_T = 0.0;                  // E_i(T), V¹ part of (22)/(23) on the true state
  bool has_dE = false;
  double dE = 0.0;                   // ΔE_i(T) (34)
  bool non_finite = false;           // a NaN/inf reached the plant command or the state
};

// One tick of the closed loop as the runner measured it on the TRUE plant state: the CSV row, and
// what on_tick sees (the loop's own record is runtime::TickRecord).
struct StudyTick {
  int trial = 0;           // iteration number (first_trial, first_trial + 1, …)
  std::size_t k = 0;
  double t_s = 0.0;        // k · dt
  double x1_m = 0.0, x2_mps = 0.0;     // true state at the start of tick k
  double x_r1_m = 0.0, x_r2_mps = 0.0; // reference at tick k
  double z1_m = 0.0, z2_mps = 0.0;     // z1 = x1 − x_r1, z2 = x2 − σ (II.B)
  double u_Pa = 0.0, u_ilc_Pa = 0.0, u_robust_Pa = 0.0;
  double P_cmd_Pa = 0.0, P_applied_Pa = 0.0;
  double theta_hat_1 = 0.0, theta_hat_2 = 0.0;
};

struct StudyOptions {
  int iterations = 20;
  int first_trial = 1;               // iteration number of the first trial (a what-if continues a log's)
  std::string csv_dir;               // "" = no CSV
  std::set<int> csv_trials{1};       // 1-based trials whose per-tick signals are written
  std::ostream* progress = nullptr;  // one line per trial (stderr), nullptr = quiet
  // Called once on the new law before the first tick (e.g. to load a logged learning memory).
  std::function<void(core::Controller&)> prepare_law;
  // Called after every tick (e.g. a caller's own per-tick CSV); may throw to stop the run.
  std::function<void(const StudyTick&)> on_tick;
};

struct StudyResult {
  std::vector<TrialMetrics> trials;
  std::vector<std::string> csv_files;
  double wall_time_s = 0.0;          // the whole call, building the law and the plant included
  double loop_time_s = 0.0;          // the trials alone
  std::size_t ticks_per_trial = 0;
};

// Throws config::ConfigError if the law or the sim refuse the scenario.
[[nodiscard]] StudyResult run_study(const config::Scenario& s, const StudyOptions& o);

// One row per trial, fixed-width.
void print_table(std::ostream& os, const std::vector<TrialMetrics>& trials);
// The JSON of issue 3, written by hand with %.17g so identical runs give identical bytes.
[[nodiscard]] std::string to_json(const config::Scenario& s, const std::vector<TrialMetrics>& trials,
                                  bool infeasible_run);

}  // namespace pmilc::study
