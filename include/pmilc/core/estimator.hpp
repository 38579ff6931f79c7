// Velocity estimators for a position-only sensor (the rig's encoder gives x1).
// Both are allocation-free per step and share one small interface:
//   reset(x1)                      — start at position x1 [m], velocity 0
//   update(measured_x1, applied_u) — one NEW sample, exactly one period after the last
//     one → {x̂1 [m], x̂2 [m/s]} (the study runner and the sim: one sample per tick);
//     applied_u [Pa] is the input held over the interval that ends at this sample
//     (the previous tick's command), which is what moved the state since the last one.
//   update_sample(measured_x1, sequence, applied_u, periods = 1) — the daemon's call, once
//     per tick with the backend's newest sample, which may be a repeat (same sequence: a
//     link or node gap). A repeat is not a measurement: FilteredDifference holds, the
//     Kalman filter predicts only. A new sample spans the periods since the last new one.
//     `periods` > 1: this tick came late (the daemon's thread stalled, deadlines skipped).
// A non-finite sample or input is rejected (state held, counted), so NaN never
// enters the filter state; the supervisor is the one to act on a bad sensor.
//
// Intervals are counted in control periods, not taken from stamp_ns: both filters are
// discrete on the tick (the Kalman model is (3) sampled at dt, predicted with each tick's
// applied input), the sim delivers one sample per plant step whatever the wall clock does
// (its stamps follow the wake-ups), and pmilc-replay --verify replays per tick bit-exactly:
// with one new sample per tick update_sample() is bit-identical to update(). On the
// hardware a gap is then measured to within the sample's phase against the tick (±1 tick).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>

#include "pmilc/core/state_space.hpp"

namespace pmilc::core {

struct StateEstimate {
  double x1_hat = 0.0;  // [m]
  double x2_hat = 0.0;  // [m/s]
};

class VelocityEstimator {
 public:
  // Gaps longer than this (ticks between two new samples) are not bridged: the next new
  // sample restarts the estimator there (x̂1 = sample, x̂2 = 0), and a repeat past it no
  // longer predicts. The daemon sets it from the supervisor's stale_after, whose
  // sensor-stale trip acts first; 100 ticks otherwise.
  static constexpr std::uint32_t kDefaultMaxGapTicks = 100;

  virtual ~VelocityEstimator() = default;
  void reset(double x1_m) noexcept {
    have_seq_ = false;
    ticks_ = 0;
    restart(x1_m);
  }
  virtual StateEstimate update(double measured_x1_m, double applied_u_Pa) noexcept = 0;

  // periods: control periods since the last call (1; more after a stall of the caller, during
  // which the plant moved on under the held input). Bounded work: ≤ max_gap_ticks() predictions.
  StateEstimate update_sample(double measured_x1_m, std::uint64_t sequence, double applied_u_Pa,
                              std::uint32_t periods = 1) noexcept {
    periods = std::clamp<std::uint32_t>(periods, 1, max_gap_ticks_ + 1);
    const std::uint32_t before = ticks_;
    ticks_ = before > max_gap_ticks_ ? before : before + periods;  // ticks since the last new sample (capped)
    const bool repeat = have_seq_ && sequence == last_seq_;
    const bool rejected = !repeat && !accepts(measured_x1_m, applied_u_Pa);
    rejected_ += rejected ? 1u : 0u;
    // No measurement this tick (a repeat, or rejected: the next good sample spans this tick too);
    // predicted up to max_gap_ticks after the last sample, held from there.
    if (repeat || rejected) {
      for (std::uint32_t t = before + 1; t <= ticks_ && t <= max_gap_ticks_; ++t) (void)predict(applied_u_Pa);
      return estimate();
    }
    const std::uint32_t n = have_seq_ ? ticks_ : 1;  // the first sample after reset: one tick, as update()
    have_seq_ = true;
    last_seq_ = sequence;
    ticks_ = 0;
    if (n > max_gap_ticks_) {
      restart(measured_x1_m);
      return estimate();
    }
    for (std::uint32_t t = 1; t < periods && n > 1; ++t) (void)predict(applied_u_Pa);  // the periods before this one
    return correct(measured_x1_m, applied_u_Pa, n);
  }

  void set_max_gap_ticks(std::uint32_t n) noexcept { max_gap_ticks_ = std::clamp<std::uint32_t>(n, 1, 1u << 30); }
  [[nodiscard]] std::uint32_t max_gap_ticks() const noexcept { return max_gap_ticks_; }
  [[nodiscard]] std::size_t rejected_samples() const noexcept { return rejected_; }

 protected:
  virtual void restart(double x1_m) noexcept = 0;                  // x̂ = (x1, 0)
  [[nodiscard]] virtual StateEstimate estimate() const noexcept = 0;
  [[nodiscard]] virtual bool accepts(double x1_m, double u_Pa) const noexcept = 0;
  virtual StateEstimate predict(double u_Pa) noexcept = 0;          // a tick without a (usable) new sample
  // A new, accepted sample, `ticks` ≥ 1 ticks after the last new one; u_Pa: this tick's held input.
  virtual StateEstimate correct(double x1_m, double u_Pa, std::uint32_t ticks) noexcept = 0;

  std::size_t rejected_ = 0;

 private:
  std::uint64_t last_seq_ = 0;
  bool have_seq_ = false;
  std::uint32_t ticks_ = 0;
  std::uint32_t max_gap_ticks_ = kDefaultMaxGapTicks;
};

// (a) Backward difference (y[k] − y[k−1])/dt through a first-order low-pass with
// cutoff f_c: v += α(raw − v), α = 1 − exp(−2π f_c dt) (the pole of the continuous
// filter mapped exactly to the sample period). Model-free; ignores u.
// Across a gap of n ticks: raw = Δy/(n dt) (the mean velocity over the interval) and
// α_n = 1 − exp(−2π f_c n dt) = 1 − (1 − α)^n (the same continuous filter over n dt with
// that input held), so a gap-free and a gapped ramp give the same v̂ at the same tick;
// during the gap v̂ and x̂1 (the last measurement) are held.
class FilteredDifference final : public VelocityEstimator {
 public:
  FilteredDifference(double dt_s, double cutoff_Hz) : dt_s_(dt_s) {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s)) throw std::invalid_argument("filtered difference: dt must be > 0");
    if (!(cutoff_Hz > 0.0) || !std::isfinite(cutoff_Hz))
      throw std::invalid_argument("filtered difference: cutoff frequency must be > 0 Hz");
    log_keep_ = -2.0 * std::numbers::pi * cutoff_Hz * dt_s;
    alpha_ = 1.0 - std::exp(log_keep_);
  }
  StateEstimate update(double measured_x1_m, double applied_u_Pa) noexcept override {
    if (!accepts(measured_x1_m, applied_u_Pa)) {
      ++rejected_;
      return estimate();
    }
    return correct(measured_x1_m, applied_u_Pa, 1);
  }
  [[nodiscard]] double alpha() const noexcept { return alpha_; }

 protected:
  void restart(double x1_m) noexcept override {
    prev_ = std::isfinite(x1_m) ? x1_m : 0.0;
    v_ = 0.0;
  }
  [[nodiscard]] StateEstimate estimate() const noexcept override { return {prev_, v_}; }
  [[nodiscard]] bool accepts(double x1_m, double /*u_Pa*/) const noexcept override { return std::isfinite(x1_m); }
  StateEstimate predict(double /*u_Pa*/) noexcept override { return estimate(); }
  StateEstimate correct(double x1_m, double /*u_Pa*/, std::uint32_t ticks) noexcept override {
    // n = 1 takes dt and α themselves: bit-identical to the one-sample-per-tick recursion.
    const double n = static_cast<double>(ticks);
    const double raw = (x1_m - prev_) / (ticks == 1 ? dt_s_ : n * dt_s_);
    const double a = ticks == 1 ? alpha_ : 1.0 - std::exp(n * log_keep_);
    v_ += a * (raw - v_);
    prev_ = x1_m;
    return {x1_m, v_};
  }

 private:
  double dt_s_;
  double log_keep_ = 0.0;  // ln(1 − α) = −2π f_c dt
  double alpha_ = 1.0;
  double prev_ = 0.0;
  double v_ = 0.0;
};

struct KalmanNoise {
  double accel_var = 1.0;  // q: variance of the acceleration disturbance held over a tick [(m/s²)²]
  double meas_var = 1e-10; // R: variance of the position measurement noise [m²]
};

// (b) Steady-state Kalman filter on a discrete order-2 model (the nominal reduced
// model (3) sampled with ZOH at dt): x[k+1] = A x + B u + Γw·w, Γw = [dt²/2, dt]ᵀ,
// w ~ N(0, q) (piecewise-constant acceleration noise), y = C x + v, v ~ N(0, R).
// The prior covariance P solves the DARE
//   P = A P Aᵀ + Q − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ,  Q = q Γw Γwᵀ,
// found at construction by fixed-point iteration; K = P Cᵀ (C P Cᵀ + R)⁻¹.
// Gaps (update_sample with a repeated sample): each such tick predicts only,
// x̂ ← A x̂ + B u and P ← A P Aᵀ + Q, and the next new sample is corrected with the
// time-varying gain K = P Cᵀ/(C P Cᵀ + R) of that grown P (Joseph-form update), then the
// Riccati recursion runs on until P is back within kSteadyTol of the DARE's (a few 2×2
// products per tick, only then), and the steady-state gain takes over again. This is the
// exact Kalman filter for a missing measurement: a gap's position error is spread over
// the gap's time (≈ Δ/(n dt) in x̂2) instead of the one-tick gain's Δ·K2; it is stable
// because the Riccati recursion from any P ≥ 0 converges to the stabilising DARE
// solution for (A, C) detectable and (A, Q^½) stabilisable, and P stays bounded (a gap
// predicts at most max_gap_ticks() ticks).
class SteadyStateKalman final : public VelocityEstimator {
 public:
  using Mat2 = Eigen::Matrix2d;
  using Vec2 = Eigen::Vector2d;
  static constexpr double kSteadyTol = 1e-9;  // ‖P − P_dare‖ / ‖P_dare‖ below which K is the DARE's again

  SteadyStateKalman(const DiscreteStateSpace<2>& m, KalmanNoise noise, double rel_tol = 1e-13,
                    std::size_t max_iterations = 1000000)
      : A_(m.A), B_(m.B), C_(m.C), R_(noise.meas_var) {
    if (!(noise.accel_var > 0.0) || !std::isfinite(noise.accel_var) || !(noise.meas_var > 0.0) ||
        !std::isfinite(noise.meas_var))
      throw std::invalid_argument("Kalman: noise variances q and R must be finite and > 0");
    if (!(m.dt_s > 0.0)) throw std::invalid_argument("Kalman: the model has no sample period");
    if (!A_.allFinite() || !B_.allFinite() || !C_.allFinite()) throw std::invalid_argument("Kalman: non-finite model");
    const Vec2 gw(0.5 * m.dt_s * m.dt_s, m.dt_s);
    Q_ = noise.accel_var * gw * gw.transpose();
    Mat2 P = Q_;
    for (iterations_ = 1; iterations_ <= max_iterations; ++iterations_) {
      const Vec2 APc = A_ * P * C_.transpose();
      const double s = C_.dot(P * C_.transpose()) + R_;
      Mat2 Pn = A_ * P * A_.transpose() + Q_ - APc * APc.transpose() / s;
      Pn = 0.5 * (Pn + Pn.transpose());  // keep it symmetric against rounding
      const double change = (Pn - P).norm();
      P = Pn;
      if (change <= rel_tol * P.norm()) break;
    }
    if (iterations_ > max_iterations || !P.allFinite())
      throw std::invalid_argument("Kalman: the Riccati iteration did not converge in " + std::to_string(max_iterations) +
                                  " steps (is (A, C) detectable?)");
    P_ = P;
    K_ = P * C_.transpose() / (C_.dot(P * C_.transpose()) + R_);
    P_post_dare_ = joseph(P_, K_);
  }

  StateEstimate update(double measured_x1_m, double applied_u_Pa) noexcept override {
    if (!accepts(measured_x1_m, applied_u_Pa)) {
      ++rejected_;
      return estimate();
    }
    return correct(measured_x1_m, applied_u_Pa, 1);
  }

  [[nodiscard]] const Vec2& gain() const noexcept { return K_; }
  [[nodiscard]] const Mat2& prior_covariance() const noexcept { return P_; }
  [[nodiscard]] std::size_t riccati_iterations() const noexcept { return iterations_; }
  // True while the DARE's gain is in use (false from a gap until P has re-converged).
  [[nodiscard]] bool steady() const noexcept { return steady_; }
  // Error dynamics of the filter, x̃[k+1] = (I − K C) A x̃[k]: stable iff its eigenvalues are inside the unit circle.
  [[nodiscard]] Mat2 error_dynamics() const noexcept { return (Mat2::Identity() - K_ * C_) * A_; }

 protected:
  void restart(double x1_m) noexcept override {
    x_ << (std::isfinite(x1_m) ? x1_m : 0.0), 0.0;
    steady_ = true;
  }
  [[nodiscard]] StateEstimate estimate() const noexcept override { return {x_(0), x_(1)}; }
  [[nodiscard]] bool accepts(double x1_m, double u_Pa) const noexcept override {
    return std::isfinite(x1_m) && std::isfinite(u_Pa);
  }
  StateEstimate predict(double u_Pa) noexcept override {
    if (!std::isfinite(u_Pa)) return estimate();  // NaN never enters the state (the supervisor trips on it)
    P_post_ = propagate(steady_ ? P_post_dare_ : P_post_);  // no measurement: posterior = prior
    steady_ = false;
    x_ = A_ * x_ + B_ * u_Pa;
    return estimate();
  }
  StateEstimate correct(double x1_m, double u_Pa, std::uint32_t /*ticks: in P*/) noexcept override {
    const Vec2 prior = A_ * x_ + B_ * u_Pa;  // predict over the held input
    if (steady_) {
      x_ = prior + K_ * (x1_m - C_.dot(prior));  // correct with the sample
      return estimate();
    }
    const Mat2 Pp = propagate(P_post_);
    const Vec2 K = Pp * C_.transpose() / (C_.dot(Pp * C_.transpose()) + R_);
    x_ = prior + K * (x1_m - C_.dot(prior));
    P_post_ = joseph(Pp, K);
    steady_ = (Pp - P_).norm() <= kSteadyTol * P_.norm();
    return estimate();
  }

 private:
  [[nodiscard]] Mat2 propagate(const Mat2& P_post) const noexcept { return A_ * P_post * A_.transpose() + Q_; }
  // Posterior covariance (I − KC) P (I − KC)ᵀ + K R Kᵀ: symmetric and ≥ 0 whatever the rounding.
  [[nodiscard]] Mat2 joseph(const Mat2& P_prior, const Vec2& K) const noexcept {
    const Mat2 I_KC = Mat2::Identity() - K * C_;
    return I_KC * P_prior * I_KC.transpose() + R_ * K * K.transpose();
  }

  Mat2 A_;
  Vec2 B_;
  Eigen::RowVector2d C_;
  double R_;
  Mat2 Q_ = Mat2::Zero();
  Mat2 P_ = Mat2::Zero();            // DARE prior covariance
  Mat2 P_post_dare_ = Mat2::Zero();  // its posterior
  Mat2 P_post_ = Mat2::Zero();       // posterior of the current estimate while !steady_
  Vec2 K_ = Vec2::Zero();
  Vec2 x_ = Vec2::Zero();
  bool steady_ = true;
  std::size_t iterations_ = 0;
};

}  // namespace pmilc::core
