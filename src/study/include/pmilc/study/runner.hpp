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
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/pipeline/trial_metrics.hpp"
#include "pmilc/theta/theta.hpp"

namespace pmilc::study {

// One trial of the study: the one accumulator's metrics (pipeline/trial_metrics.hpp) on the TRUE
// plant state, plus what the study's JSON reports besides.
struct TrialMetrics : pipeline::TrialMetrics {
  int iteration = 0;                 // 1-based trial index
  double saturated_fraction = 0.0;   // share of ticks with P_cmd outside the valve range
  bool has_cef = false;              // E_T, dE reported (RCILC laws)
  // [controller.theta] enabled: the θ̂ this trial ran with (src/theta).
  bool has_theta = false;
  double theta_spring_scale = 1.0, theta_damping_scale = 1.0, theta_lag_s = 0.0;
  pipeline::ThetaFitReport theta_fit;  // the fit of this trial's data (inline): estimates, 95 % intervals (not in the JSON)
};

// The metrics' gains of a scenario: ks (9), kb and κ1 ([controller.barrier]), the CEF's p, q, the valve range.
[[nodiscard]] pipeline::MetricGains metric_gains(const config::Scenario& s);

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
  // What the law saw (not in the CSV): the estimate x̂ and the sample's sequence (a repeat: a dropout).
  double x1_hat_m = 0.0, x2_hat_mps = 0.0;
  std::uint64_t sample_sequence = 0;
  double x1_measured_m = 0.0;          // the sensor's sample the estimator (and the θ̂ fit) got [m]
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
  // [controller.theta] enabled: θ̂ at the first trial (a resumed state); nullptr: the configured model.
  const theta::Theta* theta_start = nullptr;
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
