// Physics of the simulated plant: fixed point, damping/energy, branch memory, end stops.
#include <gtest/gtest.h>

#include <cmath>

#include "pmilc/sim/plant.hpp"

using namespace pmilc;
using core::DampingBranch;

namespace {
constexpr double kTick = 1e-3;
sim::PlantSettings frictionless() {
  sim::PlantSettings s;
  s.friction.enabled = false;
  return s;
}
}  // namespace

// (2): x = 0 under P0 is an equilibrium, so 10 s of integration must not move it. The only
// drift source is the rounding of ẍ(x0) (≈1e-16·F/M ≈ 1e-14 m/s²), worth ≈1e-17 m after
// dividing by K/M; 1e-12 m leaves a wide margin.
TEST(SimPlant, EquilibriumIsAFixedPointForTenSeconds) {
  for (sim::PlantModel model : {sim::PlantModel::physical, sim::PlantModel::reduced}) {
    sim::PlantSettings s;  // friction on: sgn(0) = 0, so it exerts nothing at rest
    s.model = model;
    sim::Plant p(s, kTick);
    for (int k = 0; k < 10000; ++k) {
      p.step(s.nominal_pressure_Pa);
      ASSERT_LE(std::abs(p.x_m()), 1e-12) << "tick " << k;
    }
    EXPECT_LE(std::abs(p.state().v_mps), 1e-12);
  }
}

// Overdamped (ζ = B/(2√(KM)) ≈ 6.4 at 3e5 Pa, ≈ 4.8 at 1e5 Pa): the step response from rest is
// monotone and ends at the equilibrium (2) of the new pressure. The energy
// V = ½Mv² + ½K(P)(x_s − x_e)² obeys dV/dt = −B v² ≤ 0 at constant P.
TEST(SimPlant, PressureStepSettlesMonotonicallyToEquation2WithDecreasingEnergy) {
  for (double P : {3.0e5, 1.0e5}) {  // an inflation step (high K branch) and a deflation step (low K branch)
    sim::Plant p(frictionless(), kTick);
    const core::PhysicalParams& pp = p.params();
    const double xe = pp.equilibrium_contraction(P);
    const double M = pp.mass_kg, K = pp.spring(P);
    const double dir = P > p.nominal_pressure_Pa() ? 1.0 : -1.0;
    double prev_x = p.state().x_s_m;
    double prev_V = 0.5 * K * (prev_x - xe) * (prev_x - xe);
    for (int k = 0; k < 10000; ++k) {
      p.step(P);
      const double x = p.state().x_s_m, v = p.state().v_mps;
      // 1e-15 m: rounding of x_s ≈ 0.05 m is 7e-18 m; the bound only forbids real reversals.
      ASSERT_GE(dir * (x - prev_x), -1e-15) << "P = " << P << " tick " << k;
      const double V = 0.5 * M * v * v + 0.5 * K * (x - xe) * (x - xe);
      // RK4's energy error per step is far below 1e-12 of V0 (≈ 2 J) at h·|λ| = 0.12.
      ASSERT_LE(V, prev_V * (1.0 + 1e-12) + 1e-30) << "P = " << P << " tick " << k;
      prev_x = x;
      prev_V = V;
    }
    // Slow pole ≈ K/B ≥ 3.3 s⁻¹: after 10 s the residual is < e^-33 · 0.04 m ≈ 2e-16 m.
    EXPECT_NEAR(p.state().x_s_m, xe, 1e-12) << "P = " << P;
    EXPECT_EQ(p.state().damping_branch, P > p.nominal_pressure_Pa() ? DampingBranch::inflation
                                                                     : DampingBranch::deflation);
  }
}

// Physical friction opposes motion: it stops the muscle inside the Coulomb dead band before
// x_e, |x_e − x_s| ≤ M·m/K(P); the paper's sign (+d) would push it past x_e instead.
TEST(SimPlant, CoulombFrictionStopsInsideTheDeadBandOnTheApproachSide) {
  const double P = 3.0e5;
  for (sim::FrictionSign sign : {sim::FrictionSign::physical, sim::FrictionSign::paper}) {
    sim::PlantSettings s;
    s.friction.sign = sign;
    sim::Plant p(s, kTick);
    const double xe = p.params().equilibrium_contraction(P);
    const double band = p.params().mass_kg * s.friction.coulomb_mps2 / p.params().spring(P);  // ≈ 1.07e-5 m
    for (int k = 0; k < 10000; ++k) p.step(P);
    const double gap = xe - p.state().x_s_m;  // > 0: short of x_e (approach from below)
    if (sign == sim::FrictionSign::physical) {
      EXPECT_GE(gap, -1e-12);
      EXPECT_LE(gap, band * (1.0 + 1e-6));
    } else {
      EXPECT_LE(gap, 1e-12);  // anti-friction: overshoots
      EXPECT_GE(gap, -band * (1.0 + 1e-6));
    }
  }
  // The friction term itself: physical opposes the velocity, paper aids it.
  sim::FrictionSettings f;
  EXPECT_DOUBLE_EQ(sim::friction_acceleration(f, 0.1), -(0.02 + 2.0 * 0.1));
  EXPECT_DOUBLE_EQ(sim::friction_acceleration(f, -0.1), 0.02 + 2.0 * 0.1);
  EXPECT_DOUBLE_EQ(sim::friction_acceleration(f, 0.0), 0.0);
  f.sign = sim::FrictionSign::paper;
  EXPECT_DOUBLE_EQ(sim::friction_acceleration(f, 0.1), 0.02 + 2.0 * 0.1);
}

// B follows the sign of the pressure change and is remembered while P is unchanged —
// across any number of ticks (trial boundaries are invisible to the plant).
TEST(SimPlant, DampingBranchFollowsSignOfPressureChangeAndIsRemembered) {
  sim::Plant a(frictionless(), kTick);
  EXPECT_EQ(a.state().damping_branch, DampingBranch::inflation);  // the configured initial branch
  a.step(2.0e5);
  EXPECT_EQ(a.state().damping_branch, DampingBranch::inflation);
  a.step(1.9e5);
  EXPECT_EQ(a.state().damping_branch, DampingBranch::deflation);
  const sim::PlantState at_hold = a.state();
  for (int k = 0; k < 2000; ++k) {  // two 1 s trials at constant pressure
    a.step(1.9e5);
    ASSERT_EQ(a.state().damping_branch, DampingBranch::deflation);
  }
  a.step(1.9e5 + 1.0);
  EXPECT_EQ(a.state().damping_branch, DampingBranch::inflation);

  // The dynamics used the remembered branch: a plant started at the hold state on the
  // deflation branch reproduces the hold bit for bit; one on the inflation branch does not.
  auto replay = [&](DampingBranch br) {
    sim::PlantSettings s = frictionless();
    s.initial_x_m = at_hold.x_s_m - a.x0_m();
    s.initial_velocity_mps = at_hold.v_mps;
    s.initial_pressure_Pa = 1.9e5;
    s.initial_damping_branch = br;
    sim::Plant b(s, kTick);
    for (int k = 0; k < 2000; ++k) b.step(1.9e5);
    return b.state();
  };
  sim::Plant a2(frictionless(), kTick);
  a2.step(2.0e5);
  a2.step(1.9e5);
  for (int k = 0; k < 2000; ++k) a2.step(1.9e5);
  EXPECT_EQ(replay(DampingBranch::deflation).x_s_m, a2.state().x_s_m);
  EXPECT_EQ(replay(DampingBranch::deflation).v_mps, a2.state().v_mps);
  // B at 1.9e5 Pa: 2800.9 (inflation) vs 2830.9 N·s/m (deflation): a visible difference.
  EXPECT_GT(std::abs(replay(DampingBranch::inflation).x_s_m - a2.state().x_s_m), 1e-9);
}

// (3) is the exact deviation form of (1) while the branches stay those of P0, so the two
// plant options agree to rounding on an input that stays above the spring threshold.
TEST(SimPlant, ReducedPlantEqualsPhysicalPlantOnTheNominalBranches) {
  sim::PlantSettings s = frictionless();
  sim::Plant phys(s, kTick);
  s.model = sim::PlantModel::reduced;
  sim::Plant red(s, kTick);
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    // Rising only (inflation branch throughout), 1.8e5 → 3.3e5 Pa, above the threshold.
    const double P = 1.8e5 + 50.0 * k;
    phys.step(P);
    red.step(P);
    worst = std::max(worst, std::abs(phys.x_m() - red.x_m()));
  }
  // Same ODE, different rounding (x vs x_s form): differences ~1e-16·x_s per step, 3000 steps.
  EXPECT_LT(worst, 1e-12);
}

// Static reach (issue 3 "facts"): under the valve maximum 6e5 Pa the 49 N plant settles at
// x_s = (2) at 6e5 = (1440 − 146.8 − 49)/16819.6 = 0.073973 m, i.e. x ≈ 0.0366 m < ks1 = 0.05 m.
TEST(SimPlant, StaticReachAtValveMaximumIsEquation2AndBelowTheConstraint) {
  sim::Plant p(frictionless(), kTick);
  for (int k = 0; k < 10000; ++k) p.step(6.0e5);
  const double hand = (0.0024 * 6e5 - 146.8 - 49.0) / (0.025 * 6e5 + 1819.6);
  EXPECT_NEAR(p.state().x_s_m, hand, 1e-9);  // 1e-9 m: the gravity constant 9.81 makes M·g = 49 N to 1e-14 N
  EXPECT_NEAR(p.x_m(), hand - (285.2 - 49.0) / 6319.6, 1e-9);
  EXPECT_LT(p.x_m(), 0.05);
}

// End stop: at P = 0 (vented) (1) would settle at x_s = (−146.8 − 49)/39542 ≈ −4.95 mm, a
// stretched muscle outside the identified range. The stop holds x_s = 0 with no velocity
// into it, and the state never becomes non-finite.
TEST(SimPlant, VentedMuscleRestsOnTheLowerEndStop) {
  sim::Plant p(sim::PlantSettings{}, kTick);
  for (int k = 0; k < 5000; ++k) {
    p.step(0.0);
    ASSERT_GE(p.state().x_s_m, 0.0);
    ASSERT_TRUE(std::isfinite(p.state().v_mps));
  }
  EXPECT_EQ(p.state().x_s_m, 0.0);
  EXPECT_EQ(p.state().v_mps, 0.0);
  EXPECT_TRUE(p.state().at_end_stop);
  // Re-pressurising lifts it off the stop again.
  for (int k = 0; k < 10000; ++k) p.step(1.8e5);  // slow pole 2.26 s⁻¹: e^-22.6 of the 37 mm left
  EXPECT_FALSE(p.state().at_end_stop);
  EXPECT_NEAR(p.x_m(), 0.0, 2e-5);  // within the Coulomb dead band M·m/K ≈ 1.6e-5 m
}

// Mass from the load weight, or the override: x0 follows (2) with that M.
TEST(SimPlant, MassFromLoadWeightOrOverride) {
  sim::PlantSettings s;
  s.load_weight_N = 98.1;
  EXPECT_NEAR(sim::Plant(s, kTick).params().mass_kg, 10.0, 1e-12);
  s.mass_override_kg = 0.1;
  sim::Plant p(s, kTick);
  EXPECT_DOUBLE_EQ(p.params().mass_kg, 0.1);
  EXPECT_NEAR(p.x0_m(), (285.2 - 0.1 * 9.81) / 6319.6, 1e-15);
  // 0.1 kg makes the velocity pole ≈ −3.1e4 s⁻¹: the automatic S keeps h·|λ| ≤ 0.15.
  EXPECT_LE(kTick / p.substeps_per_tick() * sim::fastest_pole_magnitude(p.params(), 0.0, 6e5, 2.0), 0.15);
}

TEST(SimPlant, BadSettingsAreRejectedWithAMessage) {
  auto msg = [](sim::PlantSettings s, double tick = kTick) {
    try {
      sim::Plant p(s, tick);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  sim::PlantSettings s;
  EXPECT_NE(msg(s, 0.0).find("tick_s"), std::string::npos);
  s.mass_override_kg = -1.0;
  EXPECT_NE(msg(s).find("mass_override_kg"), std::string::npos);
  s = {};
  s.nominal_pressure_Pa = std::nan("");
  EXPECT_NE(msg(s).find("nominal_pressure_Pa"), std::string::npos);
  s = {};
  s.initial_x_m = -1.0;
  EXPECT_NE(msg(s).find("end stops"), std::string::npos);
  EXPECT_THROW((void)sim::parse_friction_sign("backwards"), std::invalid_argument);
  EXPECT_EQ(sim::parse_friction_sign("paper"), sim::FrictionSign::paper);
  EXPECT_EQ(sim::parse_plant_model("reduced"), sim::PlantModel::reduced);
}
