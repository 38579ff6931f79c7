// Issue 14 item 2: the trial-domain θ̂ of "rcilc" (src/theta) on the sim. configs/rig-realistic.toml with
// the plant off from the model on one factor at the box's edge ([plant.model_error], valve.lag_s against
// [controller.sampled] model_valve_lag_s = 10 ms); θ̂ must reach the plant's truth — K and B factors
// within 2 %, τ̂ within 1 ms (the goal) — by trial 20, stay in its [controller.theta] box, and
// hold what one trial does not identify.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pmilc/config/scenario.hpp"
#include "pmilc/study/runner.hpp"

namespace {

pmilc::config::Scenario theta_scenario() {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  s.controller.sampled.model_valve_lag_s = s.valve.lag_s;  // the model keeps 10 ms when the plant's lag moves
  s.controller.theta.enabled = true;
  return s;
}

pmilc::study::StudyResult run(const pmilc::config::Scenario& s, int trials) {
  pmilc::study::StudyOptions o;
  o.iterations = trials;
  return pmilc::study::run_study(s, o);
}

void expect_in_box(const pmilc::study::StudyResult& r, const pmilc::config::ThetaSection& b) {
  for (const auto& m : r.trials) {
    ASSERT_TRUE(m.has_theta);
    EXPECT_GE(m.theta_spring_scale, b.spring_scale_min);
    EXPECT_LE(m.theta_spring_scale, b.spring_scale_max);
    EXPECT_GE(m.theta_damping_scale, b.damping_scale_min);
    EXPECT_LE(m.theta_damping_scale, b.damping_scale_max);
    EXPECT_GE(m.theta_lag_s, b.lag_min_s);
    EXPECT_LE(m.theta_lag_s, b.lag_max_s);
  }
}

struct Edge {
  const char* name;
  double K, B, lag_s;
};

class ThetaEdge : public ::testing::TestWithParam<Edge> {};

TEST_P(ThetaEdge, ConvergesToThePlantByTrial20) {
  const Edge e = GetParam();
  pmilc::config::Scenario s = theta_scenario();
  s.plant.spring_scale = e.K;
  s.plant.damping_scale = e.B;
  s.valve.lag_s = e.lag_s;
  const pmilc::study::StudyResult r = run(s, 21);
  expect_in_box(r, s.controller.theta);
  const auto& t20 = r.trials[20];  // trial 21 runs with what trials ≤ 19 gave
  std::printf("%s: trial 21 runs K %.4f B %.4f lag %.3f ms; max|z1| trial 1 %.3f mm, trial 21 %.3f mm\n", e.name,
              t20.theta_spring_scale, t20.theta_damping_scale, t20.theta_lag_s * 1e3, r.trials[0].max_abs_z1 * 1e3,
              t20.max_abs_z1 * 1e3);
  EXPECT_NEAR(t20.theta_spring_scale, e.K, 0.02 * e.K);
  EXPECT_NEAR(t20.theta_damping_scale, e.B, 0.02 * e.B);
  EXPECT_NEAR(t20.theta_lag_s, e.lag_s, 1e-3);
  EXPECT_EQ(r.trials[0].theta_spring_scale, 1.0);  // trials 1, 2 run the configured model (the rule: k → k + 2)
  EXPECT_EQ(r.trials[1].theta_spring_scale, 1.0);
  for (const auto& m : r.trials) EXPECT_EQ(m.constraint_violations, 0) << "trial " << m.iteration;
}

INSTANTIATE_TEST_SUITE_P(Edges, ThetaEdge,
                         ::testing::Values(Edge{"K+", 1.10, 1.0, 0.010}, Edge{"B-", 1.0, 0.80, 0.010},
                                           Edge{"lag+", 1.0, 1.0, 0.015}),
                         [](const auto& i) { return std::string(i.param.name[0] == 'K' ? "Kplus" : i.param.name[0] == 'B' ? "Bminus" : "LagPlus"); });

TEST(Theta, StaysInItsBoxWhenThePlantIsOutside) {
  // The plant's K at 1.3× lies outside the box [0.85, 1.15]: θ̂ goes to the edge and stops there.
  pmilc::config::Scenario s = theta_scenario();
  s.plant.spring_scale = 1.3;
  const pmilc::study::StudyResult r = run(s, 10);
  expect_in_box(r, s.controller.theta);
  EXPECT_EQ(r.trials.back().theta_spring_scale, s.controller.theta.spring_scale_max);
}

}  // namespace
