// The product's sampled RCILC (rcilc_sampled.hpp): Q-filter kernels vs analytic derivatives,
// warm start vs (1), the per-tick gain bound, determinism, allocation-free step, and the
// contiguous fast path of the learning row vs a plain tap-by-tap reference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <vector>

#include "pmilc/core/estimator.hpp"
#include "pmilc/core/rcilc_sampled.hpp"
#include "test_support/alloc_counter.hpp"

namespace pc = pmilc::core;

namespace {

const pc::ReferenceTrajectory& target_reference() {  // issue 9: 0–30 mm at 0.5 Hz, T = 2 s, 1 ms
  static const pc::ReferenceTrajectory r =
      pc::sample_sine(pc::SineReference{0.015, 0.015, 0.5, -std::numbers::pi / 2}, 2.0, 1e-3);
  return r;
}

pc::SampledRcilcSettings settings() {
  pc::SampledRcilcSettings s;
  s.kappa2 = 10.0;
  s.learning_gain = 0.3;
  s.q_sigma_s = 0.05;
  s.measurement_delay_ticks = 1;
  s.model_valve_lag_s = 0.01;
  return s;
}

pc::SampledRcilc make_law(const pc::SampledRcilcSettings& s = settings()) {
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(1e-3, 20.0).alpha();
  return pc::SampledRcilc(s, pc::PhysicalParams{}, target_reference(), pc::LoopTiming{1e-3, 0.01, 1}, fd);
}

}  // namespace

// Q⋆sin(ωt) = e^{−ω²σ²/2} sin(ωt) for a Gaussian of σ (its Fourier transform), and the n-th
// derivative kernels give that times ω^n with the phase of d^n/dt^n. Sampling at 1 ms with
// σ = 50 ms (50 ticks) truncated at ±6σ: the Riemann sum of a smooth kernel is exact to
// ~1e-10 relative; the cut tail of the worst kernel, t³·g of h3, weighs ~6⁵·e^{−18} ≈ 1e-4 —
// tolerance 1e-3·ω^n (relative to the derivative's amplitude).
TEST(SampledRcilc, GaussianKernelsFilterAndDifferentiateASine) {
  const double dt = 1e-3, sigma = 0.05, w = 2 * std::numbers::pi * 0.5;
  const pc::GaussianKernels q(sigma, dt);
  const double att = std::exp(-0.5 * w * w * sigma * sigma);
  const double t0 = 0.3;
  double e[4] = {0, 0, 0, 0};
  for (int j = -q.half_width; j <= q.half_width; ++j) {
    const double v = std::sin(w * (t0 - j * dt));
    const auto i = static_cast<std::size_t>(j + q.half_width);
    e[0] += q.h0[i] * v; e[1] += q.h1[i] * v; e[2] += q.h2[i] * v; e[3] += q.h3[i] * v;
  }
  const double want[4] = {att * std::sin(w * t0), att * w * std::cos(w * t0), -att * w * w * std::sin(w * t0),
                          -att * w * w * w * std::cos(w * t0)};
  for (int n = 0; n < 4; ++n) EXPECT_NEAR(e[n], want[n], 1e-3 * std::pow(w, n)) << "derivative " << n;
}

// The warm start is the exact model inverse: plugging P_k back into (1) gives the reference's
// acceleration (to rounding, 1e-9 m/s² on ~0.15 m/s²), and u_ilc,0 = P_k + τ̂·dP/dt − P0 where
// the inverse stays on one branch (checked at t = 0.5 s, ascending half, high-K branch).
TEST(SampledRcilc, WarmStartIsTheModelInverseWithLagCompensation) {
  const pc::PhysicalParams p;
  const auto& ref = target_reference();
  const pc::InverseTrace tr = pc::invert_along_reference(p, 1.8e5, ref);
  const double x0 = p.equilibrium_contraction(1.8e5);
  for (std::size_t k = 0; k < ref.size(); k += 97) {
    const double a = p.acceleration(ref[k].x1 + x0, ref[k].x2, tr.P_Pa[k], tr.damping[k]);
    EXPECT_NEAR(a, ref[k].x2dot, 1e-9) << "k = " << k;
  }
  const pc::SampledRcilc law = make_law();
  const std::size_t k = 500;
  const double dP = (tr.P_Pa[k + 1] - tr.P_Pa[k - 1]) / 2e-3;
  EXPECT_NEAR(law.memory().previous(k, pc::SampledRcilc::kChannelUilc), tr.P_Pa[k] + 0.01 * dP - 1.8e5, 1e-6);
}

// The learning schedule: c̃_k = max c over ±window (checked against a brute-force window max at
// every phase, exact: a max has no rounding), window < 0 gives c_max everywhere; γ_k = 0 within
// ±guard of each spring-branch switch of the exact input, γ on the far side of the ramp, and the
// raised cosine γ/2 at its middle (1e-12: cos(π/2) rounding). The target reference switches K
// branch twice per trial (issue 9's facts).
TEST(SampledRcilc, LearningScheduleWindowMaxAndSwitchGuard) {
  const auto& ref = target_reference();
  const std::size_t N = ref.size();
  const pc::PhysicalParams p;
  const pc::InverseTrace tr = pc::invert_along_reference(p, 1.8e5, ref);
  std::vector<std::size_t> sw;
  for (std::size_t k = 0; k < N; ++k)
    if (p.spring_branch(tr.P_Pa[k]) != p.spring_branch(tr.P_Pa[(k + N - 1) % N])) sw.push_back(k);
  ASSERT_EQ(sw.size(), 2u);
  pc::SampledRcilcSettings s = settings();
  s.learning_gain_window_s = 0.1;  // ±100 ticks
  s.switch_guard_s = 0.05;         // ±50 ticks, ramp over the next 50
  const pc::SampledRcilc law = make_law(s);
  double c_max = 0.0;
  for (std::size_t k = 0; k < N; ++k) {
    double want = 0.0;
    for (std::size_t j = 0; j <= 200; ++j) want = std::max(want, tr.local[(k + N - 100 + j) % N].c);
    ASSERT_EQ(law.learning_input_gain(k), want) << "k = " << k;
    c_max = std::max(c_max, tr.local[k].c);
  }
  EXPECT_GT(c_max / law.learning_input_gain(500), 5.0) << "the high-K branch must keep its own, smaller c";
  for (const std::size_t k : sw) {
    EXPECT_EQ(law.learning_gain(k), 0.0);
    EXPECT_EQ(law.learning_gain(k + 50), 0.0);
    EXPECT_EQ(law.learning_gain((k + N - 50) % N), 0.0);
    EXPECT_NEAR(law.learning_gain(k + 75), 0.5 * s.learning_gain, 1e-12);
    EXPECT_EQ(law.learning_gain(k + 100), s.learning_gain);
    EXPECT_EQ(law.learning_gain((k + N - 100) % N), s.learning_gain);
  }
  // switch_guard_after_s: the guard's own width on the side the pressure has crossed to (here 10
  // ticks, ramp over the next 10), the 50 ticks before each switch unchanged.
  s.switch_guard_after_s = 0.01;
  const pc::SampledRcilc after = make_law(s);
  for (const std::size_t k : sw) {
    EXPECT_EQ(after.learning_gain((k + N - 50) % N), 0.0);
    EXPECT_NEAR(after.learning_gain((k + N - 75) % N), 0.5 * s.learning_gain, 1e-12);
    EXPECT_EQ(after.learning_gain(k + 10), 0.0);
    EXPECT_NEAR(after.learning_gain(k + 15), 0.5 * s.learning_gain, 1e-12);
    EXPECT_EQ(after.learning_gain(k + 20), s.learning_gain);
  }
  s.switch_guard_after_s = -1.0;
  s.learning_gain_window_s = -1.0;
  s.switch_guard_s = 0.0;
  const pc::SampledRcilc flat = make_law(s);
  for (std::size_t k = 0; k < N; ++k) {
    ASSERT_EQ(flat.learning_input_gain(k), c_max);
    ASSERT_EQ(flat.learning_gain(k), s.learning_gain);
  }
}

// γ_k ≤ η·γ*_k (the frozen-phase learning check at construction): on the target loop γ*_k is near 2
// at every phase (measured 2.02–2.04), so γ = 0.3 is untouched; γ = 1.5 is cut to η·γ* ≈ 1.0
// outside the switch guard (and stays 0 inside it).
TEST(SampledRcilc, LearningGainBoundedByTheFrozenPhaseCheck) {
  const pc::SampledRcilc law = make_law();
  pc::SampledRcilcSettings s = settings();
  s.learning_gain = 1.5;
  const pc::SampledRcilc fast = make_law(s);
  std::size_t cut = 0;
  for (std::size_t k = 0; k < target_reference().size(); ++k) {
    ASSERT_GT(law.learning_gain_limit(k), 1.8) << "k = " << k;
    ASSERT_LT(law.learning_gain_limit(k), 2.3) << "k = " << k;
    ASSERT_LE(law.learning_gain(k), 0.3);
    ASSERT_LE(fast.learning_gain(k), 0.5 * fast.learning_gain_limit(k) * (1 + 1e-12)) << "k = " << k;
    if (law.learning_gain(k) == 0.3) {  // outside the guard
      ASSERT_LT(fast.learning_gain(k), 1.2);
      ++cut;
    }
  }
  EXPECT_GT(cut, 1500u);
}

// In every tick the barrier gain stays at or below η·kv*_k, also when the state is driven next
// to (and past) the barriers, where the paper's cos⁻² factor is unbounded. The test also
// requires the cap to have been reached, so it cannot pass on a run that never came near.
TEST(SampledRcilc, GainBoundRespectedInEveryTick) {
  pc::SampledRcilc law = make_law();
  const auto& ref = target_reference();
  std::size_t capped = 0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    // sweep z1 over ±1.2·kb1 and z2 over ±1.2·kb2 (past the barriers on purpose)
    const double ph = 2 * std::numbers::pi * static_cast<double>(k) / 250.0;
    pc::TickInput in;
    in.k = k;
    in.ref = ref[k];
    in.x.x1 = ref[(k + 1999) % 2000].x1 + 1.2 * 0.005 * std::sin(ph);
    in.x.x2 = ref[(k + 1999) % 2000].x2 + 1.2 * 0.035 * std::cos(0.7 * ph);
    pc::TickOutput out;
    law.step(in, out);
    const pc::SampledRcilcOutput& o = law.last_output();
    ASSERT_LE(o.kv_eff, 0.5 * law.gain_limit(k) * (1 + 1e-12)) << "k = " << k;  // η = 0.5, rounding only
    ASSERT_TRUE(std::isfinite(out.u));
    ASSERT_GE(out.u, -1.8e5);  // inside the valve range 0–6 bar
    ASSERT_LE(out.u, 4.2e5);
    capped += o.capped ? 1 : 0;
  }
  EXPECT_GT(capped, 0u);
}

TEST(SampledRcilc, DeterministicAndAllocationFree) {
  pc::SampledRcilc a = make_law(), b = make_law();
  const auto& ref = target_reference();
  pmilc::test::AllocationScope scope;
  double checksum = 0.0;
  for (std::size_t t = 0; t < 100000; ++t) {
    const std::size_t k = t % ref.size();
    pc::TickInput in;
    in.k = k;
    in.ref = ref[k];
    in.x.x1 = ref[k].x1 + 1e-4 * std::sin(0.013 * static_cast<double>(t));
    in.x.x2 = ref[k].x2 + 1e-3 * std::cos(0.029 * static_cast<double>(t));
    pc::TickOutput oa, ob;
    a.step(in, oa);
    b.step(in, ob);
    if (oa.u != ob.u || oa.u_ilc != ob.u_ilc) { ADD_FAILURE() << "differs at tick " << t; break; }
    checksum += oa.u;
    if (k + 1 == ref.size()) { a.end_trial(); b.end_trial(); }
  }
  if (pmilc::test::counts_malloc()) {
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_TRUE(std::isfinite(checksum));
}

TEST(SampledRcilc, NonFiniteStateHoldsTheFeedforward) {
  pc::SampledRcilc law = make_law();
  pc::TickInput in;
  in.k = 10;
  in.ref = target_reference()[10];
  in.x.x1 = std::nan("");
  pc::TickOutput out;
  law.step(in, out);
  EXPECT_EQ(out.u, law.memory().previous(10, pc::SampledRcilc::kChannelUilc));
  EXPECT_TRUE(out.barrier_breached);
}

TEST(SampledRcilc, RefusesBadSettings) {
  pc::SampledRcilcSettings s = settings();
  s.gain_margin = 1.0;  // at the limit itself: no margin
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
  s = settings();
  s.learning_gain = 2.0;
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
  s = settings();
  s.P0_Pa = 7e5;
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
  s = settings();
  s.switch_guard_s = -0.01;
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
  s = settings();
  s.switch_guard_after_s = std::nan("");
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
  s = settings();
  s.q_sigma_s = 0.001;  // passes ω near Nyquist, where the ZOH's half tick turns the phase past 90°
  EXPECT_THROW((void)make_law(s), std::invalid_argument);
}

namespace {

// The learning row written plainly, as the law computed it before the fast path: four sums over
// j = −W…W with the index wrapped per tap, (1 + τ̂ d/dt)(ë + B̄ė + K̄e)/c. Also returns M, the same
// expression with every term replaced by its absolute value (the scale rounding acts on).
struct PlainRow { double value, magnitude; };
PlainRow plain_row(const pc::GaussianKernels& q, const Eigen::VectorXd& e, std::ptrdiff_t kc, double K, double B,
                   double tau, double c) {
  const auto N = static_cast<std::ptrdiff_t>(e.size());
  double s[4] = {0, 0, 0, 0}, m[4] = {0, 0, 0, 0};
  for (int j = -q.half_width; j <= q.half_width; ++j) {
    const double v = e[(((kc - j) % N) + N) % N];
    const auto i = static_cast<std::size_t>(j + q.half_width);
    const double h[4] = {q.h0[i], q.h1[i], q.h2[i], q.h3[i]};
    for (int n = 0; n < 4; ++n) { s[n] += h[n] * v; m[n] += std::abs(h[n] * v); }
  }
  return {((K * s[0] + B * s[1] + s[2]) + tau * (K * s[1] + B * s[2] + s[3])) / c,
          ((K * m[0] + B * m[1] + m[2]) + tau * (K * m[1] + B * m[2] + m[3])) / c};
}

}  // namespace

// inverse_of_error(k) (combined kernels, contiguous runs split at the trial end) equals the plain
// row at every phase, with the window wrapping at both ends (leads +37 and −61 ticks, W = 300),
// for the conservative and the scheduled gain. It differs only by reassociation: each of the three
// dot products of L = 601 taps, and the kernel combination, add at most ~L·u ≈ 6.7e-14 (u = 1.1e-16)
// relative to the sum of |terms| M (standard dot-product error bound) — tolerance 1e-12·M keeps a
// 15× margin. The test can fail: a window off by one tick, or a wrong sign of τ̂, is orders of
// magnitude above it (checked below on the same data).
TEST(SampledRcilc, FastPathEqualsPlainRows) {
  const auto& ref = target_reference();
  const auto N = ref.size();
  const pc::InverseTrace tr = pc::invert_along_reference(pc::PhysicalParams{}, 1.8e5, ref);
  double c_max = 0.0;
  for (const auto& l : tr.local) c_max = std::max(c_max, l.c);
  Eigen::VectorXd e(static_cast<Eigen::Index>(N));  // a previous-trial error: smooth part + rough part [m]
  std::uint64_t lcg = 12345;
  for (std::size_t k = 0; k < N; ++k) {
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    const double rough = static_cast<double>(lcg >> 11) / 9007199254740992.0 - 0.5;
    e[static_cast<Eigen::Index>(k)] = 1e-4 * std::sin(0.01 * static_cast<double>(k)) + 2e-5 * rough;
  }
  for (const int lead : {37, -61}) {
    for (const bool scheduled : {false, true}) {
      pc::SampledRcilcSettings s = settings();
      s.lead_ticks = lead;
      s.learning_gain_window_s = scheduled ? 0.0 : -1.0;  // local c_k, or one c_max for the whole trial
      pc::SampledRcilc law = make_law(s);
      ASSERT_EQ(law.q_filter().half_width, 300);
      law.memory().previous_trial_mutable().col(pc::SampledRcilc::kChannelZ1) = e;
      const double tau = s.model_valve_lag_s;
      double worst = 0.0, off_by_one = 0.0, wrong_tau = 0.0;
      for (std::size_t k = 0; k < N; ++k) {
        const auto kc = static_cast<std::ptrdiff_t>(k) + lead;
        const auto km = static_cast<std::size_t>(((kc % static_cast<std::ptrdiff_t>(N)) + static_cast<std::ptrdiff_t>(N)) %
                                                 static_cast<std::ptrdiff_t>(N));
        const double K = tr.local[km].Kbar, B = tr.local[km].Bbar, c = scheduled ? tr.local[km].c : c_max;
        const PlainRow want = plain_row(law.q_filter(), e, kc, K, B, tau, c);
        const double got = law.inverse_of_error(k);
        ASSERT_TRUE(std::isfinite(got) && want.magnitude > 0.0) << "k = " << k;
        worst = std::max(worst, std::abs(got - want.value) / want.magnitude);
        off_by_one = std::max(off_by_one, std::abs(got - plain_row(law.q_filter(), e, kc + 1, K, B, tau, c).value) /
                                              want.magnitude);
        wrong_tau = std::max(wrong_tau, std::abs(got - plain_row(law.q_filter(), e, kc, K, B, -tau, c).value) /
                                            want.magnitude);
      }
      EXPECT_LE(worst, 1e-12) << "lead " << lead << " scheduled " << scheduled;
      EXPECT_GT(off_by_one, 1e-6) << "the comparison must be able to see a one-tick shift";
      EXPECT_GT(wrong_tau, 1e-6) << "the comparison must be able to see the lag term";
    }
  }
}

// step() uses the grid-interpolated learning row (q_grid_ticks = 0 → M = σ/10 = 5 ticks); with
// q_grid_ticks = 1 it uses inverse_of_error exactly. Same previous trial, same inputs: the learned
// inputs may differ by at most γ_k·(K̄_k/c̃_k)·2.5e-6 m — q_filter_rows.hpp's worst case over every
// |e| ≤ 10 mm is 1.8e-6 m position-equivalent (test_q_filter_rows), + 40 % margin. It can fail: the
// grid must differ somewhere (it is in use), and a one-tick shift of the exact row is far above it.
TEST(SampledRcilc, GridLearningRowMatchesExactRowsWithinItsBound) {
  const auto N = target_reference().size();
  Eigen::VectorXd e(static_cast<Eigen::Index>(N));  // a previous-trial error within ±10 mm: smooth + rough [m]
  std::uint64_t lcg = 777;
  for (std::size_t k = 0; k < N; ++k) {
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    const double rough = static_cast<double>(lcg >> 11) / 9007199254740992.0 - 0.5;
    e[static_cast<Eigen::Index>(k)] = 2e-4 * std::sin(0.013 * static_cast<double>(k)) + 5e-5 * rough;
  }
  pc::SampledRcilcSettings sx = settings();
  sx.q_grid_ticks = 1;
  pc::SampledRcilc grid = make_law(), exact = make_law(sx);
  ASSERT_EQ(grid.q_grid_ticks(), 5);
  ASSERT_EQ(exact.q_grid_ticks(), 1);
  for (int trial = 0; trial < 2; ++trial) {  // the second pass proves the grid forgets trial 1's column
    grid.memory().previous_trial_mutable().col(pc::SampledRcilc::kChannelZ1) = (trial + 1) * e;
    exact.memory().previous_trial_mutable().col(pc::SampledRcilc::kChannelZ1) = (trial + 1) * e;
    double worst_ratio = 0.0, max_diff = 0.0, shifted_ratio = 0.0;
    for (std::size_t k = 0; k < N; ++k) {
      pc::TickInput in;
      in.k = k;
      in.x = {target_reference()[k].x1, target_reference()[k].x2};
      pc::TickOutput og, ox;
      grid.step(in, og);
      exact.step(in, ox);
      // lead 0: the row's phase is k; 2.5e-6 m position-equivalent = K̄_k·2.5e-6/c̃_k in Pa of row.
      const double gamma = exact.learning_gain(k),
                   scale = gamma * exact.local_stiffness(k) * 2.5e-6 / exact.learning_input_gain(k);
      if (gamma == 0.0) continue;  // inside the switch guard: nothing learned
      const double diff = std::abs(og.u_ilc - ox.u_ilc);
      max_diff = std::max(max_diff, diff);
      worst_ratio = std::max(worst_ratio, diff / scale);
      const double shifted = std::abs(gamma * (exact.inverse_of_error((k + 1) % N) - exact.inverse_of_error(k)));
      shifted_ratio = std::max(shifted_ratio, shifted / scale);
    }
    EXPECT_GT(max_diff, 0.0) << "the grid path must be the one in use (trial " << trial << ")";
    EXPECT_LE(worst_ratio, 1.0) << "trial " << trial;
    EXPECT_GT(shifted_ratio, 3.0) << "a one-tick shift must be well outside the bound";
    std::printf("trial %d: grid vs exact rows: worst %.3f of the bound (max %.3e Pa); one-tick shift %.1f× the bound\n",
                trial, worst_ratio, max_diff, shifted_ratio);
    grid.end_trial();
    exact.end_trial();
  }
}

// The limits the law uses against the exact every-tick computation. kv*_k (a search every
// gain_limit_stride_ticks, each tick the smaller neighbour, every tick near sampled minima and
// branch switches) is never above velocity_gain_limit of that tick's own local model (1e-6: the
// bisection bracket; before the dense ticks it was 19 % above at k = 826). The fast forms stand in
// for the exact ones (equal within 1e-6 / 1e-9: GainLimit.SchurCohnSearchEqualsTheEigenvalueSearch,
// ModalLearningCheckEqualsTheLuForm) to keep this test short under ASan. γ*_k (check every 50 ticks,
// smaller neighbour; unchanged by this work but for rounding) is NOT strictly conservative: measured
// ≤ 1.8e-5 above the tick's own check (every 5th tick), near the switches; asserted ≤ 5e-5. γ = 0.3
// of the shipped configs is ~3× below η·γ* ≈ 1.0, so γ* does not bind there.
TEST(SampledRcilc, GainLimitsConservativeAgainstTheExactEveryTickComputation) {
  const pc::SampledRcilc law = make_law();
  const pc::SampledRcilcSettings s = settings();
  const pc::InverseTrace tr = pc::invert_along_reference(pc::PhysicalParams{}, s.P0_Pa, target_reference());
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(1e-3, 20.0).alpha();
  const pc::LoopTiming t{1e-3, 0.01, 1};
  double worst_kv = 0.0, worst_gamma = 0.0;  // max of limit/exact
  for (std::size_t k = 0; k < target_reference().size(); ++k) {
    const double exact = pc::velocity_gain_limit(tr.local[k], t, fd, s.kappa1).kv_max;
    worst_kv = std::max(worst_kv, law.gain_limit(k) / exact);
    ASSERT_LE(law.gain_limit(k), exact * (1 + 1e-6)) << "k = " << k;
    if (k % 5 != 0) continue;
    const pc::LoopPlant& m = tr.local[k];
    const double g = pc::learning_convergence(m, t, fd, s.kappa2 / m.c, s.kappa1, m, s.model_valve_lag_s,
                                              law.learning_input_gain(k), s.learning_gain, s.q_sigma_s, 600, true)
                         .gamma_max;
    worst_gamma = std::max(worst_gamma, law.learning_gain_limit(k) / g);
    ASSERT_LE(law.learning_gain_limit(k), g * (1 + 5e-5)) << "k = " << k;
  }
  std::printf("limit/exact, worst tick: kv* %.9f, gamma* %.9f\n", worst_kv, worst_gamma);
}

// branch_side.hpp: each phase keeps the side of P_th its warm start is on, by the margin or by the
// warm start's own distance from P_th where that is smaller — so the warm start itself passes
// unchanged (exact compares: no rounding when a value already is on its side), a value on the
// other side comes back to the bound, and the switches are where the side changes (periodic).
TEST(SampledRcilc, SideClampKeepsTheWarmStartsSideAndNeverMovesIt) {
  const double th = 1.75528e5, margin = 2000.0;
  const std::vector<double> ws{1.9e5, th + 500.0, th, th - 300.0, 1.6e5, th + 4000.0};
  const pc::BranchSideClamp c(ws, th, margin);
  for (std::size_t k = 0; k < ws.size(); ++k) EXPECT_EQ(c.clamp(k, ws[k]), ws[k]) << "k = " << k;
  EXPECT_EQ(c.bound(0), th + margin);
  EXPECT_EQ(c.bound(1), th + 500.0);  // the warm start is nearer P_th than the margin
  EXPECT_EQ(c.bound(2), th);          // exactly on P_th: the low side, bound P_th
  EXPECT_EQ(c.bound(3), th - 300.0);
  EXPECT_EQ(c.bound(4), th - margin);
  EXPECT_EQ(c.clamp(0, th - 10.0), th + margin);  // pushed back to its side
  EXPECT_EQ(c.clamp(1, th), th + 500.0);
  EXPECT_EQ(c.clamp(4, th + 1.0), th - margin);
  EXPECT_EQ(c.clamp(4, 1.0e5), 1.0e5);  // on its side: unchanged
  EXPECT_EQ(c.switches(), (std::vector<std::size_t>{2, 5}));  // high→low at 2, low→high at 5; 5 → 0 stays high
}

// switch_command_hold_s: for hold_ticks after each entry of the warm start into the high-K side, the
// whole command is kept on that side; exits to the low side hold nothing (measured: clipping the
// feedback there moved the 10 kg valve crossing a tick ahead of the τ̂·dP/dt impulse, docs/control.md).
TEST(SampledRcilc, CommandHoldOnlyAfterEntriesIntoTheHighSide) {
  const double th = 1.75528e5;
  const std::vector<double> ws{1.9e5, th + 500.0, th, th - 300.0, 1.6e5, th + 4000.0, 1.9e5, 1.6e5};
  const pc::BranchSideClamp none(ws, th, 2000.0);
  const pc::BranchSideClamp c(ws, th, 2000.0, 2);
  EXPECT_EQ(c.switches(), (std::vector<std::size_t>{0, 2, 5, 7}));  // into high at 0 (from 7, periodic) and 5
  std::vector<std::size_t> held;
  for (std::size_t k = 0; k < ws.size(); ++k) {
    if (c.hold(k)) held.push_back(k);
    EXPECT_FALSE(none.hold(k));
    EXPECT_EQ(c.bound(k), none.bound(k));  // the hold changes no bound
  }
  // entries into the high side: 5 (from 4) and 0 (from 7, periodic): 2 ticks each
  EXPECT_EQ(held, (std::vector<std::size_t>{0, 1, 5, 6}));
}

// In the law: on held phases P0 + u stays on the warm start's side, and the hold only shortens the
// feedback towards 0 (|u_r| never grows, so kv_eff ≤ η·kv*_k still bounds it); elsewhere nothing changes.
TEST(SampledRcilc, CommandHoldKeepsTheCommandOnItsSideAndOnlyShortensTheFeedback) {
  pc::SampledRcilcSettings s = settings();
  s.switch_side_margin_Pa = 2000.0;
  s.switch_guard_s = 0.02;
  s.switch_guard_after_s = 0.01;
  pc::SampledRcilc plain = make_law(s);
  s.switch_command_hold_s = 0.03;
  pc::SampledRcilc held = make_law(s);
  const auto& ref = target_reference();
  std::size_t hold_phases = 0, shortened = 0;
  for (std::size_t t = 0; t < 3 * ref.size(); ++t) {
    const std::size_t k = t % ref.size();
    pc::TickInput in;
    in.k = k;
    in.ref = ref[k];
    // a large error that pushes u_r both ways (the barrier feedback reacts with either sign)
    in.x.x1 = ref[(k + 1999) % 2000].x1 + 0.004 * std::sin(0.05 * static_cast<double>(t));
    in.x.x2 = ref[(k + 1999) % 2000].x2 + 0.02 * std::cos(0.031 * static_cast<double>(t));
    pc::TickOutput a, b;
    plain.step(in, a);
    held.step(in, b);
    ASSERT_EQ(a.u_ilc, b.u_ilc) << "t = " << t;  // the hold leaves the learned part alone (same errors: same memory)
    const pc::SampledRcilcOutput& o = held.last_output();
    ASSERT_LE(o.kv_eff, 0.5 * held.gain_limit(k) * (1 + 1e-12));
    if (held.side_clamp() && held.side_clamp()->hold(k)) {
      ++hold_phases;
      const double P = s.P0_Pa + b.u;
      ASSERT_EQ(held.side_clamp()->clamp(k, P), P) << "t = " << t;  // on its side
      ASSERT_LE(std::abs(b.u_robust), std::abs(a.u_robust) + 1e-9) << "t = " << t;
      ASSERT_GE(b.u_robust * a.u_robust, 0.0) << "t = " << t;  // same sign or 0: only shortened
      shortened += b.u_robust != a.u_robust ? 1 : 0;
    } else {
      ASSERT_EQ(a.u, b.u) << "t = " << t;
    }
    if (k + 1 == ref.size()) { plain.end_trial(); held.end_trial(); }
  }
  EXPECT_EQ(hold_phases, 3u * 30u);  // rig-realistic's default model: one entry into the high side per trial
  EXPECT_GT(shortened, 0u);          // the hold did act
}

// θ̂ (keep_switch_guard_of): a law rebuilt from another model keeps the configured law's side clamp, whose
// crossings the kept feed-forward has (measured with the θ̂ model's own clamp: rig-realistic B+ 307 breach
// ticks in 30 trials). Here the other model is τ̂ = 15 ms against 10: its warm start and bounds differ.
TEST(SampledRcilc, RebuiltLawKeepsTheConfiguredSideClamp) {
  pc::SampledRcilcSettings s = settings();
  s.switch_side_margin_Pa = 2000.0;
  s.switch_command_hold_s = 0.03;
  const pc::SampledRcilc configured = make_law(s);
  s.model_valve_lag_s = 0.015;
  pc::SampledRcilc rebuilt = make_law(s);
  ASSERT_TRUE(configured.side_clamp() && rebuilt.side_clamp());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < target_reference().size(); ++k)
    differ += configured.side_clamp()->bound(k) != rebuilt.side_clamp()->bound(k) ? 1 : 0;
  ASSERT_GT(differ, 0u);
  rebuilt.keep_switch_guard_of(configured);
  for (std::size_t k = 0; k < target_reference().size(); ++k) {
    ASSERT_EQ(rebuilt.side_clamp()->bound(k), configured.side_clamp()->bound(k)) << "k = " << k;
    ASSERT_EQ(rebuilt.side_clamp()->hold(k), configured.side_clamp()->hold(k)) << "k = " << k;
  }
}
