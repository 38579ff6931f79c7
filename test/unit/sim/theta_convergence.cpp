// Issue 14 item 2: the trial-domain θ̂ of "rcilc" (src/theta) on the sim. configs/rig-realistic.toml with
// the plant off from the model on one factor at each of the box's six K/B/lag edges ([plant.model_error], valve.lag_s against
// [controller.sampled] model_valve_lag_s = 10 ms); θ̂ must reach the plant's truth — K and B factors
// within 2 %, τ̂ within 1 ms (the goal) — by trial 20, stay in its [controller.theta] box, and
// hold what one trial does not identify.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pmilc/config/scenario.hpp"
#include "pmilc/study/runner.hpp"
#include "pmilc/theta/theta.hpp"

#include <cstdio>
#include <vector>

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
  // What one trial identifies (the estimator's 95 % intervals, reported with every trial): on an edge the
  // 0.5 Hz sine excites all three, each interval narrower than the goal's tolerance, so the goal is
  // checked on every factor; a factor not identified would be held (WhatATrialDoesNotIdentifyIsHeld).
  const pmilc::pipeline::ThetaFitReport& f = r.trials[19].theta_fit;  // trial 20's own fit
  std::printf("%s: fit of trial %lld: K %.4f [%.4f, %.4f]  B %.4f [%.4f, %.4f]  lag %.2f [%.2f, %.2f] ms\n", e.name,
              static_cast<long long>(f.trial), f.spring.value, f.spring.lo, f.spring.hi, f.damping.value, f.damping.lo,
              f.damping.hi, f.lag_s.value * 1e3, f.lag_s.lo * 1e3, f.lag_s.hi * 1e3);
  EXPECT_EQ(f.trial, 20);
  EXPECT_TRUE(f.spring.identified && f.damping.identified && f.lag_s.identified);
  EXPECT_LT(f.spring.hi - f.spring.lo, 0.02 * e.K);
  EXPECT_LT(f.damping.hi - f.damping.lo, 0.02 * e.B);
  EXPECT_LT(f.lag_s.hi - f.lag_s.lo, 1e-3);
  EXPECT_NEAR(t20.theta_spring_scale, e.K, 0.02 * e.K);
  EXPECT_NEAR(t20.theta_damping_scale, e.B, 0.02 * e.B);
  EXPECT_NEAR(t20.theta_lag_s, e.lag_s, 1e-3);
  EXPECT_EQ(r.trials[0].theta_spring_scale, 1.0);  // trials 1, 2 run the configured model (the rule: k → k + 2)
  EXPECT_EQ(r.trials[1].theta_spring_scale, 1.0);
  for (const auto& m : r.trials) EXPECT_EQ(m.constraint_violations, 0) << "trial " << m.iteration;
}

INSTANTIATE_TEST_SUITE_P(Edges, ThetaEdge,
                         ::testing::Values(Edge{"K+", 1.10, 1.0, 0.010}, Edge{"B-", 1.0, 0.80, 0.010},
                                           Edge{"lag+", 1.0, 1.0, 0.015}, Edge{"K-", 0.90, 1.0, 0.010},
                                           Edge{"B+", 1.0, 1.20, 0.010}, Edge{"lag-", 1.0, 1.0, 0.007}),
                         [](const auto& i) {
                           std::string n = i.param.name;
                           return (n[0] == 'K' ? std::string("K") : n[0] == 'B' ? std::string("B") : std::string("Lag")) +
                                  (n.back() == '+' ? (n[0] == 'l' ? "Plus" : "plus") : (n[0] == 'l' ? "Minus" : "minus"));
                         });

TEST(Theta, StaysInItsBoxWhenThePlantIsOutside) {
  // The plant's K at 1.3× lies outside the box [0.85, 1.15]: θ̂ goes to the edge and stops there.
  pmilc::config::Scenario s = theta_scenario();
  s.plant.spring_scale = 1.3;
  const pmilc::study::StudyResult r = run(s, 10);
  expect_in_box(r, s.controller.theta);
  EXPECT_EQ(r.trials.back().theta_spring_scale, s.controller.theta.spring_scale_max);
}

}  // namespace

namespace {

// One trial of the loop recorded through the study's on_tick (the sample the law's estimator got and the
// valve command), then fitted once: what one trial identifies, with the estimator's intervals.
pmilc::theta::ThetaUpdate fit_trial(const pmilc::config::Scenario& s, int trial) {
  std::vector<double> x, P;
  double P_before = std::nan("");
  pmilc::study::StudyOptions o;
  o.iterations = trial;
  o.on_tick = [&](const pmilc::study::StudyTick& t) {
    if (t.trial == trial - 1 && t.k + 1 == s.ticks_per_trial()) P_before = t.P_cmd_Pa;
    if (t.trial != trial) return;
    x.push_back(t.x1_measured_m);
    P.push_back(t.P_cmd_Pa);
  };
  (void)pmilc::study::run_study(s, o);
  const pmilc::theta::TrialData d{x, P, {}, P_before};
  const pmilc::theta::ThetaUpdate u = pmilc::theta::update_theta(s, pmilc::theta::initial_theta(s), d, trial);
  const auto& f = u.fit;
  std::printf("trial %d: K %.4f [%.4f, %.4f]%s  B %.4f [%.4f, %.4f]%s  lag %.2f [%.2f, %.2f] ms%s; %s\n", trial,
              f.spring.value, f.spring.lo, f.spring.hi, f.spring.identified ? "" : " (held)", f.damping.value,
              f.damping.lo, f.damping.hi, f.damping.identified ? "" : " (held)", f.lag_s.value * 1e3, f.lag_s.lo * 1e3,
              f.lag_s.hi * 1e3, f.lag_s.identified ? "" : " (held)", f.missing.empty() ? "all identified" : f.missing[0].c_str());
  return u;
}

TEST(Theta, OneTrialIdentifiesKBAndTheLagOnTheNominalPlant) {
  const pmilc::theta::ThetaUpdate u = fit_trial(theta_scenario(), 2);
  EXPECT_TRUE(u.fit.spring.identified);
  EXPECT_TRUE(u.fit.damping.identified);
  EXPECT_TRUE(u.fit.lag_s.identified);
  EXPECT_FALSE(u.fit.force.identified);  // held by design (one trial pins F:K:B's ratios, not their scale)
  // The truth (1, 1, 10 ms) inside each 95 % interval widened by the rounding of the stated 2 % / 1 ms goal.
  EXPECT_NEAR(u.fit.spring.value, 1.0, 0.02);
  EXPECT_NEAR(u.fit.damping.value, 1.0, 0.02);
  EXPECT_NEAR(u.fit.lag_s.value, 0.010, 1e-3);
}

TEST(Theta, WhatATrialDoesNotIdentifyIsHeld) {
  // A still reference (0.05 mm sine): nothing moves enough to pin K, B or τ̂; θ̂ must not drift.
  pmilc::config::Scenario s = theta_scenario();
  s.reference.sine.amplitude_m = 5e-5;
  s.reference.sine.offset_m = 5e-5;
  s.plant.spring_scale = 1.1;  // a truth θ̂ would move to if it were identified
  const pmilc::theta::ThetaUpdate u = fit_trial(s, 2);
  EXPECT_FALSE(u.fit.spring.identified && u.fit.damping.identified && u.fit.lag_s.identified);
  const pmilc::theta::Theta t0 = pmilc::theta::initial_theta(s);
  if (!u.fit.spring.identified) {
    EXPECT_EQ(u.theta.spring_scale, t0.spring_scale);
  }
  if (!u.fit.damping.identified) {
    EXPECT_EQ(u.theta.damping_scale, t0.damping_scale);
  }
  if (!u.fit.lag_s.identified) {
    EXPECT_EQ(u.theta.lag_s, t0.lag_s);
  }
}

}  // namespace
