// The product's sampled RCILC (rcilc_sampled.hpp): Q-filter kernels vs analytic derivatives,
// warm start vs (1), the per-tick gain bound, determinism, allocation-free step.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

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
}
