// Composite energy function monitor, (22)–(25):
//   E_i(t) = V¹ + V² + V³                                                (22)
//   V¹ = kb1²/π tan(π z1²/(2kb1²)) + kb2²/π tan(π z2²/(2kb2²))           (23)
//   V² = 1/(2p) ∫₀ᵗ g_r (u_ilc − u_r)² dτ                                 (24)
//   V³ = 1/(2q) ∫₀ᵗ (θ − θ̂)ᵀ(θ − θ̂) dτ                                   (25)
// V¹ needs only measured signals (every tick, on the rig). V², V³ need the true
// θ, g_r and the desired input u_r of (6), known only in simulation; they are
// accumulated by the rectangle rule at the tick period. At the trial end the monitor
// reports E_i(T) and ΔE_i(T) = E_i(T) − E_{i−1}(T) of (34); Theorem 1 says ΔE ≤ 0.
// No allocation; all per-tick functions are noexcept.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "pmilc/core/barrier.hpp"

namespace pmilc::core {

struct CefTrialSummary {
  double E_T = 0.0;         // E_i(T) (V¹ only if the full terms were never supplied)
  double delta_E = 0.0;     // ΔE_i(T); 0 when there is no previous trial
  bool has_delta = false;   // false for the first trial (and after reset())
  bool full = false;        // V² and V³ were accumulated on every tick of the trial
  bool breached = false;    // a barrier argument reached its bound in the trial (V¹ saturated)
};

class CefMonitor {
 public:
  CefMonitor() = default;
  // kb [m], [m/s]; p, q the learning gains of (16b)/(16c) (> 0, validated).
  CefMonitor(double kb1, double kb2, double p, double q) noexcept
      : kb1_(kb1), kb2_(kb2), p_(p), q_(q), kb1_limit_(valid_kb(kb1)), kb2_limit_(valid_kb(kb2)) {}

  // (23) from measured signals. Returns V¹.
  double tick(double z1, double z2) noexcept {
    observe(z1, z2);
    return V1();
  }
  // tick() without evaluating V¹ now: E_i(T) needs V¹ at the trial's last tick only, so a per-tick
  // caller that discards the value (study runner, daemon trial stats) skips the two tan calls
  // (≈ 5 % of a 20-trial rcilc study, issue 8); V1(), energy() and end_trial() evaluate it.
  void observe(double z1, double z2) noexcept {
    z1_ = z1;
    z2_ = z2;
    // |z| ≥ kb or z not finite: breached, as blf() reports it (kb validity folded in at construction).
    breached_ = breached_ || !(std::abs(z1) < kb1_limit_) || !(std::abs(z2) < kb2_limit_);
    partial_ = true;  // this tick lacked V², V³
  }

  // (23)–(25): V¹ plus one rectangle-rule step of the integrals over [t, t + dt].
  // g_r = g(x_r) [(m/s²)/Pa], u_r the desired input [Pa], θ the true parameters.
  double tick_full(double z1, double z2, double u_ilc, double u_r, double g_r, const Eigen::Vector2d& theta,
                   const Eigen::Vector2d& theta_hat, double dt_s) noexcept {
    const bool was_partial = partial_;
    observe(z1, z2);
    partial_ = was_partial;
    const double du = u_ilc - u_r;
    V2_ += dt_s * g_r * du * du / (2.0 * p_);
    V3_ += dt_s * (theta - theta_hat).squaredNorm() / (2.0 * q_);
    any_full_ = true;
    return energy();
  }

  [[nodiscard]] double V1() const noexcept { return blf(z1_, kb1_).value + blf(z2_, kb2_).value; }  // at the last tick
  [[nodiscard]] double V2() const noexcept { return V2_; }
  [[nodiscard]] double V3() const noexcept { return V3_; }
  [[nodiscard]] double energy() const noexcept { return V1() + V2_ + V3_; }  // E_i(t), (22)

  // At t = T: E_i(T), ΔE_i(T) (34); then the integrals restart for trial i+1.
  CefTrialSummary end_trial() noexcept {
    CefTrialSummary s;
    s.E_T = energy();
    s.has_delta = has_previous_;
    s.delta_E = has_previous_ ? s.E_T - previous_E_T_ : 0.0;
    s.full = any_full_ && !partial_;
    s.breached = breached_;
    previous_E_T_ = s.E_T;
    has_previous_ = true;
    V2_ = V3_ = 0.0;
    partial_ = false;
    any_full_ = false;
    breached_ = false;
    return s;
  }

  void reset() noexcept { *this = CefMonitor(kb1_, kb2_, p_, q_); }

 private:
  double kb1_ = 1.0, kb2_ = 1.0, p_ = 1.0, q_ = 1.0;
  // kb if usable by blf (finite, > 0), else 0 (every |z| breaches, as blf says).
  static double valid_kb(double kb) noexcept { return kb > 0.0 && std::isfinite(kb) ? kb : 0.0; }
  double kb1_limit_ = 1.0, kb2_limit_ = 1.0;
  double z1_ = 0.0, z2_ = 0.0;  // the errors of the last tick (V¹ is evaluated from them on demand)
  double V2_ = 0.0, V3_ = 0.0;
  double previous_E_T_ = 0.0;
  bool has_previous_ = false;
  bool partial_ = false;   // some tick of this trial had V¹ only
  bool any_full_ = false;
  bool breached_ = false;
};

}  // namespace pmilc::core
