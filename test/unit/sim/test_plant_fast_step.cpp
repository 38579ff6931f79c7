// Plant::step evaluates ẍ_s from per-tick coefficients (c0, kx, kv, Coulomb) instead of
// the model's formula at each RK4 stage, and runs a substep whose four stages share one
// sgn(v) as the affine map of three basis substeps. Both only reassociate the arithmetic
// of the same RK4 step, so it must track Plant::step_reference (the formula as written,
// stage by stage) to rounding: both models,
// both friction signs and none, end stops, the no-load mass (S = 205), 4 000 ticks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "pmilc/sim/plant.hpp"
#include "pmilc/sim/rng.hpp"

using namespace pmilc;

namespace {
constexpr double kTick = 1e-3;

struct Diff {
  double x_m = 0.0, v_mps = 0.0;
  bool branch_and_stop_agree = true;
};

Diff compare(const sim::PlantSettings& s, double amplitude_Pa) {
  sim::Plant fast(s, kTick), ref(s, kTick);
  sim::GaussianRng rng(11);
  Diff d;
  for (int k = 0; k < 4000; ++k) {
    // A 1 Hz sine (branches alternate, v crosses 0: Coulomb sgn flips) plus chatter.
    const double P = 1.8e5 + amplitude_Pa * std::sin(2.0 * std::numbers::pi * k * kTick) + 5e3 * rng.standard_normal();
    fast.step(P);
    ref.step_reference(P);
    d.x_m = std::max(d.x_m, std::abs(fast.state().x_s_m - ref.state().x_s_m));
    d.v_mps = std::max(d.v_mps, std::abs(fast.state().v_mps - ref.state().v_mps));
    d.branch_and_stop_agree = d.branch_and_stop_agree && fast.state().damping_branch == ref.state().damping_branch &&
                              fast.state().at_end_stop == ref.state().at_end_stop;
  }
  return d;
}
}  // namespace

// Tolerance 1e-12 m / 1e-10 m/s (measured ≤ 4.9e-16 m, 2.4e-15 m/s at S = 5 and ≤ 2.6e-14 m,
// 1.5e-13 m/s at the no-load S = 205): rounding of ~1e-16 relative per substep on x_s ≈ 0.04 m,
// over up to 205 substeps per tick; 40× headroom over the worst measured, and 4 orders of
// magnitude below the 1e-8 m convergence criterion of test_plant_convergence.cpp.
TEST(SimPlantFastStep, EqualsTheFormulaEvaluatedAtEachStageToRounding) {
  for (sim::PlantModel model : {sim::PlantModel::physical, sim::PlantModel::reduced})
    for (int friction = 0; friction < 3; ++friction)
      for (bool no_load : {false, true}) {
        sim::PlantSettings s;
        s.model = model;
        s.friction.enabled = friction > 0;
        s.friction.sign = friction == 2 ? sim::FrictionSign::paper : sim::FrictionSign::physical;
        if (no_load) s.mass_override_kg = 0.1;
        // ±1.7 bar reaches P ≈ 0.1 bar (the lower end stop, x_s = 0) and both spring branches.
        const Diff d = compare(s, 1.7e5);
        std::printf("[measure] model %d friction %d no_load %d: max|Δx_s| = %.3e m, max|Δv| = %.3e m/s\n",
                    static_cast<int>(model), friction, no_load, d.x_m, d.v_mps);
        EXPECT_LT(d.x_m, 1e-12);
        EXPECT_LT(d.v_mps, 1e-10);
        EXPECT_TRUE(d.branch_and_stop_agree);
      }
}

TEST(SimPlantFastStep, ReachesTheLowerEndStopInTheComparison) {
  sim::PlantSettings s;
  sim::Plant p(s, kTick);
  bool stopped = false;
  for (int k = 0; k < 1000; ++k) {
    p.step(1.8e5 + 1.7e5 * std::sin(2.0 * std::numbers::pi * k * kTick));
    stopped = stopped || p.state().at_end_stop;
  }
  EXPECT_TRUE(stopped);  // the premise of the test above: the stop branch is exercised
}
