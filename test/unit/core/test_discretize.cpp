// ZOH discretisation against closed forms and against a fine RK4 integration.
#include <gtest/gtest.h>

#include <cmath>

#include "pmilc/core/discretize.hpp"

using namespace pmilc::core;

// Double integrator ẍ = u: exp([[0,1,0],[0,0,1],[0,0,0]]·dt) is a finite series, so
// Ad = [[1, dt], [0, 1]], Bd = [dt²/2, dt] exactly. Entries are O(1) or smaller;
// Padé scaling-and-squaring is accurate to a few ulp: 1e-15 absolute.
TEST(Discretize, DoubleIntegratorMatchesClosedForm) {
  ContinuousLti<2> c;
  c.A << 0.0, 1.0, 0.0, 0.0;
  c.B << 0.0, 1.0;
  c.C << 1.0, 0.0;
  for (double dt : {1e-4, 1e-3, 0.1, 1.0}) {
    const auto d = discretize_zoh(c, dt);
    EXPECT_NEAR(d.A(0, 0), 1.0, 1e-15);
    EXPECT_NEAR(d.A(0, 1), dt, 1e-15);
    EXPECT_NEAR(d.A(1, 0), 0.0, 1e-15);
    EXPECT_NEAR(d.A(1, 1), 1.0, 1e-15);
    EXPECT_NEAR(d.B(0), dt * dt / 2.0, 1e-15 * std::max(1.0, dt * dt));
    EXPECT_NEAR(d.B(1), dt, 1e-15);
    EXPECT_EQ(d.dt_s, dt);
  }
}

// First-order lag ẋ = −a x + b u: Ad = e^{−a dt}, Bd = b(1 − e^{−a dt})/a.
// Relative 1e-13: exp via Padé vs std::exp/expm1, both within a few ulp.
TEST(Discretize, FirstOrderLagMatchesClosedForm) {
  const double a = 559.0, b = 2.9e-4;
  ContinuousLti<1> c;
  c.A(0, 0) = -a;
  c.B(0) = b;
  c.C(0) = 1.0;
  c.D = 0.25;
  for (double dt : {1e-5, 1e-3, 1e-2}) {
    const auto d = discretize_zoh(c, dt);
    const double ad = std::exp(-a * dt), bd = -b * std::expm1(-a * dt) / a;
    EXPECT_NEAR(d.A(0, 0), ad, 1e-13 * ad);
    EXPECT_NEAR(d.B(0), bd, 1e-13 * bd);
    EXPECT_EQ(d.D, 0.25);  // ZOH leaves the feedthrough unchanged
  }
}

// PM nominal model (3) at P0 = 1.8e5 Pa: one ZOH step against RK4 over the same tick with
// 10 000 substeps (h = 1e-7 s; fastest pole ≈ 559 s⁻¹ so h·|λ| ≈ 6e-5 and RK4's global
// error ~ (h|λ|)⁴ ≈ 1e-17 relative). 1e-12 relative leaves room for rounding over 1e4 steps.
TEST(Discretize, PmModelMatchesFineRk4) {
  const PhysicalParams p;
  const auto cs = nominal_state_space(reduce(p, 1.8e5, DampingBranch::inflation));
  const double dt = 1e-3;
  const auto d = nominal_discrete_model(p, 1.8e5, DampingBranch::inflation, dt);
  auto f = [&](const Eigen::Vector2d& x, double u) -> Eigen::Vector2d { return cs.A * x + cs.B * u; };
  struct Case { Eigen::Vector2d x0; double u; };
  for (const Case& cse : {Case{{1e-3, 0.02}, 0.0}, Case{{0.0, 0.0}, 5e4}, Case{{-4e-3, -0.05}, -2e4}}) {
    Eigen::Vector2d x = cse.x0;
    const int n = 10000;
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d k1 = f(x, cse.u), k2 = f(x + 0.5 * h * k1, cse.u), k3 = f(x + 0.5 * h * k2, cse.u),
                            k4 = f(x + h * k3, cse.u);
      x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    const Eigen::Vector2d zoh = d.next(cse.x0, cse.u);
    EXPECT_NEAR(zoh(0), x(0), 1e-12 * x.cwiseAbs().maxCoeff() + 1e-20);
    EXPECT_NEAR(zoh(1), x(1), 1e-12 * x.cwiseAbs().maxCoeff() + 1e-20);
  }
  // Structure: D = 0, C picks x1, and CB ≠ 0 (so the relative degree is 1).
  EXPECT_EQ(d.D, 0.0);
  EXPECT_GT(d.C.dot(d.B), 0.0);
}

TEST(Discretize, RejectsBadPeriod) {
  ContinuousLti<1> c;
  c.A(0, 0) = -1.0;
  EXPECT_THROW((void)discretize_zoh(c, 0.0), std::invalid_argument);
  EXPECT_THROW((void)discretize_zoh(c, -1e-3), std::invalid_argument);
  EXPECT_THROW((void)discretize_zoh(c, std::nan("")), std::invalid_argument);
  c.A(0, 0) = std::nan("");
  EXPECT_THROW((void)discretize_zoh(c, 1e-3), std::invalid_argument);
}
