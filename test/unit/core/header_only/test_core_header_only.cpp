// The core as an installed user includes it: header-only (compiled.hpp). This translation unit is
// built without PMILC_CORE_COMPILED and without pmilc_core_numerics, so every numerics.hpp function
// below is the inline definition; each is checked against a closed form it must reproduce.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <complex>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/loop_model.hpp"
#include "pmilc/core/numerics.hpp"

#if defined(PMILC_CORE_COMPILED)
#error "test_core_header_only must be built in header-only mode (without PMILC_CORE_COMPILED)"
#endif

namespace pc = pmilc::core;

// ZOH of the double integrator ẍ = u: Ad = [1 dt; 0 1], Bd = [dt²/2; dt] exactly. Tolerance 1e-15 (a few
// ulps of 1): the Padé approximant of a nilpotent matrix's exponential is exact up to rounding.
TEST(CoreHeaderOnly, ZohOfTheDoubleIntegratorIsExact) {
  pc::ContinuousLti<2> c;
  c.A << 0.0, 1.0, 0.0, 0.0;
  c.B << 0.0, 1.0;
  c.C << 1.0, 0.0;
  c.D = 0.0;
  const double dt = 1e-3;
  const pc::DiscreteStateSpace<2> d = pc::discretize_zoh(c, dt);
  EXPECT_NEAR(d.A(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(d.A(0, 1), dt, 1e-15);
  EXPECT_NEAR(d.A(1, 0), 0.0, 1e-15);
  EXPECT_NEAR(d.A(1, 1), 1.0, 1e-15);
  EXPECT_NEAR(d.B(0), dt * dt / 2.0, 1e-15);
  EXPECT_NEAR(d.B(1), dt, 1e-15);
}

// First-order lag τẋ = −x + u (order 1: matrix_exponential<2>): Ad = e^{−dt/τ}, Bd = 1 − e^{−dt/τ}
// (relative 1e-13: the Padé approximant's error at ‖M‖ = dt/τ = 0.1 is ~1e-16, leave room for scaling).
TEST(CoreHeaderOnly, ZohOfAFirstOrderLagMatchesTheClosedForm) {
  pc::ContinuousLti<1> c;
  const double tau = 0.01, dt = 1e-3;
  c.A << -1.0 / tau;
  c.B << 1.0 / tau;
  c.C << 1.0;
  c.D = 0.0;
  const pc::DiscreteStateSpace<1> d = pc::discretize_zoh(c, dt);
  EXPECT_NEAR(d.A(0, 0), std::exp(-dt / tau), 1e-13);
  EXPECT_NEAR(d.B(0), 1.0 - std::exp(-dt / tau), 1e-13);
}

// A rotation scaled by 0.9 has the eigenvalues 0.9·e^{±jπ/6}: spectral radius 0.9 (1e-14: QR rounding).
TEST(CoreHeaderOnly, EigenvaluesAndSpectralRadiusOfAScaledRotation) {
  const double a = 3.14159265358979323846 / 6.0;
  Eigen::MatrixXd R(2, 2);
  R << 0.9 * std::cos(a), -0.9 * std::sin(a), 0.9 * std::sin(a), 0.9 * std::cos(a);
  Eigen::VectorXcd lambda;
  ASSERT_TRUE(pc::numerics::eigenvalues(R, lambda));
  ASSERT_EQ(lambda.size(), 2);
  for (Eigen::Index i = 0; i < 2; ++i) {
    EXPECT_NEAR(std::abs(lambda(i)), 0.9, 1e-14);
    EXPECT_NEAR(std::abs(std::arg(lambda(i))), a, 1e-14);
  }
  EXPECT_NEAR(pc::spectral_radius(R), 0.9, 1e-14);
  Eigen::MatrixXcd V;
  ASSERT_TRUE(pc::numerics::eigen_decomposition(R, lambda, V));
  const Eigen::MatrixXcd residual = R.cast<std::complex<double>>() * V - V * lambda.asDiagonal();
  EXPECT_LT(residual.norm(), 1e-14);
}

// Complex LU: the solution of a well-posed system; an exactly singular matrix is refused (rcond 0).
TEST(CoreHeaderOnly, ComplexSolvesAndTheConditionGate) {
  Eigen::MatrixXcd A(2, 2);
  A << std::complex<double>(2.0, 1.0), 1.0, 0.0, std::complex<double>(0.0, 3.0);
  Eigen::VectorXcd b(2);
  b << std::complex<double>(1.0, 0.0), std::complex<double>(0.0, 6.0);
  // x1 = 6j/3j = 2; x0 = (1 − 2)/(2 + j) = −(2 − j)/5
  const std::complex<double> x0 = pc::numerics::first_of_solution(A, b);
  EXPECT_NEAR(std::abs(x0 - std::complex<double>(-0.4, 0.2)), 0.0, 1e-15);
  Eigen::VectorXcd x;
  ASSERT_TRUE(pc::numerics::solve_if_conditioned(A, b, 1e-10, x));
  EXPECT_NEAR(std::abs(x(1) - 2.0), 0.0, 1e-15);
  Eigen::MatrixXcd S(2, 2);
  S << 1.0, 2.0, 2.0, 4.0;
  Eigen::VectorXcd untouched = Eigen::VectorXcd::Constant(2, 7.0);
  EXPECT_FALSE(pc::numerics::solve_if_conditioned(S, b, 1e-10, untouched));
  EXPECT_EQ(untouched(0), std::complex<double>(7.0));
}
