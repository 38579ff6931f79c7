// Model-inverse ILC (47): one-trial convergence on the exact model, the Ψ contraction,
// divergence of the printed sign, the per-tick recursion against a dense triangular solve
// and against the former O(k) convolution row.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/inverse_ilc.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/lifted_reference.hpp"
#include "pmilc/core/reference.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

#include "test_support/ilc_harness.hpp"

using namespace ilc_harness;

// Ψ = 1 on the exact model from rest (trial 1 plays u = 0, so trial 2 also starts at
// x = 0): y_2 = G G⁻¹ e_1 = r, e_2 = 0 up to rounding. Tolerance 1e-9 of max|e_1|:
// u_2 ≈ G⁻¹r is ~1e8 Pa with |g| up to 1/CB ≈ 7e9 Pa/m, and each output sample sums
// ~1e3 such products, so the rounding floor is ~1e3·eps·‖G‖‖G⁻¹‖ relative ≪ 1e-9.
TEST(InverseIlc, ConvergesInOneTrialOnExactModel) {
  const auto ref = paper_reference(1.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  InverseIlc c(L);
  const Trial t1 = run_trial(c, p, ref);
  const Trial t2 = run_trial(c, p, ref);
  EXPECT_GT(t1.e.cwiseAbs().maxCoeff(), 0.039);  // e_1 = r: peak 40 mm
  EXPECT_LE(t2.e.cwiseAbs().maxCoeff(), 1e-9 * t1.e.cwiseAbs().maxCoeff());
}

// The update row k computed per tick equals a dense triangular solve u_2 − u_1 = Ψ G⁻¹ e_1
// (independent arithmetic: back substitution on the dense G). 1e-9 relative, as above.
TEST(InverseIlc, PerTickRowsEqualDenseSolve) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  p.x << 2e-3, -0.01;
  InverseIlc c(L, InverseIlcOptions{0.7, LearningSign::error, {}});
  const Trial t1 = run_trial(c, p, ref);
  const Trial t2 = run_trial(c, p, ref);
  const Eigen::VectorXd du = 0.7 * L.dense().triangularView<Eigen::Lower>().solve(t1.e);
  EXPECT_LE((t2.u - t1.u - du).norm(), 1e-9 * du.norm());
}

// Recursion vs convolution on every tick of trials 2 … 4 (PM, N = 2000, d = 1; and d = 2),
// with a jump in k in trial 4 (ticks 300 … 1199 skipped: the state is rebuilt from tick 0).
// Same sum, other association: the inverse is stable (sampled zero inside the unit circle),
// so rounding stays ~1e-15 of the largest term; tolerance 1e-10 of max|u|.
void expect_recursion_equals_convolution(const DiscreteStateSpace<2>& m, double min_scale, const char* what) {
  const auto ref = paper_reference(0.5);
  const std::size_t N = ref.size();
  const LiftedModel L(m, N);
  const InverseIlcOptions o{0.6, LearningSign::error, {}};
  InverseIlc c(L, o);
  reference::ConvolutionInverseIlc old(L, o);  // the former O(k) row (lifted_reference.hpp)
  Eigen::Vector2d x(1e-3, 0.0);
  TickOutput out, out_old;
  double worst = 0.0, scale = 0.0;
  for (int trial = 1; trial <= 4; ++trial) {
    for (std::size_t k = 0; k < N; ++k) {
      if (trial == 4 && k >= 300 && k < 1200) continue;
      const TickInput in{k, {x(0), x(1)}, ref[k]};
      c.step(in, out);
      old.step(in, out_old);
      worst = std::max(worst, std::abs(out.u_ilc - out_old.u_ilc));
      scale = std::max(scale, std::abs(out_old.u_ilc));
      x = m.next(x, 0.2 * out_old.u);  // a plant other than the model: the error never vanishes
    }
    c.end_trial();
    old.end_trial();
  }
  std::printf("[measure] inverse ILC recursion vs convolution row (%s): max |Δu| %.3e Pa of max |u| %.3e Pa\n", what,
              worst, scale);
  EXPECT_GT(scale, min_scale) << what;  // a learned input of the model's scale: a real comparison
  EXPECT_LE(worst, 1e-10 * scale) << what;
}

TEST(InverseIlc, RecursionEqualsConvolutionRow) {
  expect_recursion_equals_convolution(pm_model(), 1e3, "PM, d = 1");
  const DiscreteStateSpace<2> m = degree_two_model();
  expect_recursion_equals_convolution(m, 1e-3, "d = 2");
}

// With i.i.c. the error obeys e_{i+1} = (1 − Ψ) e_i exactly on the exact model.
TEST(InverseIlc, ErrorShrinksByOneMinusPsi) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  p.iic = true;
  p.x0 << 1e-3, 0.0;
  p.x = p.x0;
  InverseIlc c(L, InverseIlcOptions{0.5, LearningSign::error, {}});
  Eigen::VectorXd prev = run_trial(c, p, ref).e;
  for (int i = 2; i <= 6; ++i) {
    const Eigen::VectorXd e = run_trial(c, p, ref).e;
    EXPECT_LE((e - 0.5 * prev).norm(), 1e-8 * prev.norm()) << "trial " << i;  // 1e-8: as above, 5 trials deep
    prev = e;
  }
}

// Printed sign u_i = u_{i−1} + ΨG⁻¹z with z = −e: e_{i+1} = (1 + Ψ) e_i — doubles for Ψ = 1.
TEST(InverseIlc, PrintedSignDiverges) {
  const auto ref = paper_reference(2.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  p.iic = true;
  InverseIlc c(L, InverseIlcOptions{1.0, LearningSign::paper_printed, {}});
  const Eigen::VectorXd e1 = run_trial(c, p, ref).e;
  const Eigen::VectorXd e2 = run_trial(c, p, ref).e;
  const Eigen::VectorXd e3 = run_trial(c, p, ref).e;
  EXPECT_LE((e2 - 2.0 * e1).norm(), 1e-9 * e1.norm());
  EXPECT_LE((e3 - 4.0 * e1).norm(), 1e-9 * e1.norm());
}

// Relative degree 2 (CB = 0, CAB ≠ 0): the shift is 2, the lifted window y[2..N+1] wraps
// two samples into the next trial, and one trial from rest still converges exactly.
TEST(InverseIlc, HandlesRelativeDegreeTwo) {
  const DiscreteStateSpace<2> m = degree_two_model();
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const LiftedModel L(m, N);
  ASSERT_EQ(L.relative_degree(), 2u);
  InverseIlc c(L);
  EXPECT_EQ(c.shift(), 2u);
  std::vector<double> y;  // x1 after every tick of three trials (alignment)
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  TickOutput out;
  for (int trial = 0; trial < 3; ++trial) {
    for (std::size_t k = 0; k < N; ++k) {
      c.step(TickInput{k, {x(0), x(1)}, ref[k]}, out);
      x = m.next(x, out.u);
      y.push_back(x(0));  // y[t+1]
    }
    c.end_trial();
  }
  // Lifted error of trial 2: e_2[r] = x_r1[(r+2) mod N] − y_2[r+2]; y at global tick N + r + 2.
  double e2_max = 0.0;
  for (std::size_t r = 0; r < N; ++r) e2_max = std::max(e2_max, std::abs(ref[(r + 2) % N].x1 - y[N + r + 1]));
  EXPECT_LE(e2_max, 1e-9);  // 1e-9 m against a 40 mm reference: rounding, as above
}

TEST(InverseIlc, RejectsBadPsi) {
  const LiftedModel L(pm_model(), 100);
  EXPECT_THROW(InverseIlc(L, InverseIlcOptions{0.0, LearningSign::error, {}}), std::invalid_argument);
  EXPECT_THROW(InverseIlc(L, InverseIlcOptions{std::nan(""), LearningSign::error, {}}), std::invalid_argument);
}

TEST(InverseIlc, HundredThousandStepsAllocateNothing) {
  const auto ref = paper_reference(1.0);
  const LiftedModel L(pm_model(), ref.size());
  Plant p{pm_model()};
  InverseIlc c(L, InverseIlcOptions{0.5, LearningSign::error, {}});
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

// A held trial (tripped or paused: stepped, no end_trial) leaves the law nothing to rebuild:
// tick 0 restarts x from 0 as at every trial start (k = 0: the rebuild loop runs 0 times),
// and ε[N−d …] are read at ticks N−d … of the trial itself. So u of the two learned trials
// after it equals, bit for bit, the run without it. The held trial runs on a copy of the
// plant (valve shut from N/2, as after a trip); d = 2 with alignment, so its rows do differ.
TEST(InverseIlc, HeldTrialChangesNothing) {
  const DiscreteStateSpace<2> m = degree_two_model();
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const LiftedModel L(m, N);
  const InverseIlcOptions o{0.6, LearningSign::error, {}};
  InverseIlc held(L, o), direct(L, o);
  Eigen::Vector2d x(1e-3, 0.0);
  TickOutput oh, od;
  std::size_t mismatches = 0;
  double scale = 0.0;
  for (int trial = 0; trial <= 4; ++trial) {
    const bool hold = trial == 2, compare = trial >= 3;
    Eigen::Vector2d xh = x;  // the held trial's plant: trial 3 starts where trial 1 ended
    Eigen::Vector2d& xp = hold ? xh : x;
    for (std::size_t k = 0; k < N; ++k) {
      const TickInput in{k, {xp(0), xp(1)}, ref[k]};
      held.step(in, oh);
      if (!hold) direct.step(in, od);
      if (compare) {
        mismatches += oh.u != od.u;  // bit-identical, not a tolerance
        scale = std::max(scale, std::abs(oh.u));
      }
      xp = m.next(xp, hold && k >= N / 2 ? 0.0 : 0.2 * oh.u);  // not the model: e never vanishes
    }
    if (!hold) {
      held.end_trial();
      direct.end_trial();
    }
  }
  std::printf("[measure] inverse ILC after a held trial (d = 2): %zu of %zu ticks differ, max |u| %.3e Pa\n", mismatches,
              2 * N, scale);
  EXPECT_GT(scale, 1e-3);  // a learned input of the model's scale: a real comparison
  EXPECT_EQ(mismatches, 0u);
}
