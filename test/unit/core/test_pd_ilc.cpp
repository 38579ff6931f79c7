// PD-ILC (46) on the ZOH PM model: the one-tick shift, contraction where theory says,
// divergence of the printed sign, no allocation per tick.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/pd_ilc.hpp"
#include "pmilc/core/reference.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

#include "test_support/ilc_harness.hpp"

using namespace ilc_harness;

namespace {
// The paper's simulation gains (V.B).
constexpr PdIlcGains kPaperGains{6e6, 2e6};

// T = ΓG_p + ΥG_v: the lifted map from Δu to Δ(Γe + Υė) (position and velocity outputs).
Eigen::MatrixXd learning_operator(const DiscreteStateSpace<2>& m, std::size_t N, PdIlcGains g) {
  DiscreteStateSpace<2> mv = m;
  mv.C << 0.0, 1.0;
  return g.Gamma_Pa_per_m * LiftedModel(m, N).dense() + g.Upsilon_Pa_per_mps * LiftedModel(mv, N).dense();
}
}  // namespace

// After one trial, u_2[k] = u_1[k] + Γ e_1[k+1] + Υ ė_1[k+1] (one-tick shift: u[k] first
// moves the state at k+1), with e_1[N] the sample at the start of trial 2. Same
// arithmetic in a different order: 1e-12 relative.
TEST(PdIlc, UpdateUsesErrorOneTickAhead) {
  const auto ref = paper_reference(2.0);
  Plant p{pm_model()};
  p.x << 1e-3, 0.0;  // start off the reference so e_1 ≠ 0 everywhere
  PdIlc c(ref.size(), kPaperGains);
  EXPECT_FALSE(c.has_previous_trial());
  const Trial t1 = run_trial(c, p, ref);
  EXPECT_EQ(t1.u.cwiseAbs().maxCoeff(), 0.0);  // first trial: nothing learned yet, u_0 = 0
  EXPECT_TRUE(c.has_previous_trial());
  const Trial t2 = run_trial(c, p, ref);
  const Eigen::VectorXd expect = t1.u + kPaperGains.Gamma_Pa_per_m * t1.e + kPaperGains.Upsilon_Pa_per_mps * t1.edot;
  EXPECT_LE((t2.u - expect).norm(), 1e-12 * expect.norm());
}

// With i.i.c., ε_i = Γe_i + Υė_i obeys ε_{i+1} = (I − T) ε_i, so ‖I − T‖₂ < 1 ⇒ ‖ε‖
// decreases monotonically by at least that factor. The paper's gains satisfy the
// precondition on the PM model (checked here, not assumed).
TEST(PdIlc, ContractsMonotonicallyWhenIMinusTIsAContraction) {
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const Eigen::MatrixXd T = learning_operator(pm_model(), N, kPaperGains);
  const double q = Eigen::BDCSVD<Eigen::MatrixXd>(Eigen::MatrixXd::Identity(T.rows(), T.cols()) - T).singularValues()(0);
  ASSERT_LT(q, 1.0);
  Plant p{pm_model()};
  p.iic = true;
  PdIlc c(N, kPaperGains);
  double prev = INFINITY, first_e = 0.0, last_e = 0.0;
  for (int i = 1; i <= 20; ++i) {
    const Trial t = run_trial(c, p, ref);
    const double eps = (kPaperGains.Gamma_Pa_per_m * t.e + kPaperGains.Upsilon_Pa_per_mps * t.edot).norm();
    if (i > 1) {
      EXPECT_LE(eps, q * prev * (1 + 1e-9)) << "trial " << i;  // 1e-9: rounding in 1e3-term sums
    }
    prev = eps;
    if (i == 1) first_e = t.e.cwiseAbs().maxCoeff();
    last_e = t.e.cwiseAbs().maxCoeff();
  }
  EXPECT_LT(last_e, 0.1 * first_e);
}

// Printed sign, u_i = u_{i−1} + Γz + Υż with z = −e: ε_{i+1} = (I + T) ε_i, which grows.
TEST(PdIlc, PrintedSignDiverges) {
  const auto ref = paper_reference(2.0);
  Plant good{pm_model()}, bad{pm_model()};
  good.iic = bad.iic = true;
  PdIlc c_good(ref.size(), kPaperGains);
  PdIlc c_bad(ref.size(), kPaperGains, PdIlcOptions{1, LearningSign::paper_printed, {}});
  double e1_good = 0, e1_bad = 0, en_good = 0, en_bad = 0;
  for (int i = 1; i <= 10; ++i) {
    const double g = run_trial(c_good, good, ref).e.cwiseAbs().maxCoeff();
    const double b = run_trial(c_bad, bad, ref).e.cwiseAbs().maxCoeff();
    if (i == 1) e1_good = g, e1_bad = b;
    en_good = g, en_bad = b;
  }
  EXPECT_EQ(e1_good, e1_bad);           // identical first trial (no learning yet)
  EXPECT_GT(en_bad, 10.0 * e1_bad);     // printed sign: error grows by > 10× in 9 updates
  EXPECT_LT(en_good, 0.5 * e1_good);    // corrected sign: it shrinks
}

// Alignment (no reset, Assumption 3) as the daemon runs: still converges on the linear plant.
TEST(PdIlc, ConvergesUnderAlignment) {
  const auto ref = paper_reference(2.0);
  Plant p{pm_model()};
  PdIlc c(ref.size(), kPaperGains);
  double first = 0, last = 0;
  for (int i = 1; i <= 40; ++i) {
    last = run_trial(c, p, ref).e.cwiseAbs().maxCoeff();
    if (i == 1) first = last;
  }
  EXPECT_LT(last, 0.05 * first);
}

TEST(PdIlc, OptionalFeedbackAddsPdTerm) {
  const auto ref = paper_reference(2.0);
  PdIlc c(ref.size(), kPaperGains, PdIlcOptions{1, LearningSign::error, PdFeedback{true, 1e5, 2e3}});
  TickOutput out;
  c.step(TickInput{3, {1e-3, 0.01}, ref[3]}, out);
  const double e = ref[3].x1 - 1e-3, ed = ref[3].x2 - 0.01;
  EXPECT_DOUBLE_EQ(out.u_ilc, 0.0);
  EXPECT_DOUBLE_EQ(out.u, 1e5 * e + 2e3 * ed);
  EXPECT_DOUBLE_EQ(out.z1, -e);
  EXPECT_DOUBLE_EQ(out.z1dot, -ed);
}

TEST(PdIlc, NonFiniteSampleDoesNotPoisonMemory) {
  const auto ref = paper_reference(2.0);
  PdIlc c(ref.size(), kPaperGains);
  TickOutput out;
  c.step(TickInput{5, {std::nan(""), 0.0}, ref[5]}, out);
  EXPECT_TRUE(std::isfinite(out.u));
  EXPECT_TRUE(std::isnan(out.z1));  // the bad sample stays visible to the supervisor
  EXPECT_EQ(c.memory().current(5, PdIlc::ch_e), 0.0);
}

TEST(PdIlc, RejectsBadConfiguration) {
  EXPECT_THROW(PdIlc(1, kPaperGains), std::invalid_argument);
  EXPECT_THROW(PdIlc(100, PdIlcGains{-1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(PdIlc(100, PdIlcGains{std::nan(""), 0.0}), std::invalid_argument);
  EXPECT_THROW(PdIlc(100, kPaperGains, PdIlcOptions{100, LearningSign::error, {}}), std::invalid_argument);
}

TEST(PdIlc, HundredThousandStepsAllocateNothing) {
  const auto ref = paper_reference(2.0);
  Plant p{pm_model()};
  PdIlc c(ref.size(), kPaperGains, PdIlcOptions{1, LearningSign::error, PdFeedback{true, 1e4, 1e2}});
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
