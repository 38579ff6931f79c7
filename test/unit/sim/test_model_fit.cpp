// The shared parameter estimator (core/model_fit.hpp) on simulated muscles (sim backend: friction,
// 0.01 mm quantisation, 0.02 mm noise, 1 tick sensor delay) driven by the identification
// experiment (core/excitation.hpp). Tolerances are issue 15's goals (2 % on every identified
// function over its excited pressure span, lag within 0.5 ms) and issue 14's (θ̂ within 2 %,
// lag within 1 ms); the muscles are not the shipped configs' (seeds 11…, not docs' tables).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <numbers>

#include "identify_run.hpp"

namespace pc = pmilc::core;
namespace pt = pmilc::test;

namespace {

void expect_identifies(const pt::Muscle& m, std::uint64_t seed) {
  const auto ss = pt::muscle_settings(m, seed);
  const pt::Recording r = pt::run_excitation(ss, pt::excitation_for(0.05, 0.1));
  // The experiment: ≤ 90 s, inside the constraints of configs/rig-realistic.toml (ks1 0.05 m, ks2 0.1 m/s).
  EXPECT_LE(static_cast<double>(r.x_m.size()) * ss.tick_s, 90.0);
  EXPECT_LT(r.max_abs_x1, 0.05);
  EXPECT_LT(r.max_abs_x2, 0.1);
  const auto t0 = std::chrono::steady_clock::now();
  const pc::ModelFitResult f = pc::fit_model(pt::fit_data(r, ss));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const pc::PhysicalParams tr = pt::muscle_params(m);
  EXPECT_TRUE(f.complete()) << f.error();
  const std::pair<const pc::AffineFit*, const pc::AffineInPressure*> fns[] = {
      {&f.force, &tr.force}, {&f.spring_low, &tr.spring_low}, {&f.spring_high, &tr.spring_high},
      {&f.damping_inflation, &tr.damping_inflation}, {&f.damping_deflation, &tr.damping_deflation}};
  for (const auto& [fit, truth] : fns) {
    EXPECT_TRUE(fit->identified);
    EXPECT_LT(pt::affine_rel_error(*fit, *truth), 0.02) << "slope " << fit->slope.value << " vs " << truth->slope
                                                        << ", offset " << fit->offset.value << " vs " << truth->offset;
  }
  EXPECT_NEAR(f.lag_s.value, m.lag_s, 0.5e-3);
  EXPECT_TRUE(f.lag_s.identified);
  EXPECT_NEAR(f.x0_m.value, tr.equilibrium_contraction(1.8e5), 0.01 * tr.equilibrium_contraction(1.8e5));
  // The switch of (44) is a jump of K: located to within 1 kPa.
  EXPECT_NEAR(f.switch_pressure_Pa.value, tr.spring_threshold_Pa, 1e3);
  // Held back: the fitted model open loop follows the measured position to within 0.2 mm RMS
  // (sensor noise 0.02 mm; the rest is the model's).
  EXPECT_LT(f.residual.heldback_rms_m, 2e-4);
  std::printf("fit %.2f s (loaded shared machine); held-back output rms %.3g mm\n", secs, 1e3 * f.residual.heldback_rms_m);
}

}  // namespace

TEST(ModelFit, RecoversThePapersMuscle) { expect_identifies({1.0, 1.0, 1.0, 0.01, 49.0}, 11); }

TEST(ModelFit, RecoversAMuscleOffFrom44) { expect_identifies({1.08, 0.88, 1.25, 0.016, 62.0}, 12); }

TEST(ModelFit, NeverExcitedBranchesAreReportedNotGuessed) {
  // 40 s of a rising staircase from P0 (2 kPa every 0.2 s) with a small dither that never
  // lowers the pressure: inflation only, high spring branch only.
  const pt::Muscle m{};
  const auto ss = pt::muscle_settings(m, 13);
  const pt::Recording r = pt::run_on_sim(
      ss, [&](std::size_t k, double, double) { return 1.8e5 + 2e3 * static_cast<double>(k / 200) + 0.0 * static_cast<double>(k); },
      40000);
  const pc::ModelFitResult f = pc::fit_model(pt::fit_data(r, ss));
  EXPECT_FALSE(f.complete());
  EXPECT_FALSE(f.damping_deflation.identified);
  EXPECT_FALSE(f.spring_low.identified);
  EXPECT_TRUE(std::isnan(f.params.damping_deflation.offset));
  EXPECT_TRUE(std::isnan(f.params.spring_low.slope));
  EXPECT_NE(f.error().find("the deflation branch was never excited"), std::string::npos) << f.error();
  EXPECT_NE(f.error().find("low spring branch"), std::string::npos) << f.error();
}

TEST(ModelFit, TooShortALogSaysSo) {
  const auto ss = pt::muscle_settings({}, 14);
  pc::Excitation ex(pt::excitation_for(0.05, 0.1));
  const pt::Recording r = pt::run_on_sim(ss, [&](std::size_t, double x1, double x2) { return ex.command(x1, x2); }, 3000);
  const pc::ModelFitResult f = pc::fit_model(pt::fit_data(r, ss));
  EXPECT_FALSE(f.complete());
  EXPECT_NE(f.error().find("enough usable samples"), std::string::npos) << f.error();
}

// Issue 14's trial-domain θ̂: one 2 s trial (0.5 Hz pressure profile around P0, the shape of one
// trial of the 0–30 mm reference), scale factors against (44).
namespace {
pc::ScaleFitResult fit_one_trial(const pt::Muscle& m, std::uint64_t seed, double dither_Pa, bool hold_F) {
  const auto ss = pt::muscle_settings(m, seed);
  const double P0 = 1.8e5;
  // Settle 2 s at P0, then two cycles; the fit sees the last one. The dither (a 3-tone multisine, what
  // the feedback of a tracking law adds) gives the data the fast content a smooth cycle lacks.
  auto profile = [&](std::size_t k) {
    const double t = static_cast<double>(k) * 1e-3;
    if (t < 2.0) return P0;
    const double w = 2 * std::numbers::pi;
    return P0 + 1.6e5 * 0.5 * (1 - std::cos(std::numbers::pi * (t - 2.0))) +
           dither_Pa * (std::sin(w * 3.1 * t) + std::sin(w * 7.3 * t + 1.0) + std::sin(w * 13.7 * t + 2.0)) / 3.0;
  };
  const pt::Recording all = pt::run_on_sim(ss, [&](std::size_t k, double, double) { return profile(k); }, 6000);
  pt::Recording trial;
  trial.x_m.assign(all.x_m.begin() + 4000, all.x_m.end());
  trial.cmd_Pa.assign(all.cmd_Pa.begin() + 4000, all.cmd_Pa.end());
  pc::ModelFitData d = pt::fit_data(trial, ss);
  d.initial_pressure_Pa = all.applied_Pa[3999];  // the valve's state at the trial boundary
  pc::ModelFitOptions o;
  o.holdout_every = 0;  // one trial: all of it for the fit
  o.min_branch_windows = 5;
  o.prior_lag_s = 0.01;  // the model's τ̂
  const double prior[3] = {hold_F ? m.F : 1.0, 1.0, 1.0};  // F as the identified [model] gives it
  pc::ScaleFitResult f = pc::fit_scales(d, pc::PhysicalParams{}, P0, o, prior,
                                        hold_F ? pc::kScaleK | pc::kScaleB : pc::kScaleF | pc::kScaleK | pc::kScaleB);
  std::printf("dither %.0f Pa: F %.4f ± %.2g  K %.4f ± %.2g  B %.4f ± %.2g  lag %.4f [%.4f, %.4f]\n", dither_Pa,
              f.force.value, f.force.stderr_, f.spring.value, f.spring.stderr_, f.damping.value, f.damping.stderr_,
              f.lag_s.value, f.lag_s.lo, f.lag_s.hi);
  return f;
}
}  // namespace

TEST(ModelFit, ScaleFactorsFromOneTrial) {
  const pt::Muscle m{1.04, 0.92, 1.15, 0.014, 49.0};
  const pc::ScaleFitResult f = fit_one_trial(m, 15, 1e4, true);
  EXPECT_FALSE(f.force.identified);  // held, as asked
  const std::pair<const pc::FitParameter*, double> fs[] = {{&f.spring, m.K}, {&f.damping, m.B}};
  for (const auto& [p, truth] : fs) {
    EXPECT_TRUE(p->identified);
    EXPECT_NEAR(p->value, truth, 0.02 * truth);
  }
  EXPECT_TRUE(f.lag_s.identified);
  EXPECT_NEAR(f.lag_s.value, m.lag_s, 1e-3);
}

TEST(ModelFit, ASmoothTrialIdentifiesLittleAndSaysSo) {
  // No fast content: what the data do not pin is flagged (NaN, to be held), never outside the box.
  const pt::Muscle m{1.04, 0.92, 1.15, 0.014, 49.0};
  const pc::ScaleFitResult f = fit_one_trial(m, 16, 0.0, false);
  for (const pc::FitParameter* p : {&f.force, &f.spring, &f.damping}) {
    if (p->identified) {
      EXPECT_GE(p->value, 0.5);
      EXPECT_LE(p->value, 1.5);
    } else {
      EXPECT_TRUE(std::isnan(p->value));
    }
  }
  EXPECT_FALSE(f.missing.empty());
}

TEST(ModelFit, ScaleFactorsFromTheExperiment) {
  const pt::Muscle m{0.93, 1.1, 0.8, 0.007, 40.0};
  const auto ss = pt::muscle_settings(m, 17);
  const pt::Recording r = pt::run_excitation(ss, pt::excitation_for(0.05, 0.1));
  const pc::ScaleFitResult f = pc::fit_scales(pt::fit_data(r, ss), pc::with_load_weight(pc::PhysicalParams{}, 40.0), 1.8e5);
  EXPECT_TRUE(f.missing.empty());
  EXPECT_NEAR(f.force.value, m.F, 0.02 * m.F);
  EXPECT_NEAR(f.spring.value, m.K, 0.02 * m.K);
  EXPECT_NEAR(f.damping.value, m.B, 0.02 * m.B);
  EXPECT_NEAR(f.lag_s.value, m.lag_s, 0.5e-3);
}
