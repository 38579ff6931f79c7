// Per-trial metrics accumulated in the RT thread (plain arithmetic, no allocation) and
// handed to the telemetry worker by value through an SPSC ring. The metric names and
// definitions are the study runner's (src/study/runner.hpp TrialMetrics), computed here
// on the state the law saw (estimated or, with estimator "plant-state", true).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/cef.hpp"
#include "pmilc/core/reference.hpp"

namespace pmilc::daemon {

struct TrialStats {
  std::int64_t utime_us = 0;        // CLOCK_MONOTONIC at the trial's end [µs]
  std::int64_t trial = 0;           // 1-based trial index i
  std::int32_t n = 0;               // ticks in the trial
  double dt_s = 0.0;
  double max_abs_z1 = 0.0;          // [m]
  double max_abs_z1dot = 0.0;       // ż1 = x2 − x_r2 [m/s]
  double max_abs_x1 = 0.0;          // [m]
  double max_abs_x2 = 0.0;          // [m/s]
  std::int32_t constraint_violations = 0;  // ticks with |x1| ≥ ks1 or |x2| ≥ ks2 (9)
  std::int32_t barrier_breaches = 0;       // ticks with |z1| ≥ kb1 or |z2| ≥ kb2 (14)
  double max_abs_u = 0.0;           // [Pa]
  std::int32_t clamped = 0;         // ticks whose command the supervisor clamped
  double tv_u = 0.0;                // Σ|u_k − u_{k−1}| [Pa]
  double e_t = 0.0;                 // E_i(T), V¹ part of (22)/(23)
  std::int64_t overruns = 0;        // overruns in this trial
  std::int64_t lateness_p50_ns = 0, lateness_p99_ns = 0, lateness_max_ns = 0;
  std::int64_t compute_max_ns = 0;
  bool learned = false;             // buffers swapped at the end (false: paused or tripped)
  bool tripped = false;             // the supervisor was tripped at the end of the trial
};
static_assert(std::is_trivially_copyable_v<TrialStats>);

// Accumulates one trial tick by tick.
class TrialAccumulator {
 public:
  TrialAccumulator(double ks1_m, double ks2_mps, double kb1_m, double kb2_mps, double kappa1, double p, double q) noexcept
      : ks1_(ks1_m), ks2_(ks2_mps), kb1_(kb1_m), kb2_(kb2_mps), kappa1_(kappa1),
        inv_kb1_(kb1_m > 0.0 ? 1.0 / kb1_m : std::numeric_limits<double>::quiet_NaN()), cef_(kb1_m, kb2_mps, p, q) {}

  // x: state the law used; r: reference at k; u: commanded deviation P − P0 [Pa].
  void tick(double x1, double x2, const core::RefSample& r, double u, bool clamped) noexcept {
    const double z1 = x1 - r.x1;
    const double z1dot = x2 - r.x2;
    // σ of Section II.B with the squared form the law uses; z2 = x2 − σ.
    const double z2 = x2 - (r.x2 - kappa1_ * z1 * core::sigma_cos2(z1, inv_kb1_));
    s_.max_abs_z1 = std::max(s_.max_abs_z1, std::abs(z1));
    s_.max_abs_z1dot = std::max(s_.max_abs_z1dot, std::abs(z1dot));
    s_.max_abs_x1 = std::max(s_.max_abs_x1, std::abs(x1));
    s_.max_abs_x2 = std::max(s_.max_abs_x2, std::abs(x2));
    if (!(std::abs(x1) < ks1_) || !(std::abs(x2) < ks2_)) ++s_.constraint_violations;
    if (!(std::abs(z1) < kb1_) || !(std::abs(z2) < kb2_)) ++s_.barrier_breaches;
    s_.max_abs_u = std::max(s_.max_abs_u, std::abs(u));
    if (clamped) ++s_.clamped;
    if (n_ > 0) s_.tv_u += std::abs(u - u_prev_);
    u_prev_ = u;
    ++n_;
    cef_.observe(std::isfinite(z1) ? z1 : 0.0, std::isfinite(z2) ? z2 : 0.0);
  }

  // Closes the trial and starts the next one.
  TrialStats finish() noexcept {
    s_.n = static_cast<std::int32_t>(n_);
    s_.e_t = cef_.end_trial().E_T;
    TrialStats out = s_;
    s_ = TrialStats{};
    n_ = 0;
    return out;
  }

 private:
  double ks1_, ks2_, kb1_, kb2_, kappa1_;
  double inv_kb1_;  // 1/kb1 [1/m]; NaN for kb1 ≤ 0, so σ's factor is 0 there as sigma_factor's
  core::CefMonitor cef_;
  TrialStats s_{};
  std::size_t n_ = 0;
  double u_prev_ = 0.0;
};

}  // namespace pmilc::daemon
