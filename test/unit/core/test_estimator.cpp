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
  pmilc::test::AllocationScope scope;
  for (int k = 0; k < 100000; ++k) {
    const double y = 0.02 * std::sin(1e-3 * k);
    acc += a.update(y, 1e3).x2_hat + b.update(y, 1e3).x2_hat;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}
