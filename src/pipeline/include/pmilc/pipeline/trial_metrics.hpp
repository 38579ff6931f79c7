// The per-trial metrics, accumulated once (issue 16): the daemon's trial summary (table, LCM
// PMILC_TRIAL), the study's JSON/table and pmilc-replay's what-if tables all come from this one
// accumulator. Plain arithmetic per tick, no allocation (it runs in the RT thread); the result is
// trivially copyable (it crosses the daemon's SPSC ring by value).
//
// Measured on the state the caller passes: the daemon the state the law saw (estimated, or the
// true one with "plant-state"), the study the TRUE plant state. The errors are recomputed here from
// that state (II.B, squared σ form) rather than read from the law's TickOutput: the comparison laws
// (PD-ILC, inverse ILC, NOILC) leave z at 0, the study measures the plant and not the law's input,
// and the product law compares with x_r[k − d]. One formula for every law keeps the tables comparable.
// NaN: a non-finite state or error counts as a violation / breach (!(|x| < ks)), a non-finite u
// does not enter the total variation, and the CEF sees 0 for a non-finite error.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/cef.hpp"
#include "pmilc/core/reference.hpp"

namespace pmilc::pipeline {

struct MetricGains {
  double ks1_m = 0.05, ks2_mps = 0.18;     // state constraints (9)
  double kb1_m = 0.01, kb2_mps = 0.024;    // barriers (14) ([controller.barrier])
  double kappa1 = 3.0;                     // σ gain of II.B [1/s]
  double p = 1.0, q = 1.0;                 // CEF gains of (22) (1 where the law has none)
  double valve_min_Pa = 0.0, valve_max_Pa = 6e5;  // commands outside are "saturated"
};

struct TrialMetrics {
  std::int32_t n = 0;                      // ticks in the trial
  double max_abs_z1 = 0.0;                 // [m]   z1 = x1 − x_r1
  double max_abs_z1dot = 0.0;              // [m/s] ż1 = x2 − x_r2
  double max_abs_z2 = 0.0;                 // [m/s] z2 = x2 − σ, σ of II.B
  double max_abs_x1 = 0.0;                 // [m]
  double max_abs_x2 = 0.0;                 // [m/s]
  std::int64_t constraint_violations = 0;  // ticks with |x1| ≥ ks1 or |x2| ≥ ks2 (9)
  std::int64_t barrier_breaches = 0;       // ticks with |z1| ≥ kb1 or |z2| ≥ kb2 (14)
  double max_abs_u = 0.0;                  // commanded |u| [Pa]
  double max_abs_u_applied = 0.0;          // |P_applied − P0| [Pa] (0 where the caller does not know it)
  std::int64_t saturated = 0;              // ticks with P0 + u outside the valve range
  std::int64_t clamped = 0;                // ticks whose command the supervisor clamped
  double tv_u = 0.0;                       // Σ|u_k − u_{k−1}| over the trial [Pa]
  double rms_z1 = 0.0;                     // [m]
  double E_T = 0.0;                        // E_i(T), V¹ part of (22)/(23)
  bool has_dE = false;
  double dE = 0.0;                         // ΔE_i(T) (34)
  bool non_finite = false;                 // a NaN/inf reached the command or the state
};
static_assert(std::is_trivially_copyable_v<TrialMetrics>);

// One tick as the metrics see it.
struct MetricsTick {
  double x1 = 0.0, x2 = 0.0;  // the measured state [m, m/s]
  core::RefSample ref;        // x_r at k
  double u_Pa = 0.0;          // the law's u = P_cmd − P0
  double P_cmd_Pa = 0.0;      // P0 + u as commanded (before any clamping)
  double u_applied_Pa = 0.0;  // what the valve applied − P0 (0: unknown)
  bool clamped = false;       // the supervisor clamped the command
};

// The errors of II.B on a measured state (the squared σ form the laws use): z1, ż1, σ, z2.
struct BarrierErrors {
  double z1 = 0.0, z1dot = 0.0, sigma = 0.0, z2 = 0.0;
};
[[nodiscard]] inline BarrierErrors barrier_errors(double x1, double x2, const core::RefSample& r, double kappa1,
                                                  double inv_kb1) noexcept {
  BarrierErrors e;
  e.z1 = x1 - r.x1;
  e.z1dot = x2 - r.x2;
  e.sigma = r.x2 - kappa1 * e.z1 * core::sigma_cos2(e.z1, inv_kb1);
  e.z2 = x2 - e.sigma;
  return e;
}

class TrialAccumulator {
 public:
  [[nodiscard]] BarrierErrors errors(double x1, double x2, const core::RefSample& r) const noexcept {
    return barrier_errors(x1, x2, r, g_.kappa1, inv_kb1_);
  }
  explicit TrialAccumulator(const MetricGains& g) noexcept
      : g_(g), inv_kb1_(g.kb1_m > 0.0 ? 1.0 / g.kb1_m : std::numeric_limits<double>::quiet_NaN()),
        cef_(g.kb1_m, g.kb2_mps, g.p, g.q) {}

  // fresh = false: no fresh sample behind this state (older than the stale window, e.g. after a SIGSTOP):
  // it is no measurement, so it counts in no maximum, constraint violation or barrier breach (issue 19 item 10).
  void tick(const MetricsTick& t, bool fresh = true) noexcept {
    const BarrierErrors e = barrier_errors(t.x1, t.x2, t.ref, g_.kappa1, inv_kb1_);
    const double z1 = e.z1, z1dot = e.z1dot, z2 = e.z2;
    if (!std::isfinite(t.x1) || !std::isfinite(t.x2) || !std::isfinite(t.P_cmd_Pa)) m_.non_finite = true;
    if (fresh) {
      m_.max_abs_z1 = std::max(m_.max_abs_z1, std::abs(z1));
      m_.max_abs_z1dot = std::max(m_.max_abs_z1dot, std::abs(z1dot));
      m_.max_abs_z2 = std::max(m_.max_abs_z2, std::abs(z2));
      m_.max_abs_x1 = std::max(m_.max_abs_x1, std::abs(t.x1));
      m_.max_abs_x2 = std::max(m_.max_abs_x2, std::abs(t.x2));
      if (!(std::abs(t.x1) < g_.ks1_m) || !(std::abs(t.x2) < g_.ks2_mps)) ++m_.constraint_violations;
      if (!(std::abs(z1) < g_.kb1_m) || !(std::abs(z2) < g_.kb2_mps)) ++m_.barrier_breaches;
    }
    m_.max_abs_u = std::max(m_.max_abs_u, std::abs(t.u_Pa));
    m_.max_abs_u_applied = std::max(m_.max_abs_u_applied, std::abs(t.u_applied_Pa));
    if (t.P_cmd_Pa < g_.valve_min_Pa || t.P_cmd_Pa > g_.valve_max_Pa) ++m_.saturated;
    if (t.clamped) ++m_.clamped;
    if (m_.n > 0) m_.tv_u += std::abs(t.u_Pa - u_prev_);
    u_prev_ = std::isfinite(t.u_Pa) ? t.u_Pa : 0.0;
    sum_z1_sq_ += z1 * z1;
    ++m_.n;
    cef_.observe(std::isfinite(z1) ? z1 : 0.0, std::isfinite(z2) ? z2 : 0.0);
  }

  // Closes the trial (the CEF carries E_{i−1}(T) on for ΔE) and starts the next one.
  TrialMetrics finish() noexcept {
    m_.rms_z1 = m_.n > 0 ? std::sqrt(sum_z1_sq_ / static_cast<double>(m_.n)) : 0.0;
    const core::CefTrialSummary c = cef_.end_trial();
    m_.E_T = c.E_T;
    m_.has_dE = c.has_delta;
    m_.dE = c.delta_E;
    const TrialMetrics out = m_;
    m_ = TrialMetrics{};
    sum_z1_sq_ = 0.0;
    u_prev_ = 0.0;
    return out;
  }

 private:
  MetricGains g_;
  double inv_kb1_;  // 1/kb1 [1/m]; NaN for kb1 ≤ 0, so σ's factor is 0 there as sigma_factor's
  core::CefMonitor cef_;
  TrialMetrics m_{};
  double sum_z1_sq_ = 0.0;
  double u_prev_ = 0.0;
};

}  // namespace pmilc::pipeline
