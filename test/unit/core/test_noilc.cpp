// Norm-optimal ILC: the per-tick rows against an independent dense solve, monotone
// cost, the size limit, no allocation per tick.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc.hpp"
#include "pmilc/core/reference.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

namespace {
// Drives a Controller over trials on a discrete SISO plant (ZOH PM model by default).
// Alignment (Assumption 3): each trial starts where the last ended. Identical initial
// condition (i.i.c.): the plant is reset to x0 at each trial start; the tick-0 sample
// handed to the law is still the end of the previous trial, y_{i−1}[N], which is what
// the laws read as the last lifted error sample (for a feedforward law the tick-0 sample
// does not move u[0], so the substitution is exact).
struct Plant {
  pmilc::core::DiscreteStateSpace<2> m;
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  Eigen::Vector2d x0 = Eigen::Vector2d::Zero();
  bool iic = false;
};
struct Trial {
  Eigen::VectorXd e;     // lifted error e[r] = x_r1[r+1] − x1[r+1], r = 0..N−1 [m]
  Eigen::VectorXd edot;  // x_r2[r+1] − x2[r+1] [m/s]
  Eigen::VectorXd u;     // applied u[0..N−1] [Pa]
};
inline Trial run_trial(pmilc::core::Controller& c, Plant& p, const pmilc::core::ReferenceTrajectory& ref) {
  const std::size_t N = ref.size();
  Trial t{Eigen::VectorXd(static_cast<Eigen::Index>(N)), Eigen::VectorXd(static_cast<Eigen::Index>(N)),
          Eigen::VectorXd(static_cast<Eigen::Index>(N))};
  pmilc::core::TickOutput out;
  for (std::size_t k = 0; k < N; ++k) {
    const pmilc::core::TickInput in{k, {p.x(0), p.x(1)}, ref[k]};
    if (k == 0 && p.iic) p.x = p.x0;
    c.step(in, out);
    p.x = p.m.next(p.x, out.u);
    const auto r = static_cast<Eigen::Index>(k);
    t.u(r) = out.u;
    t.e(r) = ref[(k + 1) % N].x1 - p.x(0);
    t.edot(r) = ref[(k + 1) % N].x2 - p.x(1);
  }
  c.end_trial();
  return t;
}
inline pmilc::core::DiscreteStateSpace<2> pm_model(double dt = 1e-3) {
  return pmilc::core::nominal_discrete_model(pmilc::core::PhysicalParams{}, 1.8e5,
                                             pmilc::core::DampingBranch::inflation, dt);
}
// (45) at frequency f over one period, sampled at 1 ms: starts at rest at x_r1 = 0.
inline pmilc::core::ReferenceTrajectory paper_reference(double f_Hz) {
  pmilc::core::SineReference s;
  s.frequency_Hz = f_Hz;
  return pmilc::core::sample_sine(s, 1.0 / f_Hz, 1e-3);
}
}  // namespace

// Scale: the PM's G has σ_max ≈ DC gain c/K̄ ≈ 2.3e-7 m/Pa, so σ² ≈ 5e-14 m²/Pa²;
// λ = 1e-15 lets the low-frequency modes converge in a few trials.
constexpr double kLambda = 1e-15;

// u_{i+1} = u_i + (GᵀG + (ρ+λ)I)⁻¹(Gᵀe_i − ρu_i), here solved densely by column-pivoting
// QR (different algorithm from the law's Cholesky). cond(H) ≈ σ²/(ρ+λ) ≈ 50, so 1e-9 relative.
TEST(Noilc, PerTickRowsEqualDenseSolution) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  const NoilcWeights w{2e-16, kLambda};
  Plant p{pm_model()};
  p.x << 1e-3, 0.0;
  Noilc c(L, w);
  (void)run_trial(c, p, ref);
  const Trial t2 = run_trial(c, p, ref);
  const Trial t3 = run_trial(c, p, ref);
  const Eigen::MatrixXd G = L.dense();
  Eigen::MatrixXd H = G.transpose() * G;
  H.diagonal().array() += w.rho + w.lambda;
  const Eigen::VectorXd du = H.colPivHouseholderQr().solve(G.transpose() * t2.e - w.rho * t2.u);
  EXPECT_LE((t3.u - t2.u - du).norm(), 1e-9 * du.norm());
}

// ρ = 0, i.i.c.: e_{i+1} = (I − G(GᵀG+λI)⁻¹Gᵀ) e_i, eigenvalues in (0, 1]: ‖e‖ never grows.
TEST(Noilc, ErrorNormIsMonotoneWithoutInputPenalty) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  p.iic = true;
  Noilc c(L, NoilcWeights{0.0, kLambda});
  double prev = INFINITY, first = 0.0, last = 0.0;
  for (int i = 1; i <= 15; ++i) {
    const double n = run_trial(c, p, ref).e.norm();
    EXPECT_LE(n, prev * (1 + 1e-12)) << "trial " << i;  // 1e-12: rounding only
    prev = n;
    if (i == 1) first = n;
    last = n;
  }
  EXPECT_LT(last, 0.05 * first);
}

// ρ > 0: J_{i+1}(u_{i+1}) ≤ J_{i+1}(u_i) gives ‖e‖² + ρ‖u‖² non-increasing.
TEST(Noilc, CostIsMonotoneWithInputPenalty) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  const NoilcWeights w{1e-15, kLambda};
  Plant p{pm_model()};
  p.iic = true;
  Noilc c(L, w);
  double prev = INFINITY;
  for (int i = 1; i <= 15; ++i) {
    const Trial t = run_trial(c, p, ref);
    const double J = t.e.squaredNorm() + w.rho * t.u.squaredNorm();
    EXPECT_LE(J, prev * (1 + 1e-12)) << "trial " << i;
    prev = J;
  }
}

TEST(Noilc, ConvergesUnderAlignment) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  Noilc c(L, NoilcWeights{0.0, kLambda});
  double first = 0, last = 0;
  for (int i = 1; i <= 20; ++i) {
    last = run_trial(c, p, ref).e.cwiseAbs().maxCoeff();
    if (i == 1) first = last;
  }
  EXPECT_LT(last, 0.05 * first);
}

TEST(Noilc, RefusesHugeTrialsAndBadWeights) {
  const auto m = pm_model();
  EXPECT_THROW(Noilc(LiftedModel(m, 4001), NoilcWeights{0.0, 1.0}), std::invalid_argument);
  const LiftedModel L(m, 50);
  EXPECT_THROW(Noilc(L, NoilcWeights{0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(Noilc(L, NoilcWeights{-1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(Noilc(L, NoilcWeights{std::nan(""), 1.0}), std::invalid_argument);
}

TEST(Noilc, HundredThousandStepsAllocateNothing) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  Noilc c(L, NoilcWeights{1e-16, kLambda});
  Controller& law = c;
  TickOutput out;
  pmilc::test::AllocationScope scope;
  for (std::size_t n = 0; n < 100000; ++n) {
    const std::size_t k = n % ref.size();
    law.step(TickInput{k, {p.x(0), p.x(1)}, ref[k]}, out);
    p.x = p.m.next(p.x, out.u);
    if (k + 1 == ref.size()) law.end_trial();
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(out.u));
}
