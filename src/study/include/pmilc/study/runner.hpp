// Runs N trials back to back (alignment condition, Assumption 3: no reset between trials)
// of one law on the simulated plant and measures each trial on the TRUE plant state.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <set>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"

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

struct StudyOptions {
  int iterations = 20;
  std::string csv_dir;               // "" = no CSV
  std::set<int> csv_trials{1};       // 1-based trials whose per-tick signals are written
  std::ostream* progress = nullptr;  // one line per trial (stderr), nullptr = quiet
};

struct StudyResult {
  std::vector<TrialMetrics> trials;
  std::vector<std::string> csv_files;
  double wall_time_s = 0.0;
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
