// The batch ILC library (ilc/batch_ilc.hpp): against dense lifted solutions on an order-10 model
// (run-time order above the per-tick cap of 8), against the daemon's per-tick laws in the
// back_to_back convention, both conventions' index maps, the zero-phase Q, bad input and
// allocation-freedom of next_input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>  // inverse()
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "pmilc/core/ilc/batch_ilc.hpp"
#include "pmilc/core/inverse_ilc.hpp"
#include "pmilc/core/noilc.hpp"
#include "pmilc/core/pd_ilc.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;
using namespace pmilc::core::ilc;

#include "test_support/ilc_harness.hpp"

namespace {

// Order 10, minimum phase by construction: G(z) = Σ c_i/(z − p_i) with real 0 < p_i < 1 and
// c_i > 0 has its 9 zeros interlaced between the poles (all inside the unit circle), so G⁻¹ is
// bounded. A dense similarity transform T hides the diagonal form from the laws.
DiscreteLti order_ten_model(double D = 0.0) {
  const int n = 10;
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::MatrixXd T(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) T(i, j) = (i == j ? 3.0 : 0.0) + U(gen);
  Eigen::VectorXd p(n), c(n);
  for (int i = 0; i < n; ++i) {
    p(i) = 0.5 + 0.045 * i;
    c(i) = 0.2 + 0.1 * i;
  }
  const Eigen::MatrixXd Ti = T.inverse();
  DiscreteLti m;
  m.A = T * p.asDiagonal() * Ti;
  m.B = T * Eigen::VectorXd::Ones(n);
  m.C = c.transpose() * Ti;
  m.D = D;
  m.dt_s = 1e-3;
  return m;
}

// h_0 … h_{N−1} by the definition h_0 = D, h_j = C A^{j−1} B.
Eigen::VectorXd markov(const DiscreteLti& m, Eigen::Index N) {
  Eigen::VectorXd h(N);
  h(0) = m.D;
  Eigen::VectorXd v = m.B;
  for (Eigen::Index j = 1; j < N; ++j) {
    h(j) = m.C.dot(v);
    v = m.A * v;
  }
  return h;
}
Eigen::MatrixXd toeplitz(const Eigen::VectorXd& h) {
  const Eigen::Index N = h.size();
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(N, N);
  for (Eigen::Index c = 0; c < N; ++c) T.col(c).tail(N - c) = h.head(N - c);
  return T;
}
std::vector<double> to_std(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }
Eigen::VectorXd to_eigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
Eigen::VectorXd smooth_signal(Eigen::Index N, double amp, double phase) {
  Eigen::VectorXd s(N);
  for (Eigen::Index k = 0; k < N; ++k) s(k) = amp * std::sin(0.02 * static_cast<double>(k) + phase) + 0.3 * amp;
  return s;
}
double rel_err(const Eigen::VectorXd& a, const Eigen::VectorXd& b) { return (a - b).norm() / b.norm(); }

}  // namespace

// Reset convention = the textbook lifted system y = T u, T = Toeplitz(h_0 … h_{N−1}) (zero first
// row and last column when D = 0); NOILC's normal equations solved densely by Cholesky, written as
// IterativeLearningControl2.jl writes them: u' = ((ρ+λ)I + TᵀT)⁻¹((λI + TᵀT)u + Tᵀe). Tolerance
// 1e-9 relative: cond((ρ+λ)I + TᵀT) ≤ 1 + σ_max²/(ρ+λ) ≈ 2e3 here, so rounding stays ≈ 1e-13.
TEST(BatchIlc, NoilcResetEqualsDenseLiftedSolveOnOrderTen) {
  const Eigen::Index N = 300;
  for (const double D : {0.0, 0.4}) {
    const DiscreteLti m = order_ten_model(D);
    const NoilcWeights w{1e-3, 1e-2};
    BatchNoilc law(m, N, w, TrialConvention::reset_each_trial);
    EXPECT_EQ(law.relative_degree(), D == 0.0 ? 1u : 0u);
    EXPECT_EQ(law.learned_length(), static_cast<std::size_t>(N) - law.relative_degree());
    const Eigen::MatrixXd T = toeplitz(markov(m, N));
    const Eigen::VectorXd u = smooth_signal(N, 0.5, 0.1), e = smooth_signal(N, 0.2, 1.3);
    const Eigen::MatrixXd TTT = T.transpose() * T;
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(N, N);
    const Eigen::VectorXd want =
        ((w.rho + w.lambda) * I + TTT).llt().solve((w.lambda * I + TTT) * u + T.transpose() * e);
    const Eigen::VectorXd got = to_eigen(law.next_input(to_std(u), to_std(e)));
    EXPECT_LT(rel_err(got, want), 1e-9) << "D = " << D;
    if (D == 0.0) {  // the unseen input
      EXPECT_NEAR(got(N - 1), u(N - 1) * w.lambda / (w.rho + w.lambda), 1e-15);
    }
  }
}

// Back to back: G = Toeplitz(h_d … h_{d+N−1}), every input learned, e taken as given (aligned).
TEST(BatchIlc, NoilcBackToBackEqualsDenseShiftedSolveOnOrderTen) {
  const Eigen::Index N = 300;
  const DiscreteLti m = order_ten_model();
  const NoilcWeights w{1e-3, 1e-2};
  BatchNoilc law(m, N, w, TrialConvention::back_to_back);
  ASSERT_EQ(law.learned_length(), static_cast<std::size_t>(N));
  const Eigen::MatrixXd G = toeplitz(markov(m, N + 1).tail(N));
  const Eigen::VectorXd u = smooth_signal(N, 0.5, 0.1), e = smooth_signal(N, 0.2, 1.3);
  const Eigen::MatrixXd H = G.transpose() * G + (w.rho + w.lambda) * Eigen::MatrixXd::Identity(N, N);
  const Eigen::VectorXd want = u + H.llt().solve(G.transpose() * e - w.rho * u);
  EXPECT_LT(rel_err(to_eigen(law.next_input(to_std(u), to_std(e))), want), 1e-9);
}

// Inverse ILC: Ψ G⁻¹ε against the forward substitution of LiftedModel::inverse_markov (a different
// algorithm: the convolution with G⁻¹'s first column). Tolerance 1e-9 relative (G⁻¹ of this
// minimum-phase model decays; both are O(N) sums of decaying terms).
TEST(BatchIlc, InverseEqualsDenseInverseBothConventionsOrderTen) {
  const Eigen::Index N = 200;
  const DiscreteLti m = order_ten_model();
  const Eigen::VectorXd u = smooth_signal(N, 0.5, 0.1), e = smooth_signal(N, 0.2, 1.3);
  for (const TrialConvention c : {TrialConvention::back_to_back, TrialConvention::reset_each_trial}) {
    BatchInverseIlc law(m, N, 0.7, c);
    const Eigen::Index L = static_cast<Eigen::Index>(law.learned_length());
    const Eigen::Index off = c == TrialConvention::reset_each_trial ? 1 : 0;
    const Eigen::VectorXd g = LiftedModel(m, static_cast<std::size_t>(L)).inverse_markov();
    Eigen::VectorXd want = u;
    for (Eigen::Index k = 0; k < L; ++k)
      want(k) += 0.7 * g.head(k + 1).reverse().dot(e.segment(off, k + 1));
    EXPECT_LT(rel_err(to_eigen(law.next_input(to_std(u), to_std(e))), want), 1e-9) << to_string(c);
  }
}

// On the exact model, reset each trial from rest, Ψ = 1: one update zeroes every error the inputs
// can move (ticks d … N−1), whatever the first trial's input was. Tolerance 1e-12 of the first
// error (rounding of an O(N n²) recursion on a decaying G⁻¹).
TEST(BatchIlc, InverseResetOnExactModelConvergesInOneTrial) {
  const std::size_t N = 150;
  const DiscreteLti m = order_ten_model();
  BatchInverseIlc law(m, N, 1.0, TrialConvention::reset_each_trial);
  const Eigen::VectorXd r = smooth_signal(static_cast<Eigen::Index>(N), 1.0, 0.4);
  auto trial_error = [&](const std::vector<double>& u) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(m.order()), e(static_cast<Eigen::Index>(N));
    for (std::size_t k = 0; k < N; ++k) {
      const auto kk = static_cast<Eigen::Index>(k);
      e(kk) = r(kk) - (m.C.dot(x) + m.D * u[k]);
      x = m.A * x + m.B * u[k];
    }
    return e;
  };
  std::vector<double> u(N, 0.0);
  const Eigen::VectorXd e1 = trial_error(u);
  u = law.next_input(u, to_std(e1));
  const Eigen::VectorXd e2 = trial_error(u);
  EXPECT_EQ(e2(0), e1(0));  // tick 0 is moved by no input (d = 1)
  EXPECT_LT(e2.tail(static_cast<Eigen::Index>(N) - 1).cwiseAbs().maxCoeff(), 1e-12 * e1.cwiseAbs().maxCoeff());
}

// The batch laws in the back_to_back convention are the daemon's per-tick laws over a trial:
// ilc_harness records each trial's applied u and lifted error (tick k+1, the last one from the
// next trial's tick 0 — align_back_to_back's layout). PD and inverse ILC run the very same
// arithmetic in the same order (pd_ilc_update, LiftedInverse), so bit for bit; NOILC's per-tick
// costate is blocked differently (noilc.hpp), so to rounding: 1e-10 relative.
TEST(BatchIlc, BackToBackEqualsThePerTickLaws) {
  using namespace ilc_harness;
  const auto ref = paper_reference(2.0);
  const std::size_t N = ref.size();
  const DiscreteLti m(pm_model());
  const LiftedModel L(pm_model(), N);
  {
    const PdIlcGains g{2e6, 3e4};
    PdIlc tick(N, g);
    BatchPdIlc batch(m, N, g, TrialConvention::back_to_back);
    Plant p{pm_model()};
    const Trial t1 = run_trial(tick, p, ref);
    (void)t1;
    const Trial t2 = run_trial(tick, p, ref);
    const Trial t3 = run_trial(tick, p, ref);
    std::vector<double> got(N);
    ASSERT_TRUE(batch.next_input_with_rate(to_std(t2.u), to_std(t2.e), to_std(t2.edot), got));
    for (std::size_t k = 0; k < N; ++k) ASSERT_EQ(got[k], t3.u(static_cast<Eigen::Index>(k))) << k;
  }
  {
    InverseIlc tick(L, InverseIlcOptions{0.6});
    BatchInverseIlc batch(m, N, 0.6, TrialConvention::back_to_back);
    Plant p{pm_model()};
    (void)run_trial(tick, p, ref);
    const Trial t2 = run_trial(tick, p, ref);
    const Trial t3 = run_trial(tick, p, ref);
    const std::vector<double> got = batch.next_input(to_std(t2.u), to_std(t2.e));
    for (std::size_t k = 0; k < N; ++k) ASSERT_EQ(got[k], t3.u(static_cast<Eigen::Index>(k))) << k;
  }
  {
    const NoilcWeights w{2e-16, 1e-15};
    Noilc tick(L, w);
    BatchNoilc batch(m, N, w, TrialConvention::back_to_back);
    Plant p{pm_model()};
    (void)run_trial(tick, p, ref);
    const Trial t2 = run_trial(tick, p, ref);
    const Trial t3 = run_trial(tick, p, ref);
    EXPECT_LT(rel_err(to_eigen(batch.next_input(to_std(t2.u), to_std(t2.e))), t3.u), 1e-10);
  }
}

// Reset convention, PD: u[k] learns from e[k+d]; the last d inputs are kept; ε̇ by differences.
TEST(BatchIlc, PdResetShiftsByTheRelativeDegreeAndDifferencesTheRate) {
  const std::size_t N = 50;
  const DiscreteLti m = order_ten_model();
  const PdIlcGains g{2.0, 0.5};
  BatchPdIlc law(m, N, g, TrialConvention::reset_each_trial);
  std::vector<double> u(N), e(N);
  for (std::size_t k = 0; k < N; ++k) {
    u[k] = 0.1 * static_cast<double>(k);
    e[k] = 1e-3 * static_cast<double>(k * k);  // ė = 2e-3·k / dt exactly by central differences
  }
  const std::vector<double> got = law.next_input(u, e);
  for (std::size_t k = 1; k + 2 < N; ++k) {
    const double t = static_cast<double>(k + 1);  // the sample u[k] first moves
    EXPECT_NEAR(got[k], u[k] + 2.0 * 1e-3 * t * t + 0.5 * 2e-3 * t / m.dt_s, 1e-9) << k;
  }
  EXPECT_EQ(got[N - 1], u[N - 1]);
}

TEST(BatchIlc, AlignBackToBackLaysOutTheNextTrialsHead) {
  const std::vector<double> trial{1, 2, 3, 4, 5}, head{6, 7};
  std::vector<double> out(5);
  ASSERT_TRUE(align_back_to_back(trial, head, out));
  EXPECT_EQ(out, (std::vector<double>{3, 4, 5, 6, 7}));
  std::vector<double> short_out(4);
  EXPECT_FALSE(align_back_to_back(trial, head, short_out));
}

// Q: direct convolution with the convention's extension; a constant passes a periodic Q whose
// taps sum to 1; asymmetric taps are refused. Tolerance 1e-14 absolute on O(1) signals: two sums
// of the same ≤ 2W+1 products in different orders.
TEST(BatchIlc, ZeroPhaseQMatchesDirectConvolutionForEitherBoundary) {
  const std::size_t N = 64;
  const std::vector<double> q = ZeroPhaseQ::gaussian_taps(2.5);
  const std::size_t W = q.size() / 2;
  double sum = 0.0;
  for (double v : q) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-15);
  std::vector<double> u(N);
  for (std::size_t k = 0; k < N; ++k) u[k] = std::sin(0.3 * static_cast<double>(k)) + (k % 7 == 0 ? 1.0 : 0.0);
  for (const QBoundary b : {QBoundary::periodic, QBoundary::zero}) {
    ZeroPhaseQ Q(q, N, b);
    std::vector<double> out(N);
    Q.apply(u.data(), out.data());
    for (std::size_t k = 0; k < N; ++k) {
      double want = 0.0;
      for (std::size_t t = 0; t < q.size(); ++t) {
        const auto i = static_cast<std::ptrdiff_t>(k + t) - static_cast<std::ptrdiff_t>(W);
        const bool inside = i >= 0 && i < static_cast<std::ptrdiff_t>(N);
        const double v = inside ? u[static_cast<std::size_t>(i)]
                                : (b == QBoundary::periodic ? u[static_cast<std::size_t>((i + 64) % 64)] : 0.0);
        want += q[t] * v;
      }
      EXPECT_NEAR(out[k], want, 1e-14) << k;
    }
  }
  ZeroPhaseQ Q(q, N, QBoundary::periodic);
  std::vector<double> c(N, 2.5);
  Q.apply(c.data(), c.data());  // in place
  for (double v : c) EXPECT_NEAR(v, 2.5, 1e-14);
  EXPECT_THROW(ZeroPhaseQ({0.2, 0.5, 0.3}, N, QBoundary::zero), std::invalid_argument);
  EXPECT_THROW(ZeroPhaseQ({0.5, 0.5}, N, QBoundary::zero), std::invalid_argument);
}

// With Q the update is Q(law's update): Q applied by the library equals Q applied afterwards.
TEST(BatchIlc, QIsAppliedToTheWholeUpdatedInput) {
  const std::size_t N = 120;
  const DiscreteLti m = order_ten_model();
  BatchOptions o;
  o.q_taps = ZeroPhaseQ::gaussian_taps(3.0);
  for (const TrialConvention c : {TrialConvention::back_to_back, TrialConvention::reset_each_trial}) {
    BatchInverseIlc plain(m, N, 0.5, c), filtered(m, N, 0.5, c, o);
    const std::vector<double> u = to_std(smooth_signal(static_cast<Eigen::Index>(N), 0.5, 0.1));
    const std::vector<double> e = to_std(smooth_signal(static_cast<Eigen::Index>(N), 0.2, 1.3));
    std::vector<double> want = plain.next_input(u, e);
    ZeroPhaseQ(o.q_taps, N, c == TrialConvention::back_to_back ? QBoundary::periodic : QBoundary::zero)
        .apply(want.data(), want.data());
    const std::vector<double> got = filtered.next_input(u, e);
    for (std::size_t k = 0; k < N; ++k) EXPECT_EQ(got[k], want[k]) << k;
  }
}

TEST(BatchIlc, BadInputIsRefusedAndLeavesTheOutputAlone) {
  const std::size_t N = 40;
  BatchNoilc law(order_ten_model(), N, NoilcWeights{1e-3, 1e-3}, TrialConvention::reset_each_trial);
  std::vector<double> u(N, 0.0), e(N, 0.1), out(N, 7.0), shorter(N - 1, 0.0);
  EXPECT_FALSE(law.next_input(std::span<const double>(shorter), e, out));
  e[5] = std::nan("");
  EXPECT_FALSE(law.next_input(std::span<const double>(u), e, out));
  for (double v : out) EXPECT_EQ(v, 7.0);
  EXPECT_THROW((void)law.next_input(u, e), std::invalid_argument);
  DiscreteLti bad = order_ten_model();
  bad.B.resize(3);
  EXPECT_THROW(BatchNoilc(bad, N, NoilcWeights{1e-3, 1e-3}, TrialConvention::back_to_back), std::invalid_argument);
  EXPECT_THROW(BatchNoilc(order_ten_model(), N, NoilcWeights{0.0, 0.0}, TrialConvention::back_to_back),
               std::invalid_argument);
  EXPECT_THROW(BatchInverseIlc(order_ten_model(), 2, 1.0, TrialConvention::reset_each_trial), std::invalid_argument);
}

TEST(BatchIlc, NextInputAllocatesNothing) {
  if (!pmilc::test::counts_malloc()) GTEST_SKIP() << "malloc is not counted under this sanitizer";
  const std::size_t N = 500;
  const DiscreteLti m = order_ten_model();
  BatchOptions o;
  o.q_taps = ZeroPhaseQ::gaussian_taps(4.0);
  BatchNoilc noilc(m, N, NoilcWeights{1e-3, 1e-2}, TrialConvention::reset_each_trial, o);
  BatchInverseIlc inv(m, N, 0.5, TrialConvention::back_to_back, o);
  BatchPdIlc pd(m, N, PdIlcGains{1.0, 0.1}, TrialConvention::reset_each_trial);
  std::vector<double> u(N, 0.1), e(N, 0.01), out(N);
  const pmilc::test::AllocationScope scope;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(noilc.next_input(std::span<const double>(u), e, out));
    ASSERT_TRUE(inv.next_input(std::span<const double>(out), e, u));
    ASSERT_TRUE(pd.next_input(std::span<const double>(u), e, u));  // in place
  }
  EXPECT_EQ(scope.allocations(), 0u);
}

// The per-tick laws take a run-time order too (no cap of 8): on the order-10 model, fed errors
// directly (ref.x1 = e, x1 = 0), trial 2's per-tick inputs are the batch update of trial 1 in the
// back_to_back layout (ε_1[r] = e_1[r+1], ε_1[N−1] = e_2[0]). Inverse ILC bit for bit (same
// recursion, same order); NOILC to rounding (blocked costate), 1e-10 relative.
TEST(BatchIlc, PerTickLawsTakeOrderTen) {
  const std::size_t N = 200;
  const DiscreteLti m = order_ten_model();
  const LiftedModel L(m, N);
  const Eigen::VectorXd e1 = smooth_signal(static_cast<Eigen::Index>(N), 0.2, 1.3);
  const Eigen::VectorXd e2 = smooth_signal(static_cast<Eigen::Index>(N), 0.1, 0.2);
  auto two_trials = [&](Controller& c) {
    std::vector<double> u1(N), u2(N);
    TickOutput out;
    for (std::size_t k = 0; k < N; ++k) {
      c.step(TickInput{k, {0.0, 0.0}, {e1(static_cast<Eigen::Index>(k)), 0.0, 0.0}}, out);
      u1[k] = out.u;
    }
    c.end_trial();
    for (std::size_t k = 0; k < N; ++k) {
      c.step(TickInput{k, {0.0, 0.0}, {e2(static_cast<Eigen::Index>(k)), 0.0, 0.0}}, out);
      u2[k] = out.u;
    }
    return std::pair{u1, u2};
  };
  std::vector<double> eps(N);
  const std::vector<double> head{e2(0)};
  ASSERT_TRUE(align_back_to_back(to_std(e1), head, eps));
  {
    InverseIlc tick(L, InverseIlcOptions{0.8});
    const auto [u1, u2] = two_trials(tick);
    BatchInverseIlc batch(m, N, 0.8, TrialConvention::back_to_back);
    EXPECT_EQ(batch.next_input(u1, eps), u2);
  }
  {
    const NoilcWeights w{1e-3, 1e-2};
    Noilc tick(L, w);
    const auto [u1, u2] = two_trials(tick);
    BatchNoilc batch(m, N, w, TrialConvention::back_to_back);
    EXPECT_LT(rel_err(to_eigen(batch.next_input(u1, eps)), to_eigen(u2)), 1e-10);
  }
}
