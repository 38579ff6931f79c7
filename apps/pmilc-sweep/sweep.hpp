// The robustness sweep of issue 14: one law, one set of controller settings, run on a box of
// simulated plants that differ from the controller's model (1)/(44) — force, spring and damping
// scale factors of (44), the valve lag against the model's, the sensor noise — for each shipped
// load and noise seed. One row per plant, measured on the TRUE plant state (study/runner.cpp),
// plus the box's worst case; the plants run in parallel (one study per thread, no shared state).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"

namespace pmilc::sweep {

// [lo, hi] of each factor of the box. Scale factors are plant/model ratios (1 = the model).
struct Box {
  double force_lo = 0.95, force_hi = 1.05;     // F(P) ×
  double spring_lo = 0.90, spring_hi = 1.10;   // K(P) ×
  double damping_lo = 0.80, damping_hi = 1.20; // B(P) ×
  double lag_lo_s = 0.007, lag_hi_s = 0.015;   // the plant's valve lag [s] (the model keeps its own)
  double noise_lo_m = 2e-5, noise_hi_m = 5e-5; // sensor noise σ [m]
};

enum class PointKind { nominal, edge, corner, random };

// One plant of the box (what differs from the scenario's plant).
struct PlantPoint {
  PointKind kind = PointKind::nominal;
  std::string label;            // e.g. "K+", "F-K+B-lag+noise-", "r17"
  double force = 1.0, spring = 1.0, damping = 1.0;
  double lag_s = 0.01;          // plant valve lag [s]
  double noise_m = 2e-5;        // sensor noise σ [m]
};

// The points of a box: nominal (the model, the scenario's noise), the 10 single-factor edges
// (one factor at a limit, the rest nominal; noise's lower edge is skipped when it equals the
// nominal noise), the 32 corners, and n_random uniform interior points drawn from `seed`
// (splitmix64: the same points on every machine).
struct PointSet {
  bool nominal = true, edges = true, corners = true;
  int n_random = 0;
  std::uint64_t seed = 1;
};
[[nodiscard]] std::vector<PlantPoint> box_points(const Box& box, const PointSet& which, double model_lag_s,
                                                 double nominal_noise_m);

struct SweepRun {
  std::string scenario;         // scenario name (the load)
  PlantPoint plant;
  std::uint64_t noise_seed = 1;
};

struct SweepRow {
  SweepRun run;
  std::string error;            // non-empty: the law or the sim refused the plant (one line)
  std::int64_t violations = 0;  // ticks outside (9), all trials
  std::int64_t breaches_from_2 = 0;  // ticks with |z1| ≥ kb1 or |z2| ≥ kb2, trials ≥ 2
  std::vector<double> max_z1_m; // max|z1| per trial (true state) [m]
  double worst_from_20_m = 0.0; // max over trials 20…end of max|z1| [m] (0 with < 20 trials)
  double tv_ratio = 0.0;        // TV(u, last trial) / TV(exact u_r of the model over one trial)
  bool non_finite = false;
  double wall_s = 0.0;          // this plant's study, law construction included [s]
  [[nodiscard]] double z1_at(int trial) const;  // [m]; NaN if the run had fewer trials
};

struct SweepOptions {
  int trials = 100;
  int threads = 2;
  core::ControllerKind kind = core::ControllerKind::rcilc_sampled;
};

// Runs every (scenario × point × seed); rows in the order of `runs` whatever the thread count.
// Each scenario's model lag (model_valve_lag_s < 0 = its valve.lag_s) is pinned before the plant's
// lag is changed, so the controller keeps the model's lag and the mismatch is real.
[[nodiscard]] std::vector<SweepRow> run_sweep(const std::vector<config::Scenario>& scenarios,
                                              const std::vector<SweepRun>& runs, const SweepOptions& o);

// The scenario a run simulates (the plant perturbed, the controller untouched).
[[nodiscard]] config::Scenario perturbed(const config::Scenario& base, const SweepRun& r);

// Issue 14's goals for one row (empty = all hold): 0 violations, 0 breaches from trial 2,
// max|z1| ≤ 0.5 mm by trial 10 (every trial from 10 on); edges ≤ 0.15 mm and corners ≤ 0.3 mm in
// every trial 20…end; nominal ≤ 0.05 mm in trials 20…end and TV ratio ≤ 2.5.
[[nodiscard]] std::vector<std::string> goal_misses(const SweepRow& r);

[[nodiscard]] std::string to_json(const std::vector<SweepRow>& rows, const SweepOptions& o, double wall_s);
[[nodiscard]] std::string to_csv(const std::vector<SweepRow>& rows);
[[nodiscard]] std::string_view to_string(PointKind k) noexcept;

}  // namespace pmilc::sweep
