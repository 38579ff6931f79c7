// Velocity estimators: closed forms (α-β filter, low-pass on a ramp), noisy tracking
// against the raw finite difference, recovery from a wrong start, no allocation.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <random>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/estimator.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

namespace {
DiscreteStateSpace<2> pm_model() {
  return nominal_discrete_model(PhysicalParams{}, 1.8e5, DampingBranch::inflation, 1e-3);
}
}  // namespace

// Double integrator with piecewise-constant acceleration noise: the steady-state Kalman
// gain is Kalata's α-β filter, λ = σ_a dt²/σ_v,
//   α = −(λ² + 8λ − (λ+4)√(λ²+8λ))/8,  β = (λ² + 4λ − λ√(λ²+8λ))/4,  K = [α, β/dt].
// The DARE iteration stops at 1e-13 relative change; 1e-8 relative on K leaves room
// for the slow tail of the iteration (closed-loop pole near 1 for small λ).
TEST(Kalman, DareMatchesAlphaBetaClosedForm) {
  const double dt = 1e-3;
  DiscreteStateSpace<2> m;
  m.A << 1.0, dt, 0.0, 1.0;
  m.B << 0.5 * dt * dt, dt;
  m.C << 1.0, 0.0;
  m.dt_s = dt;
  for (double sa : {0.1, 10.0, 1000.0}) {
    const double sv = 1e-5;
    const SteadyStateKalman kf(m, KalmanNoise{sa * sa, sv * sv});
    const double l = sa * dt * dt / sv, r = std::sqrt(l * l + 8 * l);
    const double alpha = -(l * l + 8 * l - (l + 4) * r) / 8, beta = (l * l + 4 * l - l * r) / 4;
    EXPECT_NEAR(kf.gain()(0), alpha, 1e-8 * alpha) << "σ_a = " << sa;
    EXPECT_NEAR(kf.gain()(1), beta / dt, 1e-8 * beta / dt) << "σ_a = " << sa;
  }
}

// On the PM model the converged P solves the DARE (residual relative to ‖P‖) and the
// filter's error dynamics (I − KC)A are stable.
TEST(Kalman, RiccatiConvergesOnPmModel) {
  const auto m = pm_model();
  const KalmanNoise nz{1.0, 1e-10};
  const SteadyStateKalman kf(m, nz);
  const Eigen::Matrix2d& P = kf.prior_covariance();
  const Eigen::Vector2d gw(0.5e-6, 1e-3);
  const Eigen::Matrix2d Q = nz.accel_var * gw * gw.transpose();
  const Eigen::Vector2d APc = m.A * P * m.C.transpose();
  const Eigen::Matrix2d res = m.A * P * m.A.transpose() + Q - APc * APc.transpose() / (m.C.dot(P * m.C.transpose()) + nz.meas_var) - P;
  EXPECT_LE(res.norm(), 1e-10 * P.norm());  // 1e-10: the iteration stops at 1e-13 relative change
  EXPECT_LT(kf.error_dynamics().eigenvalues().cwiseAbs().maxCoeff(), 1.0);
  EXPECT_GT(kf.riccati_iterations(), 1u);
}

// Low-pass on a ramp x1 = v·t from reset at the true position: v̂[n] = v(1 − (1 − α)^n) by hand.
TEST(FilteredDifference, RampMatchesHandRecursion) {
  const double dt = 1e-3, fc = 20.0, v = 0.05;
  FilteredDifference fd(dt, fc);
  const double alpha = 1.0 - std::exp(-2.0 * std::numbers::pi * fc * dt);
  EXPECT_DOUBLE_EQ(fd.alpha(), alpha);
  fd.reset(0.0);
  StateEstimate s;
  for (int n = 1; n <= 50; ++n) {
    s = fd.update(v * n * dt, 0.0);
    EXPECT_NEAR(s.x2_hat, v * (1.0 - std::pow(1.0 - alpha, n)), 1e-12) << n;  // rounding of x/dt: ~1e-14 m/s
  }
  EXPECT_EQ(s.x1_hat, v * 50 * dt);
}

namespace {
struct Rms { double raw = 0, filtered = 0, kalman = 0; };
// PM model driven by a 1 Hz pressure sine (±3e4 Pa → ~±5 mm), plus acceleration
// disturbance σ = 0.1 m/s² per tick; encoder noise σ_v = 10 µm. RMS velocity error of each
// estimator after a 0.5 s settling period.
Rms noisy_sine_rms(unsigned seed) {
  const auto m = pm_model();
  const double dt = 1e-3, sv = 1e-5, sa = 0.1;
  std::mt19937 gen(seed);
  std::normal_distribution<double> meas(0.0, sv), acc(0.0, sa);
  const Eigen::Vector2d gw(0.5 * dt * dt, dt);
  SteadyStateKalman kf(m, KalmanNoise{sa * sa, sv * sv});
  FilteredDifference fd(dt, 30.0);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  kf.reset(0.0);
  fd.reset(0.0);
  double y_prev = 0.0, u_prev = 0.0;
  Rms r;
  int n = 0;
  for (int k = 1; k <= 3000; ++k) {
    x = m.next(x, u_prev) + gw * acc(gen);
    const double y = x(0) + meas(gen);
    const double raw = (y - y_prev) / dt;
    const StateEstimate sk = kf.update(y, u_prev), sf = fd.update(y, u_prev);
    if (k > 500) {
      r.raw += (raw - x(1)) * (raw - x(1));
      r.filtered += (sf.x2_hat - x(1)) * (sf.x2_hat - x(1));
      r.kalman += (sk.x2_hat - x(1)) * (sk.x2_hat - x(1));
      ++n;
    }
    y_prev = y;
    u_prev = 3e4 * std::sin(2.0 * std::numbers::pi * k * dt);
  }
  r.raw = std::sqrt(r.raw / n), r.filtered = std::sqrt(r.filtered / n), r.kalman = std::sqrt(r.kalman / n);
  return r;
}
}  // namespace

// The raw difference has RMS ≈ √2·σ_v/dt ≈ 14 mm/s of noise alone; both estimators must do
// better, the model-based Kalman filter by a wide margin (factor 3 is conservative).
TEST(Kalman, BeatsRawFiniteDifferenceOnNoisySine) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Rms r = noisy_sine_rms(seed);
    EXPECT_NEAR(r.raw, std::sqrt(2.0) * 1e-5 / 1e-3, 0.2 * std::sqrt(2.0) * 1e-2);  // sanity of the setup, ±20 %
    EXPECT_LT(r.kalman, r.raw / 3.0) << "seed " << seed;
    EXPECT_LT(r.filtered, r.raw) << "seed " << seed;
  }
}

// Started at the wrong position (0 instead of 5 mm) and velocity (0 instead of the true
// one), without noise, both estimators converge to the true velocity: the Kalman error
// decays like ρ((I−KC)A)^n, the difference filter like (1−α)^n. 1e-6 m/s after 1000 ticks.
TEST(Estimators, ConvergeFromWrongInitialState) {
  const auto m = pm_model();
  SteadyStateKalman kf(m, KalmanNoise{1.0, 1e-10});
  FilteredDifference fd(1e-3, 30.0);
  Eigen::Vector2d x(5e-3, 0.05);
  kf.reset(0.0);
  fd.reset(0.0);
  StateEstimate sk, sf;
  double u_prev = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    x = m.next(x, u_prev);
    sk = kf.update(x(0), u_prev);
    sf = fd.update(x(0), u_prev);
    u_prev = 1e4;
  }
  EXPECT_NEAR(sk.x2_hat, x(1), 1e-6);
  EXPECT_NEAR(sk.x1_hat, x(0), 1e-6);
  // The plain difference lags an accelerating signal by ≈ ẍ/(α/dt): allow 1e-4 m/s.
  EXPECT_NEAR(sf.x2_hat, x(1), 1e-4);
}

TEST(Estimators, RejectNonFiniteSamples) {
  SteadyStateKalman kf(pm_model(), KalmanNoise{1.0, 1e-10});
  FilteredDifference fd(1e-3, 30.0);
  VelocityEstimator* es[] = {&kf, &fd};
  for (VelocityEstimator* e : es) {
    e->reset(1e-3);
    const StateEstimate good = e->update(1.1e-3, 0.0);
    const StateEstimate held = e->update(std::nan(""), 0.0);
    EXPECT_EQ(held.x2_hat, good.x2_hat);
    EXPECT_EQ(e->rejected_samples(), 1u);
    EXPECT_TRUE(std::isfinite(e->update(1.2e-3, 0.0).x2_hat));
  }
  EXPECT_THROW(FilteredDifference(0.0, 10.0), std::invalid_argument);
  EXPECT_THROW(FilteredDifference(1e-3, -1.0), std::invalid_argument);
  EXPECT_THROW(SteadyStateKalman(pm_model(), KalmanNoise{0.0, 1e-10}), std::invalid_argument);
}

TEST(Estimators, HundredThousandUpdatesAllocateNothing) {
  SteadyStateKalman kf(pm_model(), KalmanNoise{1.0, 1e-10});
  FilteredDifference fd(1e-3, 30.0);
  VelocityEstimator& a = kf;
  VelocityEstimator& b = fd;
  double acc = 0.0;
  std::uint64_t seq = 0;
  pmilc::test::AllocationScope scope;
  for (int k = 0; k < 100000; ++k) {
    const double y = 0.02 * std::sin(1e-3 * k);
    acc += a.update(y, 1e3).x2_hat + b.update(y, 1e3).x2_hat;
    seq += (k % 37) < 30 ? 1 : 0;  // the daemon's path, with 7-tick gaps and a 3-period tick
    acc += a.update_sample(y, seq, 1e3, k % 101 == 0 ? 3 : 1).x2_hat + b.update_sample(y, seq, 1e3).x2_hat;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

// ---- Sample gaps (update_sample): the daemon's call with the backend's newest sample ------------------

namespace {
DiscreteStateSpace<2> double_integrator(double dt) {
  DiscreteStateSpace<2> m;
  m.A << 1.0, dt, 0.0, 1.0;
  m.B << 0.5 * dt * dt, dt;
  m.C << 1.0, 0.0;
  m.dt_s = dt;
  return m;
}
// Feeds a ramp x = v·t (t = tick·dt) from tick 1 to `ticks`, a new sample every `gap` ticks and
// the last one repeated in between (what HwBackend returns across a link gap); per tick → v̂.
template <class F>
void ramp_with_gaps(VelocityEstimator& e, double v, int gap, int ticks, F&& per_tick) {
  const double dt = 1e-3;
  e.reset(0.0);
  std::uint64_t seq = 0;
  double x = 0.0;
  (void)e.update_sample(x, seq, 0.0);  // tick 0: the sample taken at reset
  for (int k = 1; k <= ticks; ++k) {
    const bool is_new = k % gap == 0;
    if (is_new) x = v * k * dt, ++seq;
    per_tick(k, is_new, e.update_sample(x, seq, 0.0));
  }
}
}  // namespace

// With exactly one new sample per tick both entry points are the old recursion, bit for bit:
// update() against the formulas as they were written before update_sample existed, and
// update_sample() against update() (the daemon on the sim, and pmilc-replay --verify, rely on it).
TEST(Estimators, OneSamplePerTickIsBitIdenticalToTheOldRecursion) {
  const auto m = pm_model();
  const double dt = 1e-3, fc = 20.0;
  SteadyStateKalman kf(m, KalmanNoise{1.0, 1e-10}), kf2(m, KalmanNoise{1.0, 1e-10});
  FilteredDifference fd(dt, fc), fd2(dt, fc);
  kf.reset(1e-3), kf2.reset(1e-3), fd.reset(1e-3), fd2.reset(1e-3);
  const Eigen::Vector2d K = kf.gain();
  Eigen::Vector2d xk(1e-3, 0.0);  // the old Kalman state
  double prev = 1e-3, v = 0.0;    // the old difference filter state
  std::mt19937 gen(7);
  std::normal_distribution<double> noise(0.0, 1e-5);
  for (int k = 1; k <= 5000; ++k) {
    const double y = 5e-3 * std::sin(2.0 * std::numbers::pi * k * dt) + noise(gen);
    const double u = 3e4 * std::cos(2.0 * std::numbers::pi * k * dt);
    const Eigen::Vector2d prior = m.A * xk + m.B * u;
    xk = prior + K * (y - m.C.dot(prior));
    const double raw = (y - prev) / dt;
    v += fd.alpha() * (raw - v);
    prev = y;
    const StateEstimate a = kf.update(y, u), b = kf2.update_sample(y, static_cast<std::uint64_t>(k), u);
    const StateEstimate c = fd.update(y, u), d = fd2.update_sample(y, static_cast<std::uint64_t>(k), u);
    ASSERT_EQ(a.x1_hat, xk(0)) << k;
    ASSERT_EQ(a.x2_hat, xk(1)) << k;
    ASSERT_EQ(b.x1_hat, a.x1_hat) << k;
    ASSERT_EQ(b.x2_hat, a.x2_hat) << k;
    ASSERT_EQ(c.x2_hat, v) << k;
    ASSERT_EQ(d.x2_hat, c.x2_hat) << k;
    ASSERT_EQ(d.x1_hat, c.x1_hat) << k;
  }
  EXPECT_TRUE(kf2.steady());
}

// A ramp sampled every 1, 5 or 30 ticks: the difference is taken over the whole interval and the
// low-pass over its time, so at every new sample v̂ is the gap-free value v(1 − (1 − α)^k)
// (1e-12 m/s: rounding of Δx/(n dt) and of exp), held in between: never above v (no n× spike).
// The old per-tick recursion on the same repeated samples spikes: 3.5·v after 30 ticks.
TEST(FilteredDifference, RampWithGapsHasNoSpike) {
  const double v = 0.05;
  for (int gap : {1, 5, 30}) {
    FilteredDifference fd(1e-3, 20.0);
    const double a = fd.alpha();
    double held = 0.0, vmax = 0.0;
    ramp_with_gaps(fd, v, gap, 600, [&](int k, bool is_new, StateEstimate s) {
      if (is_new) {
        EXPECT_NEAR(s.x2_hat, v * (1.0 - std::pow(1.0 - a, k)), 1e-12) << "gap " << gap << " k " << k;
        EXPECT_EQ(s.x1_hat, v * k * 1e-3);
        held = s.x2_hat;
      } else {
        EXPECT_EQ(s.x2_hat, held) << "a repeated sample changed v̂: gap " << gap << " k " << k;
      }
      vmax = std::max(vmax, s.x2_hat);
    });
    EXPECT_LE(vmax, v * (1.0 + 1e-12)) << "gap " << gap;
    if (gap == 30) {  // the bug this fixes: the same samples through the one-sample-per-tick update()
      FilteredDifference old(1e-3, 20.0);
      old.reset(0.0);
      double omax = 0.0;
      for (int k = 1; k <= 600; ++k) omax = std::max(omax, old.update(v * (k / gap) * gap * 1e-3, 0.0).x2_hat);
      EXPECT_GT(omax, 3.0 * v);
    }
  }
}

// The Kalman filter on a model the ramp follows exactly (double integrator, u = 0): after the
// gap-free start has converged (1500 ticks: the error decays like ρ((I−KC)A)^k), predict-only
// ticks continue the ramp and the next sample has no innovation: |v̂ − v| < 1e-6·v at every tick.
TEST(Kalman, RampWithGapsHasNoSpike) {
  const double v = 0.05;
  for (int gap : {1, 5, 30}) {
    SteadyStateKalman kf(double_integrator(1e-3), KalmanNoise{1.0, 1e-10});
    const double rho = kf.error_dynamics().eigenvalues().cwiseAbs().maxCoeff();
    ASSERT_LT(std::pow(rho, 1500), 1e-9);
    VelocityEstimator& e = kf;
    e.reset(0.0);
    std::uint64_t seq = 0;
    for (int k = 1; k <= 3000; ++k) {
      const bool is_new = k <= 1500 || k % gap == 0;
      seq += is_new ? 1 : 0;
      const double y = is_new ? v * k * 1e-3 : v * (k / gap) * gap * 1e-3;
      const StateEstimate s = e.update_sample(y, seq, 0.0);
      if (k > 1500) {
        ASSERT_NEAR(s.x2_hat, v, 1e-6 * v) << "gap " << gap << " k " << k;
        ASSERT_NEAR(s.x1_hat, v * k * 1e-3, 1e-9) << "gap " << gap << " k " << k;  // predicted, not held
      }
    }
  }
}

// A tick that spans several control periods (the daemon's thread stalled, the clock skipped
// deadlines: `periods` > 1) on a ramp, with a new sample and as a repeat: the interval is the
// periods, not the ticks; the converged estimates stay at v (1e-6·v, as the gap test above).
TEST(Estimators, TickSpanningSeveralPeriodsHasNoSpike) {
  const double v = 0.05, dt = 1e-3;
  FilteredDifference fd(dt, 20.0);
  SteadyStateKalman kf(double_integrator(dt), KalmanNoise{1.0, 1e-10});
  VelocityEstimator* es[] = {&fd, &kf};
  for (VelocityEstimator* e : es) {
    e->reset(0.0);
    std::uint64_t seq = 0;
    int k = 0;
    for (; k < 1500; ++k) (void)e->update_sample(v * (k + 1) * dt, ++seq, 0.0);
    k += 30;  // one tick 30 periods late, with a new sample
    StateEstimate s = e->update_sample(v * k * dt, ++seq, 0.0, 30);
    EXPECT_NEAR(s.x2_hat, v, 1e-6 * v);
    EXPECT_NEAR(s.x1_hat, v * k * dt, 1e-9);
    s = e->update_sample(v * k * dt, seq, 0.0, 10);  // a repeat that spans 10 periods …
    k += 11;
    s = e->update_sample(v * k * dt, ++seq, 0.0);  // … then a new sample one period later: 11 ticks
    EXPECT_NEAR(s.x2_hat, v, 1e-6 * v);
    EXPECT_NEAR(s.x1_hat, v * k * dt, 1e-9);
  }
}

// A 1 mm displacement the model did not predict, seen after a 30-tick gap: the gap's
// time-varying gain spreads it over the gap's time. Bound: the velocity jump is < 2 × the mean
// velocity of that displacement over the gap (1 mm / 30 ms = 33 mm/s) and > 0.5 × (it is
// corrected, not ignored). After the gap P re-converges: steady() again within 200 ticks (measured 50).
TEST(Kalman, InnovationAfterAGapIsSpreadOverTheGap) {
  const auto m = double_integrator(1e-3);
  SteadyStateKalman kf(m, KalmanNoise{1.0, 1e-10});
  VelocityEstimator& e = kf;
  e.reset(0.0);
  for (std::uint64_t s = 1; s <= 100; ++s) (void)e.update_sample(0.0, s, 0.0);  // at rest
  for (int k = 0; k < 29; ++k) (void)e.update_sample(0.0, 100, 0.0);            // 29 repeats: a 30-tick gap
  EXPECT_FALSE(kf.steady());
  const StateEstimate after = e.update_sample(1e-3, 101, 0.0);
  const double mean_v = 1e-3 / 30e-3;
  EXPECT_GT(after.x2_hat, 0.5 * mean_v);
  EXPECT_LT(after.x2_hat, 2.0 * mean_v);
  // The steady-state gain on the same innovation: K2·1 mm = 0.080 m/s here (measured 0.0437 m/s
  // with the gap's gain: 1.3× the mean, against 2.4×).
  EXPECT_GT(kf.gain()(1) * 1e-3, 1.5 * after.x2_hat);
  int back = 0;
  for (std::uint64_t s = 102; !kf.steady() && back < 1000; ++s, ++back) (void)e.update_sample(1e-3, s, 0.0);
  EXPECT_LT(back, 200);
  std::printf("info: after the 30-tick gap v̂ = %.4f m/s (mean over the gap %.4f, K2·Δ %.3f); steady again after %d ticks\n",
              after.x2_hat, mean_v, kf.gain()(1) * 1e-3, back);
}

// On the PM model with an input, predict-only ticks are x̂ ← A x̂ + B u with each tick's u
// (1e-15 relative: the same products, only the evaluation order may differ).
TEST(Kalman, PredictOnlyFollowsTheModel) {
  const auto m = pm_model();
  SteadyStateKalman kf(m, KalmanNoise{1.0, 1e-10});
  VelocityEstimator& e = kf;
  e.reset(0.0);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  double u = 0.0;
  for (std::uint64_t s = 1; s <= 200; ++s) {
    x = m.next(x, u);
    (void)e.update_sample(x(0), s, u);
    u = 2e4 * std::sin(0.01 * static_cast<double>(s));
  }
  StateEstimate s = e.update_sample(x(0), 200, u);  // the first repeat
  Eigen::Vector2d xh(s.x1_hat, s.x2_hat);
  for (int k = 0; k < 40; ++k) {
    u = 2e4 * std::cos(0.1 * k);
    const Eigen::Vector2d want = m.next(xh, u);
    s = e.update_sample(x(0), 200, u);
    ASSERT_NEAR(s.x1_hat, want(0), 1e-15 * std::fabs(want(0)) + 1e-300) << k;
    ASSERT_NEAR(s.x2_hat, want(1), 1e-15 * std::fabs(want(1)) + 1e-300) << k;
    xh << s.x1_hat, s.x2_hat;
  }
}

// A new non-finite sample is rejected and counted, the tick treated as one without a sample
// (held / predicted); the next good sample spans the whole interval since the last accepted
// one: the ramp's v within 1e-6 m/s (not 3v, nor v/3).
TEST(Estimators, NonFiniteSampleRejectedOnTheSamplePath) {
  FilteredDifference fd(1e-3, 20.0);
  SteadyStateKalman kf(double_integrator(1e-3), KalmanNoise{1.0, 1e-10});
  VelocityEstimator* es[] = {&fd, &kf};
  const double v = 0.05;
  for (VelocityEstimator* e : es) {
    e->reset(0.0);
    std::uint64_t k = 1;
    for (; k <= 1500; ++k) (void)e->update_sample(v * static_cast<double>(k) * 1e-3, k, 0.0);
    const StateEstimate good = e->update_sample(v * static_cast<double>(k - 1) * 1e-3, k - 1, 0.0);  // a repeat
    const StateEstimate nan = e->update_sample(std::nan(""), k, 0.0);
    EXPECT_TRUE(std::isfinite(nan.x1_hat) && std::isfinite(nan.x2_hat));
    EXPECT_EQ(e->rejected_samples(), 1u);
    const StateEstimate next = e->update_sample(v * static_cast<double>(k + 2) * 1e-3, k + 1, 0.0);
    EXPECT_NEAR(next.x2_hat, v, 1e-6) << "good " << good.x2_hat;
  }
  // A new sample with a non-finite input (Kalman only: it uses u) is rejected as well.
  const StateEstimate held = kf.update_sample(1e-3, 99999, std::nan(""));
  EXPECT_EQ(kf.rejected_samples(), 2u);
  EXPECT_TRUE(std::isfinite(held.x1_hat) && std::isfinite(held.x2_hat));
}

// Past max_gap_ticks() the gap is not bridged: repeats no longer predict (the Kalman estimate
// holds), and the next new sample restarts the estimator there with x̂2 = 0.
TEST(Estimators, LongGapRestartsAtTheNextSample) {
  FilteredDifference fd(1e-3, 20.0);
  SteadyStateKalman kf(pm_model(), KalmanNoise{1.0, 1e-10});
  VelocityEstimator* es[] = {&fd, &kf};
  for (VelocityEstimator* e : es) {
    e->set_max_gap_ticks(20);
    e->reset(0.0);
    std::uint64_t s = 1;
    for (; s <= 50; ++s) (void)e->update_sample(1e-4 * static_cast<double>(s), s, 1e3);
    StateEstimate last{};
    for (int k = 1; k <= 25; ++k) {
      const StateEstimate r = e->update_sample(1e-4 * 50.0, 50, 1e3);
      if (k > 20) {
        EXPECT_EQ(r.x2_hat, last.x2_hat) << "a repeat past the limit still moved the estimate";
      }
      last = r;
    }
    const StateEstimate r = e->update_sample(9e-3, 51, 1e3);
    EXPECT_EQ(r.x1_hat, 9e-3);
    EXPECT_EQ(r.x2_hat, 0.0);
    // 20 ticks (19 repeats) is still bridged: a differenced velocity, not a restart.
    for (int k = 0; k < 19; ++k) (void)e->update_sample(9e-3, 51, 1e3);
    EXPECT_NE(e->update_sample(9.5e-3, 52, 1e3).x2_hat, 0.0);
  }
}
