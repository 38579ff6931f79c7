// The study runner: determinism (same seed → byte-identical JSON), the documented JSON
// fields, and metrics that can be checked by hand on a zero-input run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "pmilc/config/scenario.hpp"
#include "pmilc/study/feasibility.hpp"
#include "pmilc/study/runner.hpp"

namespace {

pmilc::config::Scenario paper_sim() {
  return pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/paper-sim.toml");
}

}  // namespace

TEST(Study, SameSeedGivesByteIdenticalJson) {
  auto s = paper_sim();
  s.sensor.noise_std_m = 2e-5;  // exercise the seeded noise path
  s.sensor.seed = 7;
  s.estimator.kind = pmilc::config::EstimatorKind::finite_difference;
  pmilc::study::StudyOptions o;
  o.iterations = 3;
  const std::string a = pmilc::study::to_json(s, pmilc::study::run_study(s, o).trials, true);
  const std::string b = pmilc::study::to_json(s, pmilc::study::run_study(s, o).trials, true);
  EXPECT_EQ(a, b);
  // A different seed must change the run (otherwise the test above proves nothing about the seed).
  s.sensor.seed = 8;
  const std::string c = pmilc::study::to_json(s, pmilc::study::run_study(s, o).trials, true);
  EXPECT_NE(a, c);
}

TEST(Study, JsonHasTheDocumentedFields) {
  auto s = paper_sim();
  s.controller.kind = pmilc::core::ControllerKind::pd_ilc;
  pmilc::study::StudyOptions o;
  o.iterations = 2;
  const std::string j = pmilc::study::to_json(s, pmilc::study::run_study(s, o).trials, true);
  for (const char* key : {"\"scenario\"", "\"controller\": \"pd-ilc\"", "\"iterations\"", "\"iteration\": 1",
                          "\"iteration\": 2", "\"max_abs_z1\"", "\"max_abs_z1dot\"", "\"max_abs_x1\"", "\"max_abs_x2\"",
                          "\"constraint_violations\"", "\"barrier_breaches\"", "\"max_abs_u\"",
                          "\"saturated_fraction\"", "\"tv_u\"", "\"max_abs_u_applied\"", "\"E_T\"", "\"dE\""})
    EXPECT_NE(j.find(key), std::string::npos) << key << " missing in\n" << j;
  EXPECT_EQ(j.find(": nan"), std::string::npos);  // JSON has no NaN/inf: written as null
  EXPECT_EQ(j.find(": inf"), std::string::npos);
  EXPECT_EQ(j.find(": -inf"), std::string::npos);
}

TEST(Study, FirstPdIlcTrialIsOpenLoopAtP0) {
  // PD-ILC's first trial plays u = 0 (no previous error), so the plant stays at its
  // equilibrium x = 0 (2): z1 = −x_r1 exactly, max|z1| = max x_r1 = 0.04 m (sampled at
  // t = 0.5 s exactly, x_r1 = 0.02 sin(π/2)+0.02), u = 0, nothing saturated, TV(u) = 0.
  auto s = paper_sim();
  s.controller.kind = pmilc::core::ControllerKind::pd_ilc;
  pmilc::study::StudyOptions o;
  o.iterations = 1;
  const auto r = pmilc::study::run_study(s, o);
  ASSERT_EQ(r.trials.size(), 1u);
  const auto& m = r.trials[0];
  // The equilibrium is a fixed point of the plant up to RK4 round-off (1e-12 m is ~1e4 ulps of 0.04).
  EXPECT_NEAR(m.max_abs_x1, 0.0, 1e-12);
  EXPECT_NEAR(m.max_abs_z1, 0.04, 1e-12);
  // max|ż1| = max|x_r2| = 0.02·2π m/s, hit exactly at the tick t = 0.25 s (x = 0, so ż1 = −x_r2).
  EXPECT_NEAR(m.max_abs_z1dot, 0.02 * 2 * M_PI, 1e-9);
  EXPECT_EQ(m.max_abs_u, 0.0);
  EXPECT_EQ(m.tv_u, 0.0);
  EXPECT_EQ(m.saturated_fraction, 0.0);
  EXPECT_EQ(m.constraint_violations, 0);
  // |z1| ≥ kb1 = 0.01 wherever x_r1 ≥ 0.01: 0.02(1 − cos 2πt) ≥ 0.01 ⇔ cos 2πt ≤ 0.5 ⇔ t ∈ [1/6, 5/6]:
  // 2/3 of the 1000 ticks (±2 ticks at the edges; z2 adds none at the ends where |z1| < kb1 but
  // |z2| = |x_r2 − κ1 z1 c| can exceed kb2 = 0.024 wherever |x_r2| is large: so only a lower bound).
  EXPECT_GE(m.barrier_breaches, 665);
}

TEST(Study, FeasibilityOfPaperSimMatchesTheModel) {
  // Static reach: (2) at 6e5 Pa with (44) high-K branch: x_s = (0.0024·6e5 − 146.8 − 49)/(0.025·6e5 + 1819.6).
  const double xs_max = (0.0024 * 6e5 - 146.8 - 49.0) / (0.025 * 6e5 + 1819.6);
  const double x0 = (0.0024 * 1.8e5 - 146.8 - 49.0) / (0.025 * 1.8e5 + 1819.6);
  const auto r = pmilc::study::assess(paper_sim());
  EXPECT_NEAR(r.x0_m, x0, 1e-12);
  EXPECT_NEAR(r.reach_hi_m, xs_max - x0, 1e-12);
  EXPECT_FALSE(r.reach_ok);     // x_r1 reaches 0.04 m > 0.0366 m
  EXPECT_FALSE(r.pressure_ok);  // exact tracking needs more than 6e5 Pa
  EXPECT_GT(r.P_needed_max_Pa, 6e5);
  EXPECT_TRUE(r.c15.holds());   // the paper's kb satisfy (15)
  EXPECT_FALSE(r.feasible());
}

// Issue 15 item 4: the valve's rate limit is part of the verdict. rig-realistic's exact input
// climbs at up to ≈ 7.8e5 Pa/s (over 50 ms): with a 2e5 Pa/s valve it cannot be followed (the
// issue measured 20 mm of tracking error there); without a limit the verdict is unchanged.
TEST(Study, FeasibilityCountsTheValveRateLimit) {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  const auto free = pmilc::study::assess(s);
  EXPECT_TRUE(free.rate_ok);
  EXPECT_TRUE(free.feasible());
  EXPECT_GT(free.rate_needed_Pa_per_s, 5e5);  // sustained slope of the 0–30 mm, 0.5 Hz input
  EXPECT_LT(free.rate_needed_Pa_per_s, 1e6);
  s.valve.rate_limit_Pa_per_s = 2e5;
  const auto slow = pmilc::study::assess(s);
  EXPECT_FALSE(slow.rate_ok);
  EXPECT_FALSE(slow.feasible());
  EXPECT_LT(slow.amplitude_at_rate_m, 0.015);  // far less than the reference's 15 mm amplitude
  s.valve.rate_limit_Pa_per_s = 4e6;           // headroom 0.5: 2e6 Pa/s for the exact input
  EXPECT_TRUE(pmilc::study::assess(s).feasible());
}

// Issue 16, the drift fixed: the study used the estimator's update() (every sample new) where the
// daemon uses update_sample() (a repeat, same sequence, is not a measurement). Under a sensor dropout
// the sim repeats the last sample with its sequence; the finite-difference estimator must then HOLD
// x̂2 over the gap (update_sample), as in the daemon and replay — update() would difference the
// repeats as zero motion and decay x̂2 towards 0 by (1 − α) per tick (α ≈ 0.47 at 100 Hz, 1 ms).
// Exact: a held value is the same double (EXPECT_EQ, no tolerance).
TEST(Study, SensorDropoutHoldsTheEstimateAsTheDaemonDoes) {
  auto s = paper_sim();
  s.estimator.kind = pmilc::config::EstimatorKind::finite_difference;
  s.faults.push_back({pmilc::config::FaultKind::sensor_dropout, 2, 0.3, 0.03, 0.0});  // trial 2, 30 ms
  pmilc::study::StudyOptions o;
  o.iterations = 2;
  std::vector<pmilc::study::StudyTick> ticks;
  o.on_tick = [&](const pmilc::study::StudyTick& t) { ticks.push_back(t); };
  (void)pmilc::study::run_study(s, o);
  std::size_t repeats = 0, moving = 0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i].sample_sequence != ticks[i - 1].sample_sequence) continue;
    ++repeats;
    EXPECT_EQ(ticks[i].trial, 2) << "k " << ticks[i].k;
    EXPECT_EQ(ticks[i].x2_hat_mps, ticks[i - 1].x2_hat_mps) << "x̂2 not held at trial " << ticks[i].trial << " k " << ticks[i].k;
    EXPECT_EQ(ticks[i].x1_hat_m, ticks[i - 1].x1_hat_m) << "x̂1 is the last measurement during the gap";
    if (std::abs(ticks[i].x2_hat_mps) > 1e-4) ++moving;  // the hold is visible: x̂2 ≠ 0 (paper-sim moves at 0.3 s)
  }
  EXPECT_GE(repeats, 25u) << "the 30 ms dropout repeats the sample on ~29 ticks";
  EXPECT_GE(moving, 25u) << "a held x̂2 of 0 could not tell hold from decay";
}
