// Lifted model y = G u + F x0 against a direct simulation of the discrete system.
#include <gtest/gtest.h>

#include <random>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/lifted_model.hpp"

using namespace pmilc::core;

namespace {
// y[d … N−1+d] by stepping x[t+1] = A x[t] + B u[t], y[t] = C x[t] + D u[t] (u[t ≥ N] = 0).
template <int Nx>
Eigen::VectorXd simulate(const DiscreteStateSpace<Nx>& m, const Eigen::VectorXd& u, const Eigen::Matrix<double, Nx, 1>& x0,
                         std::size_t d) {
  const auto N = u.size();
  Eigen::VectorXd y(N);
  Eigen::Matrix<double, Nx, 1> x = x0;
  for (Eigen::Index t = 0; t < N + static_cast<Eigen::Index>(d); ++t) {
    const double ut = t < N ? u(t) : 0.0;
    if (t >= static_cast<Eigen::Index>(d)) y(t - static_cast<Eigen::Index>(d)) = m.output(x, ut);
    x = m.next(x, ut);
  }
  return y;
}
Eigen::VectorXd random_vector(Eigen::Index n, double scale, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> nd(0.0, scale);
  Eigen::VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = nd(gen);
  return v;
}
// Relative agreement: the sum is O(N) products, each exact to an ulp, so
// ‖Δ‖/‖y‖ ≲ N·eps·(cancellation) — 1e-12 holds for N = 1000 with margin.
constexpr double kRel = 1e-12;
}  // namespace

TEST(LiftedModel, PmModelHasRelativeDegreeOneAndMatchesSimulation) {
  const auto m = nominal_discrete_model(PhysicalParams{}, 1.8e5, DampingBranch::inflation, 1e-3);
  const std::size_t N = 1000;
  const LiftedModel L(m, N);
  EXPECT_EQ(L.relative_degree(), 1u);
  EXPECT_DOUBLE_EQ(L.markov()(0), m.C.dot(m.B));  // diagonal of G = CB
  const Eigen::VectorXd u = random_vector(static_cast<Eigen::Index>(N), 1e4, 1);
  const Eigen::Vector2d x0(2e-3, -0.01);
  const Eigen::VectorXd y_sim = simulate(m, u, x0, 1);
  const Eigen::VectorXd y_lift = L.apply(u) + L.free_response(x0);
  EXPECT_LE((y_lift - y_sim).norm(), kRel * y_sim.norm());
  // The dense G gives the same as the convolution, and is lower-triangular.
  const Eigen::MatrixXd G = L.dense();
  EXPECT_LE((G * u - L.apply(u)).norm(), kRel * L.apply(u).norm());
  EXPECT_EQ(G(0, 1), 0.0);
}

// Third-order system with C B = 0 exactly but C A B = 0.1·1 ≠ 0: relative degree 2,
// G maps u[0..N−1] to y[2..N+1].
TEST(LiftedModel, DetectsRelativeDegreeTwo) {
  DiscreteStateSpace<3> m;
  m.A << 0.9, 0.1, 0.0, 0.0, 0.8, 0.1, 0.0, 0.0, 0.7;
  m.B << 0.0, 1.0, 0.0;
  m.C << 1.0, 0.0, 0.0;
  m.dt_s = 0.05;
  const std::size_t N = 300;
  const LiftedModel L(m, N);
  EXPECT_EQ(L.relative_degree(), 2u);
  EXPECT_NEAR(L.markov()(0), 0.1, 1e-15);  // C A B = A(0,1)·B(1) = 0.1 by hand
  const Eigen::VectorXd u = random_vector(static_cast<Eigen::Index>(N), 1.0, 2);
  const Eigen::Vector3d x0(1.0, -0.5, 0.25);
  const Eigen::VectorXd y_sim = simulate(m, u, x0, 2);
  EXPECT_LE((L.apply(u) + L.free_response(x0) - y_sim).norm(), kRel * y_sim.norm());
}

TEST(LiftedModel, FeedthroughGivesRelativeDegreeZero) {
  DiscreteStateSpace<1> m;
  m.A(0, 0) = 0.5;
  m.B(0) = 1.0;
  m.C(0) = 2.0;
  m.D = 0.3;
  m.dt_s = 1e-3;
  const LiftedModel L(m, 50);
  EXPECT_EQ(L.relative_degree(), 0u);
  const Eigen::VectorXd u = random_vector(50, 1.0, 3);
  Eigen::Matrix<double, 1, 1> x0;
  x0 << 0.7;
  const Eigen::VectorXd y_sim = simulate(m, u, x0, 0);
  EXPECT_LE((L.apply(u) + L.free_response(x0) - y_sim).norm(), kRel * y_sim.norm());
}

// G · (Toeplitz of inverse_markov) = I: the first column of the product is e1.
// 1e-9 relative: forward substitution over N = 1000 with a decaying inverse (minimum-phase
// sampled zero of the PM model) loses a few digits to cancellation.
TEST(LiftedModel, InverseMarkovInvertsG) {
  const auto m = nominal_discrete_model(PhysicalParams{}, 1.8e5, DampingBranch::inflation, 1e-3);
  const LiftedModel L(m, 1000);
  const Eigen::VectorXd g = L.inverse_markov();
  Eigen::VectorXd e1 = Eigen::VectorXd::Zero(1000);
  e1(0) = 1.0;
  EXPECT_LE((L.apply(g) - e1).norm(), 1e-9);
  EXPECT_TRUE(g.allFinite());
}

TEST(LiftedModel, RejectsZeroSystemAndTinyTrial) {
  DiscreteStateSpace<2> m;  // B = 0, C = 0
  m.dt_s = 1e-3;
  EXPECT_THROW(LiftedModel(m, 100), std::invalid_argument);
  const auto pm = nominal_discrete_model(PhysicalParams{}, 1.8e5, DampingBranch::inflation, 1e-3);
  EXPECT_THROW(LiftedModel(pm, 1), std::invalid_argument);
  EXPECT_THROW((void)LiftedModel(pm, 10).apply(Eigen::VectorXd::Zero(9)), std::invalid_argument);
}
