// Issue 14's robustness box, small enough for CI: the 32 corners and the single-factor edges of
// the box (F ×[0.95, 1.05], K ×[0.90, 1.10], B ×[0.80, 1.20], plant valve lag 7–15 ms against the
// model's 10 ms, sensor noise 0.02–0.05 mm) on the shipped configs/rig-realistic.toml at 30 trials,
// through apps/pmilc-sweep's run_sweep (the same code as the tool), measured on the TRUE plant
// state. The shipped law does not yet meet the goals on the whole box (docs/control.md,
// "Robustness box"); these properties are what it holds today, with the margins stated, so a
// change that makes the law less robust fails here. 126 plant runs + one 60-trial drift run: 2.1 s at load 8.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "sweep.hpp"

namespace sw = pmilc::sweep;

namespace {

constexpr int kTrials = 30;

struct BoxRun {
  std::vector<sw::SweepRow> rows;
};

// shipped: the shipped settings; side: the gated switch-side option (switch_guard_s = 20 ms,
// switch_side_margin_Pa = 2 kPa: docs/control.md, "Learning next to the switches"); side_after: the
// side clamp at 0.5 kPa with the guard 20 ms before and 10 ms after each switch (switch_guard_after_s).
enum class Settings { shipped, side, side_after };
BoxRun run_box(Settings which_settings) {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  if (which_settings != Settings::shipped) {
    s.controller.sampled.switch_guard_s = 0.02;
    s.controller.sampled.switch_side_margin_Pa = which_settings == Settings::side ? 2000.0 : 500.0;
    if (which_settings == Settings::side_after) s.controller.sampled.switch_guard_after_s = 0.01;
  }
  sw::PointSet which;  // nominal, edges, corners
  std::vector<sw::SweepRun> runs;
  const double model_lag = s.controller.sampled.model_valve_lag_s >= 0.0 ? s.controller.sampled.model_valve_lag_s : s.valve.lag_s;
  for (const sw::PlantPoint& p : sw::box_points(sw::Box{}, which, model_lag, s.sensor.noise_std_m))
    runs.push_back({s.name, p, 1});
  sw::SweepOptions o;
  o.trials = kTrials;
  o.threads = 2;
  return BoxRun{sw::run_sweep({s}, runs, o)};
}
const BoxRun& shipped_box() {
  static const BoxRun r = run_box(Settings::shipped);
  return r;
}
const BoxRun& side_box() {
  static const BoxRun r = run_box(Settings::side);
  return r;
}
const BoxRun& side_after_box() {
  static const BoxRun r = run_box(Settings::side_after);
  return r;
}

struct Limits {
  double edge_worst_m, corner_worst_m, learn_ratio;
  std::int64_t corner_violations;
};

// The properties both settings must keep (thresholds: measured value + a stated margin).
void check_box(const BoxRun& r, const Limits& lim) {
  ASSERT_EQ(r.rows.size(), 42u);
  std::int64_t corner_violations = 0;
  for (const sw::SweepRow& row : r.rows) {
    const std::string& l = row.run.plant.label;
    ASSERT_TRUE(row.error.empty()) << l << ": " << row.error;
    ASSERT_EQ(row.max_z1_m.size(), static_cast<std::size_t>(kTrials));
    EXPECT_FALSE(row.non_finite) << l;
    // Learning removes a share of trial 1's error on every mismatched plant.
    if (row.run.plant.kind != sw::PointKind::nominal) {
      EXPECT_LE(row.z1_at(kTrials), lim.learn_ratio * row.z1_at(1)) << l;
    }
    switch (row.run.plant.kind) {
      case sw::PointKind::nominal:  // issue 14: nominal no worse than before (≤ 0.05 mm from trial 20)
        EXPECT_EQ(row.violations, 0);
        EXPECT_EQ(row.breaches_from_2, 0);
        EXPECT_LE(row.worst_from_20_m, 0.05e-3);
        break;
      case sw::PointKind::edge:  // 0 constraint violations on every single-factor edge
        EXPECT_EQ(row.violations, 0) << l;
        EXPECT_LE(row.worst_from_20_m, lim.edge_worst_m) << l;
        break;
      case sw::PointKind::corner:
        corner_violations += row.violations;
        EXPECT_LE(row.worst_from_20_m, lim.corner_worst_m) << l;
        break;
      case sw::PointKind::random: break;
    }
  }
  EXPECT_LE(corner_violations, lim.corner_violations);
}

}  // namespace

TEST(BoxSweep, PointsAreTheBoxCornersAndEdges) {
  const std::vector<sw::PlantPoint> pts = sw::box_points(sw::Box{}, sw::PointSet{}, 0.01, 2e-5);
  // 1 nominal + 9 edges (noise's lower edge is the nominal plant) + 32 corners.
  ASSERT_EQ(pts.size(), 42u);
  int corners = 0;
  for (const sw::PlantPoint& p : pts) {
    if (p.kind != sw::PointKind::corner) continue;
    ++corners;
    EXPECT_TRUE(p.force == 0.95 || p.force == 1.05) << p.label;
    EXPECT_TRUE(p.spring == 0.90 || p.spring == 1.10) << p.label;
    EXPECT_TRUE(p.damping == 0.80 || p.damping == 1.20) << p.label;
    EXPECT_TRUE(p.lag_s == 0.007 || p.lag_s == 0.015) << p.label;
    EXPECT_TRUE(p.noise_m == 2e-5 || p.noise_m == 5e-5) << p.label;
  }
  EXPECT_EQ(corners, 32);
  sw::PointSet rnd;
  rnd.nominal = rnd.edges = rnd.corners = false;
  rnd.n_random = 50;
  rnd.seed = 3;
  const std::vector<sw::PlantPoint> a = sw::box_points(sw::Box{}, rnd, 0.01, 2e-5), b = sw::box_points(sw::Box{}, rnd, 0.01, 2e-5);
  ASSERT_EQ(a.size(), 50u);
  for (std::size_t i = 0; i < a.size(); ++i) {  // inside the box, and the same points for the same seed
    EXPECT_TRUE(a[i].force >= 0.95 && a[i].force <= 1.05 && a[i].spring >= 0.9 && a[i].spring <= 1.1);
    EXPECT_TRUE(a[i].damping >= 0.8 && a[i].damping <= 1.2 && a[i].lag_s >= 0.007 && a[i].lag_s <= 0.015);
    EXPECT_TRUE(a[i].noise_m >= 2e-5 && a[i].noise_m <= 5e-5);
    EXPECT_EQ(a[i].force, b[i].force);
    EXPECT_EQ(a[i].lag_s, b[i].lag_s);
  }
}

// The controller keeps the model's 10 ms while the plant's lag changes (rig-realistic's
// model_valve_lag_s = −1 means "valve.lag_s": pinned before the plant is perturbed).
TEST(BoxSweep, PerturbedPlantKeepsTheModel) {
  const pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  sw::PlantPoint p;
  p.force = 0.95;
  p.spring = 1.1;
  p.damping = 0.8;
  p.lag_s = 0.015;
  p.noise_m = 5e-5;
  const pmilc::config::Scenario q = sw::perturbed(s, {s.name, p, 9});
  EXPECT_EQ(q.controller.sampled.model_valve_lag_s, s.valve.lag_s);
  EXPECT_EQ(q.valve.lag_s, 0.015);
  EXPECT_EQ(q.plant.force_scale, 0.95);
  EXPECT_EQ(q.plant.spring_scale, 1.1);
  EXPECT_EQ(q.plant.damping_scale, 0.8);
  EXPECT_EQ(q.sensor.noise_std_m, 5e-5);
  EXPECT_EQ(q.sensor.seed, 9u);
  EXPECT_EQ(q.plant.params.spring_threshold_Pa, s.plant.params.spring_threshold_Pa);  // the model is untouched
}

// Shipped settings, measured at 30 trials (seed 1): edges 0 violations, worst trials 20–30
// 0.915 mm (B−); corners worst 1.666 mm, 493 violation ticks on the 8 corners with K− and B+
// (the goals are not met there: docs/control.md); trial 30 ≤ 0.738 × trial 1.
TEST(BoxSweep, ShippedLawOnTheBox) { check_box(shipped_box(), {1.0e-3, 1.8e-3, 0.8, 600}); }

// The switch-side option, measured (the margin limited to the warm start's distance from P_th, this
// session; the fixed margin measured the same within 0.001 mm here, 25 violation ticks): edges 0
// violations, worst 0.407 mm; corners worst 0.912 mm, 28 violation ticks on 3 corners (F+ K− B+);
// trial 30 ≤ 0.786 × trial 1 (edges), ≤ 0.2 (corners).
TEST(BoxSweep, SwitchSideOptionOnTheBox) { check_box(side_box(), {0.45e-3, 1.0e-3, 0.85, 40}); }

// Side clamp 0.5 kPa, guard 20 ms before / 10 ms after each switch, measured: edges 0 violations, worst
// 0.317 mm (B+); corners worst 0.753 mm, 28 violation ticks on 3 corners (F+ K− B+); trial 30 ≤ 0.748 ×
// trial 1 (edges). Stricter than the option above where it is measured better (edges 0.35 against 0.45 mm,
// corners 0.85 against 1.0 mm), so losing the after-switch learning fails here.
TEST(BoxSweep, GuardAfterSwitchOptionOnTheBox) { check_box(side_after_box(), {0.35e-3, 0.85e-3, 0.8, 40}); }

// switch_command_hold_s (session 7) on the 10 kg load, where it matters: the side clamp 2 kPa, guard 20 ms
// before / 10 ms after each switch, with and without the 30 ms hold of the command after each entry into the
// high-K side. Measured (30 trials, seed 1) on the lag+ edge (15 ms against the model's 10): without the hold
// 4.48 mm worst trials 20–30 (the slow valve misses the grazing low→high crossing and it drifts into the next
// trial), with it 0.285 mm; nominal 0.019 mm both; every other 10 kg edge bit-identical with and without.
// Limits: lag+ ≤ 0.45 mm with the hold (fails without it), 0 violations and 0 breaches on every edge.
TEST(BoxSweep, CommandHoldMakesTheSlowValveCrossOnTheHeavyLoad) {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic-10kg.toml");
  s.controller.sampled.switch_guard_s = 0.02;
  s.controller.sampled.switch_guard_after_s = 0.01;
  s.controller.sampled.switch_side_margin_Pa = 2000.0;
  sw::PointSet which;
  which.corners = false;
  std::vector<sw::SweepRun> runs;
  for (const sw::PlantPoint& p : sw::box_points(sw::Box{}, which, 0.01, s.sensor.noise_std_m))
    if (p.label == "nominal" || p.label == "lag+" || p.label == "lag-" || p.label == "B-") runs.push_back({s.name, p, 1});
  ASSERT_EQ(runs.size(), 4u);
  sw::SweepOptions o;
  o.trials = kTrials;
  o.threads = 2;
  const std::vector<sw::SweepRow> without = sw::run_sweep({s}, runs, o);
  s.controller.sampled.switch_command_hold_s = 0.03;
  const std::vector<sw::SweepRow> with = sw::run_sweep({s}, runs, o);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string& l = runs[i].plant.label;
    ASSERT_TRUE(with[i].error.empty()) << l << ": " << with[i].error;
    EXPECT_EQ(with[i].violations, 0) << l;
    EXPECT_EQ(with[i].breaches_from_2, 0) << l;
    if (l == "lag+") {
      EXPECT_LE(with[i].worst_from_20_m, 0.45e-3);
      EXPECT_GT(without[i].worst_from_20_m, 2.0e-3);  // the failure the hold removes is still there without it
    } else {
      EXPECT_LE(with[i].worst_from_20_m, l == "nominal" ? 0.05e-3 : 0.15e-3) << l;
    }
  }
}

// [plant.drift] (issue 14's slow-drift goal, shortened): F, K, B of the nominal plant drifting by
// +0.04 % per trial (8 % over 200 trials) for 60 trials; the shipped law stays ≤ 0.2 mm from trial 20
// with 0 violations and 0 breaches (measured 0.068 mm worst, trials 20–60, seed 1: 0.049 mm at trial 20,
// 0.068 at 60; 0.135 mm over the full 220-trial run in docs/control.md).
TEST(BoxSweep, ShippedLawFollowsADriftingPlant) {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  s.plant.drift_force_per_trial = s.plant.drift_spring_per_trial = s.plant.drift_damping_per_trial = 4e-4;
  s.plant.drift_until_trial = 200;
  sw::PointSet which;
  which.edges = which.corners = false;
  std::vector<sw::SweepRun> runs;
  for (const sw::PlantPoint& p : sw::box_points(sw::Box{}, which, 0.01, s.sensor.noise_std_m)) runs.push_back({s.name, p, 1});
  ASSERT_EQ(runs.size(), 1u);
  sw::SweepOptions o;
  o.trials = 60;
  o.threads = 1;
  const std::vector<sw::SweepRow> rows = sw::run_sweep({s}, runs, o);
  ASSERT_TRUE(rows[0].error.empty()) << rows[0].error;
  EXPECT_EQ(rows[0].violations, 0);
  EXPECT_EQ(rows[0].breaches_from_2, 0);
  EXPECT_LE(rows[0].worst_from_20_m, 0.2e-3);
  // The drift is real: the error grows with it (no learning law cancels a moving plant entirely).
  EXPECT_GT(rows[0].z1_at(60), rows[0].z1_at(20));
}

// The rows do not depend on the thread count (each plant's study is independent and deterministic).
TEST(BoxSweep, ThreadCountChangesNoBit) {
  const pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  std::vector<sw::SweepRun> runs;
  sw::PointSet which;
  which.corners = false;
  for (const sw::PlantPoint& p : sw::box_points(sw::Box{}, which, 0.01, s.sensor.noise_std_m))
    if (p.label == "K+" || p.label == "lag-" || p.label == "B+") runs.push_back({s.name, p, 2});
  ASSERT_EQ(runs.size(), 3u);
  sw::SweepOptions o;
  o.trials = 3;
  o.threads = 1;
  const std::vector<sw::SweepRow> a = sw::run_sweep({s}, runs, o);
  o.threads = 3;
  const std::vector<sw::SweepRow> b = sw::run_sweep({s}, runs, o);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(a[i].run.plant.label, runs[i].plant.label);
    EXPECT_EQ(a[i].max_z1_m, b[i].max_z1_m) << runs[i].plant.label;
    EXPECT_EQ(a[i].tv_ratio, b[i].tv_ratio);
  }
}
