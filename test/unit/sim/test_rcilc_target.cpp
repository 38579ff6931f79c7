// Issue 9's guard: the product's "rcilc" (core/rcilc_sampled.hpp) on the target scenario
// (configs/rig-realistic.toml rebuilt here in code: plant (1)/(44) with friction, 49 N, valve
// 0–6 bar with a 10 ms lag, sensor 0.01 mm / 0.02 mm RMS / 1 tick, filtered-difference velocity
// at 20 Hz, 0–30 mm at 0.5 Hz, 1 kHz), 100 trials back to back, measured on the TRUE state.
// ~2 s of test time. Thresholds are issue 9's goals, not measured values.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pmilc/core/estimator.hpp"
#include "pmilc/core/rcilc_paper.hpp"  // sigma_factor (the CEF check)
#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/sim/sim_backend.hpp"

namespace pc = pmilc::core;
namespace ps = pmilc::sim;

TEST(RcilcTarget, HundredTrialsZeroViolationsEndBelowPoint15mm) {
  const double dt = 1e-3, P0 = 1.8e5;
  const pc::ReferenceTrajectory ref =
      pc::sample_sine(pc::SineReference{0.015, 0.015, 0.5, -std::numbers::pi / 2}, 2.0, dt);
  ps::SimSettings ss;
  ss.tick_s = dt;
  ss.plant.params = pc::PhysicalParams{};
  ss.plant.load_weight_N = 49.0;
  ss.plant.mass_override_kg = ss.plant.params.mass_kg;
  ss.plant.nominal_pressure_Pa = P0;
  ss.plant.friction.enabled = true;
  ss.plant.friction.coulomb_mps2 = 0.02;
  ss.plant.friction.viscous_per_s = 2.0;
  ss.plant.friction.sign = ps::FrictionSign::physical;
  ss.valve.min_pressure_Pa = 0.0;
  ss.valve.max_pressure_Pa = 6e5;
  ss.valve.lag_time_constant_s = 0.01;
  ss.sensor.quantisation_m = 1e-5;
  ss.sensor.noise_std_m = 2e-5;
  ss.sensor.delay_ticks = 1;
  ss.sensor.seed = 7;  // not a seed of docs/control.md's tables
  ss.safe_pressure_Pa = P0;
  ps::SimBackend plant(ss);
  std::string err;
  ASSERT_TRUE(plant.configure(&err) && plant.activate(&err)) << err;

  pc::FilteredDifference est(dt, 20.0);
  pc::SampledRcilcSettings s;  // configs/rig-realistic.toml [controller.rcilc] kb/κ1 + [controller.sampled]
  s.kb1 = 0.005;
  s.kb2 = 0.035;
  s.kappa1 = 3.0;
  s.kappa2 = 8.0;  // learning_gain_window_s = 0, switch_guard_s = 0.05: the defaults, as in the config
  s.learning_gain = 0.3;
  s.q_sigma_s = 0.05;
  s.measurement_delay_ticks = 1;
  s.model_valve_lag_s = 0.01;
  pc::LoopEstimator le;
  le.kind = pc::LoopEstimatorKind::filtered_difference;
  le.fd_alpha = est.alpha();
  pc::SampledRcilc law(s, pc::PhysicalParams{}, ref, pc::LoopTiming{dt, 0.01, 1}, le);

  pmilc::hal::SensorSample sample;
  std::int64_t now = 0;
  (void)plant.read(now, sample);
  est.reset(sample.position_m);
  double u_prev = 0.0;
  long violations = 0, breaches_after_1 = 0;
  double worst_from_20 = 0.0, worst_gain_ratio = 0.0;
  for (int trial = 1; trial <= 100; ++trial) {
    for (std::size_t k = 0; k < ref.size(); ++k) {
      const ps::TrueState ts = plant.true_state();
      (void)plant.read(now, sample);
      const pc::StateEstimate e = est.update(sample.position_m, u_prev);
      pc::TickInput in;
      in.k = k;
      in.ref = ref[k];
      in.x = {e.x1_hat, e.x2_hat};
      pc::TickOutput out;
      law.step(in, out);
      (void)plant.write(now, pmilc::hal::ValveCommand{P0 + out.u, true});
      now += 1'000'000;
      u_prev = out.u;
      const double z1 = ts.x_m - ref[k].x1;
      const pc::SigmaFactor sf = pc::sigma_factor(z1, s.kb1, pc::SigmaForm::squared);
      const double z2 = ts.v_mps - (ref[k].x2 - s.kappa1 * z1 * sf.c);
      if (std::abs(ts.x_m) >= 0.05 || std::abs(ts.v_mps) >= 0.1) ++violations;  // (9), ks = (0.05, 0.1)
      if (trial >= 2 && (std::abs(z1) >= s.kb1 || std::abs(z2) >= s.kb2 || out.barrier_breached)) ++breaches_after_1;
      if (trial >= 20) worst_from_20 = std::max(worst_from_20, std::abs(z1));
      worst_gain_ratio = std::max(worst_gain_ratio, law.last_output().gain_ratio);
    }
    law.end_trial();
  }
  EXPECT_EQ(violations, 0);
  EXPECT_EQ(breaches_after_1, 0);
  EXPECT_LE(worst_from_20, 0.15e-3);               // issue 9: ≤ 0.15 mm in every trial 20–100
  EXPECT_LE(worst_gain_ratio, 0.5 * (1 + 1e-12));  // η = 0.5 of the sampled-loop limit, every tick
}
