#include <gtest/gtest.h>

#include <cmath>
#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reduced_model.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

// Hand computation from (44) with a 49 N load at P0 = 1.8e5 Pa (high spring branch):
// K = 0.025·1.8e5 + 1819.6 = 6319.6 N/m, F = 0.0024·1.8e5 − 146.8 = 285.2 N,
// x0 = (285.2 − 49)/6319.6 = 0.037376 m  — not the 0.032 m the paper states.
TEST(PhysicalModel, EquilibriumMatchesHandComputation) {
  const PhysicalParams p;
  EXPECT_NEAR(p.load_weight_N(), 49.0, 1e-12);
  EXPECT_NEAR(p.spring(1.8e5), 6319.6, 1e-9);
  EXPECT_NEAR(p.contraction_force(1.8e5), 285.2, 1e-9);
  EXPECT_NEAR(p.equilibrium_contraction(1.8e5), (285.2 - 49.0) / 6319.6, 1e-15);
  EXPECT_GT(std::abs(p.equilibrium_contraction(1.8e5) - 0.032), 5e-3);
}

TEST(PhysicalModel, EquilibriumIsAFixedPointOfTheDynamics) {
  const PhysicalParams p;
  for (double P : {1.0e5, 1.75e5, 1.8e5, 3e5, 6e5}) {
    const double x0 = p.equilibrium_contraction(P);
    for (DampingBranch b : {DampingBranch::inflation, DampingBranch::deflation})
      EXPECT_NEAR(p.acceleration(x0, 0.0, P, b), 0.0, 1e-10) << "P = " << P;
  }
}

TEST(PhysicalModel, SpringIsPiecewiseAtThreshold) {
  const PhysicalParams p;
  const double th = p.spring_threshold_Pa;
  EXPECT_EQ(p.spring_branch(th), SpringBranch::low);
  EXPECT_EQ(p.spring_branch(std::nextafter(th, 1e9)), SpringBranch::high);
  // The jump K_high − K_low at the threshold ≈ 2649 N/m (issue facts).
  EXPECT_NEAR(p.spring_high.at(th) - p.spring_low.at(th), 2649.0, 1.0);
}

// (3) is the exact deviation form of (1) while the branches do not change:
// compare ẍ of both at random states near equilibrium.
TEST(ReducedModel, MatchesPhysicalModelOnTheSameBranch) {
  const PhysicalParams p;
  const double P0 = 1.8e5;
  for (DampingBranch db : {DampingBranch::inflation, DampingBranch::deflation}) {
    const ReducedModel m = reduce(p, P0, db);
    for (double x : {-0.004, 0.0, 0.003})
      for (double v : {-0.05, 0.0, 0.08})
        for (double u : {0.0, 2e4, 1e5}) {
          const double phys = p.acceleration(m.x0_m + x, v, P0 + u, db);
          const double red = m.acceleration(x, v, u);
          EXPECT_NEAR(red, phys, 1e-9 * (1 + std::abs(phys))) << x << " " << v << " " << u;
        }
  }
}

TEST(ReducedModel, CoefficientsAtNominalPressure) {
  const PhysicalParams p;
  const ReducedModel m = reduce(p, 1.8e5, DampingBranch::inflation);
  const double M = 49.0 / 9.81;
  EXPECT_NEAR(m.Kbar, 6319.6 / M, 1e-9);
  EXPECT_NEAR(m.Bbar, (-1.52e-4 * 1.8e5 + 2829.76) / M, 1e-9);
  EXPECT_NEAR(m.c, (0.0024 - 0.025 * m.x0_m) / M, 1e-15);
  EXPECT_NEAR(m.c, 2.93e-4, 0.01e-4);
  // Velocity pole of s² + B̄s + K̄ ≈ −559 s⁻¹ (issue facts).
  const double fast_pole = (-m.Bbar - std::sqrt(m.Bbar * m.Bbar - 4 * m.Kbar)) / 2;
  EXPECT_NEAR(fast_pole, -559.0, 1.0);
}

TEST(ReducedModel, BoundsContainEveryGridModel) {
  const PhysicalParams p;
  const auto b = reduced_model_bounds(p, 1.0e5, 6e5, 0.05, 0.18);
  for (double P = 1.0e5; P <= 6e5; P += 1234.5) {
    const ReducedModel m = reduce(p, P, DampingBranch::deflation);
    EXPECT_TRUE(b.Bbar.contains(m.Bbar));
    EXPECT_TRUE(b.c.contains(m.c));
    EXPECT_TRUE(b.Kbar.contains(m.Kbar));
  }
  EXPECT_LT(b.c.lo, b.c.hi);
}

TEST(PhysicalModel, AccelerationDoesNotAllocate) {
  const PhysicalParams p;
  pmilc::test::AllocationScope scope;
  double acc = 0;
  for (int i = 0; i < 100000; ++i) acc += p.acceleration(0.03 + 1e-8 * i, 0.01, 1.8e5, DampingBranch::inflation);
  EXPECT_TRUE(std::isfinite(acc));
  EXPECT_EQ(scope.allocations(), 0u);
}
