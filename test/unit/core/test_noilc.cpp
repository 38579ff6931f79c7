// Norm-optimal ILC: the per-tick rows against an independent dense solve, monotone
// cost, the size limit, no allocation per tick.
#include <gtest/gtest.h>

#include <cstdio>

#include <Eigen/QR>
#include <cmath>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc.hpp"
#include "pmilc/core/reference.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

#include "test_support/ilc_harness.hpp"

using namespace ilc_harness;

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

// LiftedModel::gram() (O(N²) recurrence) against the dense product GᵀG: the same terms in
// another order, so rounding only: 1e-13 of the largest entry (measured 4e-15).
TEST(Noilc, ToeplitzGramEqualsTheDenseProduct) {
  const LiftedModel L(pm_model(), 2000);
  const Eigen::MatrixXd G = L.dense();
  const Eigen::MatrixXd dense = G.transpose() * G;
  const Eigen::MatrixXd fast = L.gram();
  const double rel = (fast - dense).cwiseAbs().maxCoeff() / dense.cwiseAbs().maxCoeff();
  std::printf("[measure] gram vs dense GᵀG, N = 2000: max relative difference %.3e\n", rel);
  EXPECT_LT(rel, 1e-13);
  EXPECT_TRUE(fast.isApprox(fast.transpose(), 0.0)) << "exactly symmetric";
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
