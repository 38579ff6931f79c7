// Reference trajectories x_r1(t), x_r2 = ẋ_r1, ẋ_r2 in the deviation variable
// x = x_s − x0 [m]. Assumption 1 (bounded by k_c) and Assumption 3 (spatially
// closed over the trial) are checked here, at configure time, never in the loop.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace pmilc::core {

struct RefSample {
  double x1 = 0.0;     // x_r1 [m]
  double x2 = 0.0;     // x_r2 = ẋ_r1 [m/s]
  double x2dot = 0.0;  // ẋ_r2 [m/s²]
};

// (45) generalised: x_r1 = A·sin(2πf·t + φ) + offset; derivatives analytic.
struct SineReference {
  double amplitude_m = 0.02;
  double offset_m = 0.02;
  double frequency_Hz = 1.0;
  double phase_rad = -std::numbers::pi / 2.0;

  [[nodiscard]] double period_s() const noexcept { return 1.0 / frequency_Hz; }
  [[nodiscard]] RefSample at(double t_s) const noexcept {
    const double w = 2.0 * std::numbers::pi * frequency_Hz;
    const double arg = w * t_s + phase_rad;
    return {amplitude_m * std::sin(arg) + offset_m, amplitude_m * w * std::cos(arg),
            -amplitude_m * w * w * std::sin(arg)};
  }
};

// One trial of the reference sampled at the tick period: the loop only indexes it.
class ReferenceTrajectory {
 public:
  ReferenceTrajectory() = default;
  ReferenceTrajectory(std::vector<RefSample> samples, double dt_s) : samples_(std::move(samples)), dt_s_(dt_s) {
    if (samples_.empty()) throw std::invalid_argument("reference: no samples");
    if (!(dt_s_ > 0.0)) throw std::invalid_argument("reference: tick period must be > 0");
  }
  [[nodiscard]] std::size_t size() const noexcept { return samples_.size(); }
  [[nodiscard]] double dt_s() const noexcept { return dt_s_; }
  [[nodiscard]] double period_s() const noexcept { return dt_s_ * static_cast<double>(samples_.size()); }
  [[nodiscard]] const RefSample& operator[](std::size_t k) const noexcept { return samples_[k]; }
  [[nodiscard]] const std::vector<RefSample>& samples() const noexcept { return samples_; }

  // max |x_r1| and max |x_r2|: the k_c1, k_c2 this reference needs (Assumption 1, (5)).
  [[nodiscard]] double max_abs_x1() const noexcept { return max_abs(&RefSample::x1); }
  [[nodiscard]] double max_abs_x2() const noexcept { return max_abs(&RefSample::x2); }
  [[nodiscard]] double max_abs_x2dot() const noexcept { return max_abs(&RefSample::x2dot); }

 private:
  [[nodiscard]] double max_abs(double RefSample::*field) const noexcept {
    double m = 0.0;
    for (const RefSample& s : samples_) m = std::max(m, std::abs(s.*field));
    return m;
  }
  std::vector<RefSample> samples_;
  double dt_s_ = 1e-3;
};

// Number of ticks in one trial, N = T/dt, or an error if T is not a whole number of ticks.
[[nodiscard]] inline std::size_t ticks_per_trial(double period_s, double dt_s) {
  if (!(period_s > 0.0) || !(dt_s > 0.0)) throw std::invalid_argument("trial period and tick period must be > 0");
  const double n = period_s / dt_s;
  const double rounded = std::round(n);
  if (rounded < 2.0 || std::abs(n - rounded) > 1e-9 * rounded)
    throw std::invalid_argument("trial period T = " + std::to_string(period_s) + " s is not a whole number of ticks of " +
                                std::to_string(dt_s) + " s (N·dt must equal T)");
  return static_cast<std::size_t>(rounded);
}

// Samples a sine over one trial of period T at tick dt (t_k = k·dt, k = 0..N−1).
[[nodiscard]] inline ReferenceTrajectory sample_sine(const SineReference& ref, double trial_period_s, double dt_s) {
  const std::size_t n = ticks_per_trial(trial_period_s, dt_s);
  // Assumption 3: the trial must hold a whole number of periods of the sine.
  const double cycles = trial_period_s * ref.frequency_Hz;
  if (std::abs(cycles - std::round(cycles)) > 1e-9 || std::round(cycles) < 1.0)
    throw std::invalid_argument("reference is not closed over the trial (Assumption 3): T·f = " +
                                std::to_string(cycles) + " is not a whole number of periods");
  std::vector<RefSample> s(n);
  for (std::size_t k = 0; k < n; ++k) s[k] = ref.at(static_cast<double>(k) * dt_s);
  return ReferenceTrajectory(std::move(s), dt_s);
}

// A periodic reference from sampled positions y[0..n] over one trial of period T,
// where y[n] is the sample at t = T (it must equal y[0]: Assumption 3, closed in
// position) and the velocity at the end must match the start (closed in velocity).
// Derivatives are periodic central differences (second order in the sample spacing).
// The result is resampled to the tick period dt by periodic linear interpolation.
[[nodiscard]] inline ReferenceTrajectory sampled_reference(const std::vector<double>& positions_m, double trial_period_s,
                                                           double dt_s, double closure_tolerance_m = 1e-9) {
  if (positions_m.size() < 4) throw std::invalid_argument("sampled reference: need at least 4 points (including t = T)");
  const std::size_t n = positions_m.size() - 1;  // intervals
  const double h = trial_period_s / static_cast<double>(n);
  const double gap = std::abs(positions_m[n] - positions_m[0]);
  if (gap > closure_tolerance_m)
    throw std::invalid_argument("sampled reference is not closed (Assumption 3): x_r1(T) − x_r1(0) = " +
                                std::to_string(positions_m[n] - positions_m[0]) + " m");
  const double v_start = (positions_m[1] - positions_m[0]) / h;
  const double v_end = (positions_m[n] - positions_m[n - 1]) / h;
  // One-sided slopes at both ends may differ by the curvature (O(h·ẍ)); more than that is an open velocity.
  const double curvature_allowance = 4.0 * std::abs(positions_m[2] - 2 * positions_m[1] + positions_m[0]) / h +
                                     4.0 * std::abs(positions_m[n] - 2 * positions_m[n - 1] + positions_m[n - 2]) / h +
                                     closure_tolerance_m / h;
  if (std::abs(v_end - v_start) > curvature_allowance)
    throw std::invalid_argument("sampled reference is not closed in velocity (Assumption 3): x_r2(T) ≠ x_r2(0)");
  auto y = [&](std::ptrdiff_t i) { return positions_m[static_cast<std::size_t>(((i % static_cast<std::ptrdiff_t>(n)) + static_cast<std::ptrdiff_t>(n)) % static_cast<std::ptrdiff_t>(n))]; };
  std::vector<RefSample> knots(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto j = static_cast<std::ptrdiff_t>(i);
    knots[i] = {y(j), (y(j + 1) - y(j - 1)) / (2 * h), (y(j + 1) - 2 * y(j) + y(j - 1)) / (h * h)};
  }
  const std::size_t ticks = ticks_per_trial(trial_period_s, dt_s);
  std::vector<RefSample> s(ticks);
  for (std::size_t k = 0; k < ticks; ++k) {
    const double pos = static_cast<double>(k) * dt_s / h;
    const auto i0 = static_cast<std::size_t>(std::floor(pos)) % n;
    const std::size_t i1 = (i0 + 1) % n;
    const double w = pos - std::floor(pos);
    s[k] = {(1 - w) * knots[i0].x1 + w * knots[i1].x1, (1 - w) * knots[i0].x2 + w * knots[i1].x2,
            (1 - w) * knots[i0].x2dot + w * knots[i1].x2dot};
  }
  return ReferenceTrajectory(std::move(s), dt_s);
}

}  // namespace pmilc::core
