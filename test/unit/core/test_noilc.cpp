// Norm-optimal ILC: the state-space law (Riccati gain + blocked costate sweep) against
// independent dense solves (QR, and the former dense Cholesky law kept here as the
// reference), restores and jumps, monotone cost, no allocation per tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include <Eigen/QR>
#include <cmath>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/lifted_reference.hpp"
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
  std::printf("[measure] NOILC state space vs dense QR solve, N = 2000: ‖Δu − Δu_dense‖/‖Δu_dense‖ = %.3e\n",
              (t3.u - t2.u - du).norm() / du.norm());
  EXPECT_LE((t3.u - t2.u - du).norm(), 1e-9 * du.norm());
}

// Each trial's u_{i+1} against the dense law applied to trial i's (u_i, ε_i), both read from
// the law's memory (ε_i[r] = e_i[r+d], the last d from trial i+1: alignment), so any plant
// and relative degree will do. Rounding only, different algorithms (Riccati + sweep vs
// Cholesky), cond(H) ≈ 50: 1e-9 of ‖u_{i+1}‖.
void expect_equal_to_dense(const DiscreteStateSpace<2>& m, NoilcWeights w, double x1_0, const char* what) {
  const auto ref = paper_reference(4.0);  // N = 250: dense reference is cheap
  const auto N = static_cast<Eigen::Index>(ref.size());
  const LiftedModel L(m, ref.size());
  const auto d = static_cast<Eigen::Index>(L.relative_degree());
  const reference::DenseNoilc dense(L, w);
  Plant p{m};
  p.x << x1_0, 0.0;
  Noilc c(L, w);
  (void)run_trial(c, p, ref);
  double worst = 0.0;
  for (int i = 2; i <= 6; ++i) {
    const Eigen::MatrixXd before = c.memory().previous_trial();  // trial i−1: u, e
    (void)run_trial(c, p, ref);
    const Eigen::MatrixXd& after = c.memory().previous_trial();  // trial i
    Eigen::VectorXd eps(N);
    eps << before.col(Noilc::ch_e).tail(N - d), after.col(Noilc::ch_e).head(d);
    const Eigen::VectorXd expect = dense.next(before.col(Noilc::ch_u), eps);
    const double rel = (after.col(Noilc::ch_u) - expect).norm() / expect.norm();
    worst = std::max(worst, rel);
    EXPECT_LE(rel, 1e-9) << what << " trial " << i;
  }
  std::printf("[measure] NOILC state space vs dense Cholesky law (%s, d = %td): max relative %.3e\n", what, d, worst);
}

TEST(Noilc, StateSpaceEqualsDenseLiftedLaw) {
  expect_equal_to_dense(pm_model(), NoilcWeights{0.0, kLambda}, 1e-3, "PM, ρ = 0");
  expect_equal_to_dense(pm_model(), NoilcWeights{3e-15, kLambda}, -2e-3, "PM, ρ > 0");
  DiscreteStateSpace<2> m0 = pm_model();  // relative degree 0: direct feedthrough D
  m0.D = 1e-7;  // ≫ rel_tol·max|h|: the lifted model takes d = 0 (printed)
  expect_equal_to_dense(m0, NoilcWeights{1e-15, kLambda}, 1e-3, "D ≠ 0 (d = 0)");
}

// A restored memory (set_has_previous_trial) rebuilds the costate from the buffers, and a
// jump in k rolls the state forward: both give the uninterrupted law's u (1e-12 relative:
// the same arithmetic up to the order of the accumulation).
TEST(Noilc, RestoreAndJumpRebuildTheSweep) {
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const LiftedModel L(pm_model(), N);
  const NoilcWeights w{1e-15, kLambda};
  Plant p{pm_model()};
  p.x << 1e-3, 0.0;
  Noilc a(L, w);
  for (int i = 0; i < 3; ++i) (void)run_trial(a, p, ref);
  Noilc b(L, w), c(L, w);
  for (Noilc* x : {&b, &c}) {
    x->memory().previous_trial_mutable() = a.memory().previous_trial();
    x->set_has_previous_trial(true);
  }
  Controller& ca = a;
  TickOutput oa, ob, oc;
  double worst = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < N; ++k) {
    const TickInput in{k, {p.x(0), p.x(1)}, ref[k]};
    ca.step(in, oa);
    b.step(in, ob);
    if (k < 100 || k >= 700) {  // c skips ticks 100 … 699
      c.step(in, oc);
      worst = std::max({worst, std::abs(oc.u - oa.u), std::abs(ob.u - oa.u)});
    }
    scale = std::max(scale, std::abs(oa.u));
    p.x = p.m.next(p.x, oa.u);
  }
  std::printf("[measure] NOILC restore / jump vs uninterrupted: max |Δu| %.3e Pa of max |u| %.3e Pa\n", worst, scale);
  EXPECT_GT(scale, 1e3);  // learned input of ~ kPa: a real comparison
  EXPECT_LE(worst, 1e-12 * scale);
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

// No N×N matrix: N = 100 000 (100 s at 1 kHz) is built in O(N n³) (the dense law refused N > 4000).
TEST(Noilc, LongTrialsAndBadWeights) {
  const auto m = pm_model();
  const Noilc big(LiftedModel(m, 100000), NoilcWeights{0.0, kLambda});
  EXPECT_EQ(big.trial_length(), 100000u);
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

// Held trials (tripped or paused: the daemon steps the law but skips end_trial) after
// learned trial 1 change nothing the law learns from: u of the next two learned trials
// equals, bit for bit, the run without the held ones (the same arithmetic on the same
// numbers), and every tick does the same O(n²) steps as there, counted by work_steps():
// tick 0 after a held trial restarts the costate from the kept accumulator, no O(N) rebuild.
// Both laws see the same plant inputs in the compared trials (one plant, driven by the held
// run's u); a held trial runs on a copy of the plant, valve shut (u = 0) from N/2 as after a
// trip. d = 1 (PM,
// alignment): no sample of the held trial is read. d = 2: tick 0 reads the not yet measured
// ε[N−1] from row 1 of the current buffer (header), which the held trial overwrote; with
// i.i.c. that row is r[1] − C A x0 (C B = 0) in every trial, so the runs still agree exactly.
void expect_held_trial_changes_nothing(const DiscreteStateSpace<2>& m, bool iic, int held_trials, double min_scale,
                                       const char* what) {
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const LiftedModel L(m, N);
  const NoilcWeights w{1e-15, kLambda};
  Noilc held(L, w), direct(L, w);
  Plant p{m};
  p.iic = iic;
  p.x0 << 1e-3, 0.0;
  p.x = p.x0;
  TickOutput oh, od;
  std::uint64_t max_steps = 0, mismatches = 0, work_differs = 0;
  double scale = 0.0;
  pmilc::test::AllocationScope scope;  // the held-trial restart is real-time code too
  for (int trial = 0; trial < 4 + held_trials; ++trial) {
    const bool hold = trial >= 2 && trial < 2 + held_trials, compare = trial >= 2 + held_trials;
    Plant q = p;  // a held trial runs on a copy: the next starts where trial 1 ended
    Plant& plant = hold ? q : p;
    for (std::size_t k = 0; k < N; ++k) {
      const TickInput in{k, {plant.x(0), plant.x(1)}, ref[k]};
      if (k == 0 && plant.iic) plant.x = plant.x0;
      const std::uint64_t wh = held.work_steps(), wd = direct.work_steps();
      static_cast<Controller&>(held).step(in, oh);
      if (!hold) static_cast<Controller&>(direct).step(in, od);
      if (compare) {
        const std::uint64_t sh = held.work_steps() - wh, sd = direct.work_steps() - wd;
        max_steps = std::max(max_steps, sh);
        work_differs += sh != sd;
        mismatches += oh.u != od.u;  // bit-identical, not a tolerance
        scale = std::max(scale, std::abs(oh.u));
      }
      plant.x = plant.m.next(plant.x, hold && k >= N / 2 ? 0.0 : oh.u);
    }
    if (!hold) {
      static_cast<Controller&>(held).end_trial();
      static_cast<Controller&>(direct).end_trial();
    }
  }
  const std::size_t allocations = scope.allocations();
  std::printf("[measure] NOILC after a held trial (%s, N = %zu): %llu of %zu ticks differ from the run without it,"
              " max %llu O(n²) steps in a tick (max |u| %.3e Pa)\n",
              what, N, static_cast<unsigned long long>(mismatches), 2 * N, static_cast<unsigned long long>(max_steps), scale);
  EXPECT_EQ(allocations, 0u) << what;
  EXPECT_GT(scale, min_scale) << what;  // a learned input of the model's scale: a real comparison
  EXPECT_EQ(mismatches, 0u) << what;
  EXPECT_EQ(work_differs, 0u) << what << ": a tick did other work than without the held trial";
  // Tick 0, the most: d late samples + nb block starts + 7 steps of block 0's inner sweep + 2
  // of block 1's + Δ (18 at N = 500, d = 1); the former rebuild did ≥ 2N − 2 (1008 measured).
  EXPECT_LE(max_steps, held.shift() + held.block_count() + 7 + 2 + 1) << what;
}

TEST(Noilc, HeldTrialReusesTheSweep) {
  expect_held_trial_changes_nothing(pm_model(), false, 1, 1e3, "PM, d = 1, alignment");
  const DiscreteStateSpace<2> m = degree_two_model();
  expect_held_trial_changes_nothing(m, true, 2, 1e-3, "d = 2, i.i.c., two held trials");
}
