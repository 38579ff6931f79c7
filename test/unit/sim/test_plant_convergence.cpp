// Integration accuracy: the default substep count S is converged (issue 3: < 1e-8 m against
// 10·S on a reference input), and the inverse-dynamics feedforward is right.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "pmilc/sim/feedforward.hpp"
#include "pmilc/sim/plant.hpp"
#include "pmilc/sim/rng.hpp"

using namespace pmilc;

namespace {
constexpr double kTick = 1e-3;

std::vector<double> run(sim::PlantSettings s, int substeps, const std::vector<double>& P) {
  s.substeps_per_tick = substeps;
  sim::Plant plant(s, kTick);
  std::vector<double> x;
  x.reserve(P.size());
  for (double p : P) {
    plant.step(p);
    x.push_back(plant.x_m());
  }
  return x;
}
double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}
// The exact-tracking pressure of a 0.5 Hz sine, 0–20 mm (reachable: 1.6e5 ≤ P ≤ 3.5e5 Pa; it
// crosses the spring threshold, so both K branches and both B branches are exercised), 4 s.
std::vector<double> feedforward(const sim::Plant& probe, const sim::FrictionSettings& f) {
  const core::SineReference ref{0.01, 0.01, 0.5, -std::numbers::pi / 2.0};
  std::vector<core::RefSample> r;
  for (int k = 0; k < 4000; ++k) r.push_back(ref.at(k * kTick));
  return sim::exact_tracking_pressures(probe.params(), probe.x0_m(), r, f).pressure_Pa;
}
}  // namespace

TEST(SimPlantConvergence, DefaultSubstepsAreConvergedOnTheFeedforwardOfASine) {
  for (bool no_load : {false, true}) {
    sim::PlantSettings s;  // friction on (its sgn is the roughest part of the right-hand side)
    if (no_load) s.mass_override_kg = 0.1;
    const sim::Plant probe(s, kTick);
    const int S = probe.substeps_per_tick();
    const std::vector<double> P = feedforward(probe, s.friction);
    const double diff = max_abs_diff(run(s, S, P), run(s, 10 * S, P));
    std::printf("[measure] M = %.4g kg: default S = %d, max|x(S) − x(10S)| = %.3e m\n", probe.params().mass_kg, S,
                diff);
    EXPECT_LT(diff, 1e-8);  // the criterion
  }
}

// A harsher input than any smooth reference: an independent random pressure every tick
// (what a chattering law gives), which excites the fast velocity mode at every tick. Without
// Coulomb friction (whose sgn discontinuity limits RK4 to first order at each velocity
// reversal) the default S still meets 1e-8 m.
TEST(SimPlantConvergence, DefaultSubstepsAreConvergedOnAChatteringInput) {
  sim::GaussianRng rng(7);
  std::vector<double> P;
  for (int k = 0; k < 4000; ++k) P.push_back(1.8e5 + 3e4 * rng.standard_normal());
  for (bool no_load : {false, true}) {
    sim::PlantSettings s;
    s.friction.enabled = false;
    if (no_load) s.mass_override_kg = 0.1;
    const int S = sim::Plant(s, kTick).substeps_per_tick();
    const double diff = max_abs_diff(run(s, S, P), run(s, 10 * S, P));
    std::printf("[measure] chattering input, M %s: S = %d, max diff = %.3e m\n", no_load ? "0.1 kg" : "49 N", S, diff);
    EXPECT_LT(diff, 1e-8);
  }
}

// RK4 at one step per tick is stable only for h·|λ| < 2.785: with the 0.1 kg override
// (|λ| ≈ 3.1e4 s⁻¹) S = 1 blows up, which is why S is chosen from the fastest pole.
TEST(SimPlantConvergence, SingleStepIsUnstableForTheNoLoadMassButNotFor49N) {
  sim::PlantSettings s;
  s.friction.enabled = false;
  s.initial_velocity_mps = 0.01;  // excite the fast mode
  s.end_stop.min_contraction_m = -1e300;  // no stop, to see the raw integrator
  std::vector<double> P(200, 1.8e5);
  EXPECT_LT(std::abs(run(s, 1, P).back()), 1e-3);  // 49 N: h·|λ| = 0.56, stable and decaying
  s.mass_override_kg = 0.1;
  const double x = run(s, 1, P).back();
  EXPECT_TRUE(!std::isfinite(x) || std::abs(x) > 1.0);  // |R(−31)| ≈ 1.4e4 per tick: diverged
}

// The feedforward is the inverse of the plant. On a sine that stays on the high spring
// branch (10–30 mm at 0.5 Hz; the 0–20 mm sine above dips below the threshold, where the K
// jump of (44) leaves states no pressure holds exactly), applying P(t_k + dt/2) over tick k
// (the midpoint removes the zero-order hold's half-tick lag) tracks to O(dt²): bound 1e-7 m
// (measured ≈ 1e-8 m). Sampled at t_k instead, the ZOH lags dt/2: ≈ |ẋ_r|max·dt/2 = 1.57e-5 m.
// The first case makes B branch-independent: with (44)'s B jump (≈ 277 N·s/m at the pressure
// peak), which tick flips inflation→deflation is ambiguous by a few ticks, each worth
// ≈ ΔB·v·dt/(M·|λ|) ≈ 2e-6 m — the third case bounds that effect (measured ≈ 2e-5 m).
TEST(SimPlantConvergence, FeedforwardPressureMakesThePlantTrackTheReference) {
  const core::SineReference ref{0.01, 0.02, 0.5, -std::numbers::pi / 2.0};
  auto tracking_error = [&](sim::PlantSettings s, double shift) {
    s.initial_x_m = ref.at(0.0).x1;  // start on the reference (v = 0 there)
    const sim::Plant probe(s, kTick);
    std::vector<core::RefSample> r;
    for (int k = 0; k < 4000; ++k) r.push_back(ref.at(k * kTick + shift));
    const sim::FeedforwardTrace t = sim::exact_tracking_pressures(probe.params(), probe.x0_m(), r, s.friction);
    EXPECT_GT(t.min_Pa, probe.params().spring_threshold_Pa);  // the premise: one spring branch
    const std::vector<double> x = run(s, probe.substeps_per_tick(), t.pressure_Pa);
    double worst = 0.0;
    for (std::size_t k = 0; k < x.size(); ++k)
      worst = std::max(worst, std::abs(x[k] - ref.at(static_cast<double>(k + 1) * kTick).x1));
    return worst;
  };
  sim::PlantSettings one_b;
  one_b.params.damping_deflation = one_b.params.damping_inflation;
  const double e_mid = tracking_error(one_b, 0.5 * kTick);
  const double e_zoh = tracking_error(one_b, 0.0);
  const double e_44 = tracking_error(sim::PlantSettings{}, 0.5 * kTick);
  std::printf("[measure] feedforward tracking error: midpoint %.3e m, ZOH at t_k %.3e m, midpoint with "
              "(44)'s B branches %.3e m\n", e_mid, e_zoh, e_44);
  EXPECT_LT(e_mid, 1e-7);
  EXPECT_NEAR(e_zoh, 0.01 * std::numbers::pi * 0.5 * kTick, 0.2 * 1.57e-5);  // ±20 %: the first-order estimate
  EXPECT_LT(e_44, 5e-5);  // ≤ ~25 mis-branched ticks' worth
}

// Issue 3 "facts": (45) at 1 Hz, 0–40 mm, with 49 N needs more than the valve's 6e5 Pa.
// Hand value at the peak t = 0.5 s (x = 0.04 m, v = 0, ẍ = −0.02·(2π)² = −0.7896 m/s²,
// x_s = 0.04 + 0.0373758 m, high spring branch): P = (F0 − Mg − Mẍ − K0 x_s)/(K1 x_s − F1).
TEST(SimFeasibility, ExactTrackingOfEquation45At1HzExceedsTheValveRange) {
  const sim::PlantSettings s;
  const sim::Plant probe(s, kTick);
  const core::SineReference ref{};  // (45)
  std::vector<core::RefSample> r;
  for (int k = 0; k < 1000; ++k) r.push_back(ref.at(k * kTick));
  const sim::FeedforwardTrace t = sim::exact_tracking_pressures(probe.params(), probe.x0_m(), r, s.friction);
  const double M = probe.params().mass_kg, xs = 0.04 + probe.x0_m();
  const double a = -0.02 * 4.0 * std::numbers::pi * std::numbers::pi;
  const double hand = (-146.8 - 49.0 - M * a - 1819.6 * xs) / (0.025 * xs - 0.0024);
  sim::FrictionSettings none;  // at t = 0.5 s v ≈ 1e-18 m/s, not 0: sgn would switch Coulomb friction on
  none.enabled = false;
  const sim::FeedforwardTrace tn = sim::exact_tracking_pressures(probe.params(), probe.x0_m(), r, none);
  EXPECT_NEAR(tn.pressure_Pa[500], hand, 1e-9 * hand);  // relative rounding only
  EXPECT_GT(t.max_Pa, 6e5);
  EXPECT_GT(tn.max_Pa, 6e5);
  std::printf("[measure] (45) at 1 Hz, 49 N: exact tracking needs P in [%.4g, %.4g] Pa (max at t = %.3f s); "
              "without friction max %.4g Pa; P at the peak t = 0.5 s: %.4g Pa\n",
              t.min_Pa, t.max_Pa, static_cast<double>(t.argmax) * kTick, tn.max_Pa, t.pressure_Pa[500]);
}
