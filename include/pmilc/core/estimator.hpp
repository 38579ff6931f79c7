// Velocity estimators for a position-only sensor (the rig's encoder gives x1).
// Both are allocation-free per step and share one small interface:
//   reset(x1)                      — start at position x1 [m], velocity 0
//   update(measured_x1, applied_u) — one sample → {x̂1 [m], x̂2 [m/s]};
//     applied_u [Pa] is the input held over the interval that ends at this sample
//     (the previous tick's command), which is what moved the state since the last one.
// A non-finite sample or input is rejected (state held, counted), so NaN never
// enters the filter state; the supervisor is the one to act on a bad sensor.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>

#include "pmilc/core/discretize.hpp"

namespace pmilc::core {

struct StateEstimate {
  double x1_hat = 0.0;  // [m]
  double x2_hat = 0.0;  // [m/s]
};

class VelocityEstimator {
 public:
  virtual ~VelocityEstimator() = default;
  virtual void reset(double x1_m) noexcept = 0;
  virtual StateEstimate update(double measured_x1_m, double applied_u_Pa) noexcept = 0;
  [[nodiscard]] std::size_t rejected_samples() const noexcept { return rejected_; }

 protected:
  std::size_t rejected_ = 0;
};

// (a) Backward difference (y[k] − y[k−1])/dt through a first-order low-pass with
// cutoff f_c: v += α(raw − v), α = 1 − exp(−2π f_c dt) (the pole of the continuous
// filter mapped exactly to the sample period). Model-free; ignores u.
class FilteredDifference final : public VelocityEstimator {
 public:
  FilteredDifference(double dt_s, double cutoff_Hz) : dt_s_(dt_s) {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s)) throw std::invalid_argument("filtered difference: dt must be > 0");
    if (!(cutoff_Hz > 0.0) || !std::isfinite(cutoff_Hz))
      throw std::invalid_argument("filtered difference: cutoff frequency must be > 0 Hz");
    alpha_ = 1.0 - std::exp(-2.0 * std::numbers::pi * cutoff_Hz * dt_s);
  }
  void reset(double x1_m) noexcept override {
    prev_ = std::isfinite(x1_m) ? x1_m : 0.0;
    v_ = 0.0;
  }
  StateEstimate update(double measured_x1_m, double /*applied_u_Pa*/) noexcept override {
    if (!std::isfinite(measured_x1_m)) {
      ++rejected_;
      return {prev_, v_};
    }
    const double raw = (measured_x1_m - prev_) / dt_s_;
    v_ += alpha_ * (raw - v_);
    prev_ = measured_x1_m;
    return {measured_x1_m, v_};
  }
  [[nodiscard]] double alpha() const noexcept { return alpha_; }

 private:
  double dt_s_;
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
class SteadyStateKalman final : public VelocityEstimator {
 public:
  using Mat2 = Eigen::Matrix2d;
  using Vec2 = Eigen::Vector2d;

  SteadyStateKalman(const DiscreteStateSpace<2>& m, KalmanNoise noise, double rel_tol = 1e-13,
                    std::size_t max_iterations = 1000000)
      : A_(m.A), B_(m.B), C_(m.C) {
    if (!(noise.accel_var > 0.0) || !std::isfinite(noise.accel_var) || !(noise.meas_var > 0.0) ||
        !std::isfinite(noise.meas_var))
      throw std::invalid_argument("Kalman: noise variances q and R must be finite and > 0");
    if (!(m.dt_s > 0.0)) throw std::invalid_argument("Kalman: the model has no sample period");
    if (!A_.allFinite() || !B_.allFinite() || !C_.allFinite()) throw std::invalid_argument("Kalman: non-finite model");
    const Vec2 gw(0.5 * m.dt_s * m.dt_s, m.dt_s);
    const Mat2 Q = noise.accel_var * gw * gw.transpose();
    const double R = noise.meas_var;
    Mat2 P = Q;
    for (iterations_ = 1; iterations_ <= max_iterations; ++iterations_) {
      const Vec2 APc = A_ * P * C_.transpose();
      const double s = C_.dot(P * C_.transpose()) + R;
      Mat2 Pn = A_ * P * A_.transpose() + Q - APc * APc.transpose() / s;
      Pn = 0.5 * (Pn + Pn.transpose());  // keep it symmetric against rounding
      const double change = (Pn - P).norm();
      P = Pn;
      if (change <= rel_tol * P.norm()) break;
    }
    if (iterations_ > max_iterations || !P.allFinite())
      throw std::invalid_argument("Kalman: the Riccati iteration did not converge in " + std::to_string(max_iterations) +
                                  " steps (is (A, C) detectable?)");
    P_ = P;
    K_ = P * C_.transpose() / (C_.dot(P * C_.transpose()) + R);
  }

  void reset(double x1_m) noexcept override { x_ << (std::isfinite(x1_m) ? x1_m : 0.0), 0.0; }
  StateEstimate update(double measured_x1_m, double applied_u_Pa) noexcept override {
    if (!std::isfinite(measured_x1_m) || !std::isfinite(applied_u_Pa)) {
      ++rejected_;
      return {x_(0), x_(1)};
    }
    const Vec2 prior = A_ * x_ + B_ * applied_u_Pa;          // predict over the held input
    x_ = prior + K_ * (measured_x1_m - C_.dot(prior));        // correct with the sample
    return {x_(0), x_(1)};
  }

  [[nodiscard]] const Vec2& gain() const noexcept { return K_; }
  [[nodiscard]] const Mat2& prior_covariance() const noexcept { return P_; }
  [[nodiscard]] std::size_t riccati_iterations() const noexcept { return iterations_; }
  // Error dynamics of the filter, x̃[k+1] = (I − K C) A x̃[k]: stable iff its eigenvalues are inside the unit circle.
  [[nodiscard]] Mat2 error_dynamics() const noexcept { return (Mat2::Identity() - K_ * C_) * A_; }

 private:
  Mat2 A_;
  Vec2 B_;
  Eigen::RowVector2d C_;
  Mat2 P_ = Mat2::Zero();
  Vec2 K_ = Vec2::Zero();
  Vec2 x_ = Vec2::Zero();
  std::size_t iterations_ = 0;
};

}  // namespace pmilc::core
