// Robust constrained ILC (RCILC), paper (16)–(19), as a pure step function plus
// the Controller that holds its learning memory. Decisions on the paper's
// ambiguities are in docs/paper-notes.md; each has an option here.
//
// Errors (II.B, III.A):
//   z1 = x1 − x_r1,  ż1 = x2 − x_r2 (from the measured state),  z̄ = [z1, ż1]ᵀ
//   σ  = x_r2 − κ1 z1 c1(z1),  z2 = x2 − σ
//   c1 = cos²(π z1²/(2kb1²))   (default; the form (17) and the proof (27) use)
//      or cos²(π z1/(2kb1))    (II.B's text; SigmaForm::linear)
// Law, with s = sgn(z2) (or sat(z2/w)), C2 = cos⁻²(π z2²/(2kb2²)), C1 = cos⁻²(π z1²/(2kb1²)):
//   u_ilc = proj(u_ilc_prev) − p·C2·z2                                    (16b)
//   θ̂     = proj(θ̂_prev) + q·C2·z2·z̄                                    (16c)
//   u_r   = −(1/g_min)[(α|u_ilc| + β)‖z̄‖ s + |θ̂ᵀz̄| s + |ẋ_r2 − σ̇| s
//                      + κ2 z2 + |z1| s cos²(π z2²/(2kb2²)) C1]           (16a)
//   u     = u_ilc + u_r                                                   (16)
// (16a)'s z1·sgn(z1 z2) equals |z1|·sgn(z2) for every z1, so one sign function of z2 covers all terms.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <string_view>

#include "pmilc/core/barrier.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/proj.hpp"
#include "pmilc/core/reference.hpp"

namespace pmilc::core {

struct RcilcGains {
  double kb1 = 0.01;      // barrier on z1 [m], (14)
  double kb2 = 0.024;     // barrier on z2 [m/s], (14)
  double kappa1 = 3.0;    // σ gain [1/s], II.B
  double kappa2 = 10.0;   // robust z2 gain [(m/s²)/(m/s)], (16a)
  double p = 1e6;         // u_ilc learning gain [Pa/(m/s)], (16b)
  double q = 5e4;         // θ̂ learning gain [θ units/(m²/s)], (16c)
  double g_min = 5.87e-4; // lower bound of g(x) [(m/s²)/Pa], Property 1
  double alpha = 3.9e-4;  // LLC bound of g (7) [(m/s²)/(Pa·m)]
  double beta = 2.02;     // LLC bound of d (8) [1/s²]
  double u_ilc_bound = 4.2e5;  // ū_ilc of (18) [Pa]
  Eigen::Vector2d theta_bound{2000.0, 1200.0};  // θ̄ of (19) [1/s², 1/s]
};

enum class SigmaForm { squared, linear };   // c1 = cos²(π z1²/(2kb1²)) | cos²(π z1/(2kb1))
enum class SignFunction { exact, boundary_layer };

struct RcilcOptions {
  SigmaForm sigma_form = SigmaForm::squared;
  SignFunction sign = SignFunction::exact;
  double sign_width_z2 = 1e-3;  // boundary-layer half-width on z2 [m/s] (SignFunction::boundary_layer)
  // Cap on the effective barrier feedback gains (off in the paper variant):
  bool cap_gains = false;
  double max_ilc_gain = 7e6;      // cap on p·cos⁻²(π z2²/(2kb2²)) in (16b) [Pa/(m/s)]
  double max_robust_gain = 7e6;   // cap on κ2/g_min in (16a) [Pa/(m/s)]
  // cap on q·cos⁻²(π z2²/(2kb2²)) in (16c): uncapped, one tick near/after a breach makes the
  // current trial's θ̂ (projected only next trial) explode and |θ̂ᵀz̄|/g_min with it.
  double max_theta_gain = 3.5e5;

  [[nodiscard]] bool is_paper_variant() const noexcept {
    return sigma_form == SigmaForm::squared && sign == SignFunction::exact && !cap_gains;
  }
};

struct RcilcStepInput {
  double x1 = 0.0;       // measured x1 = x_s − x0 [m]
  double x2 = 0.0;       // measured x2 [m/s]
  RefSample ref;         // x_r1 [m], x_r2 [m/s], ẋ_r2 [m/s²]
  double u_ilc_prev = 0.0;                            // u_ilc_{i−1} at this phase [Pa]
  Eigen::Vector2d theta_hat_prev = Eigen::Vector2d::Zero();  // θ̂_{i−1} at this phase
};

struct RcilcOutput {
  double u = 0.0;          // (16) [Pa]
  double u_ilc = 0.0;      // (16b) [Pa]
  double u_r = 0.0;        // (16a) [Pa]
  Eigen::Vector2d theta_hat = Eigen::Vector2d::Zero();  // (16c)
  double z1 = 0.0;         // [m]
  double z2 = 0.0;         // [m/s]
  double z1dot = 0.0;      // [m/s]
  double sigma = 0.0;      // [m/s]
  double sigma_dot = 0.0;  // [m/s²], exact derivative of the chosen σ (see (17) note)
  double margin1 = 1.0;    // 1 − |z1|/kb1
  double margin2 = 1.0;    // 1 − |z2|/kb2
  double ilc_gain = 0.0;   // effective p·cos⁻²(·) applied [Pa/(m/s)]
  bool breached1 = false;  // |z1| ≥ kb1 (barrier factors saturated)
  bool breached2 = false;  // |z2| ≥ kb2
  bool gain_capped = false;     // a cap of RcilcOptions was active this step
  bool input_nonfinite = false; // a state/reference/memory input was NaN/inf: feed-forward only, no learning
};

namespace detail {
[[nodiscard]] inline double sgn(double v) noexcept { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
}  // namespace detail

// c1(z1) of σ and its derivative dc1/dz1 (so σ̇ is the exact time derivative of σ).
struct SigmaFactor {
  double c = 0.0;
  double dc_dz = 0.0;
  bool breached = false;
};
[[nodiscard]] inline SigmaFactor sigma_factor(double z1, double kb1, SigmaForm form) noexcept {
  if (!std::isfinite(z1) || !(kb1 > 0.0) || !(std::abs(z1) < kb1)) return {0.0, 0.0, true};
  constexpr double pi = std::numbers::pi;
  if (form == SigmaForm::squared) {
    // d/dz cos²(π z²/(2kb²)) = −(π z/kb²)·sin(π z²/kb²)
    const double phi = 0.5 * pi * z1 * z1 / (kb1 * kb1);
    const double co = std::cos(phi);
    return {co * co, -(pi * z1 / (kb1 * kb1)) * std::sin(2.0 * phi), false};
  }
  // d/dz cos²(π z/(2kb)) = −(π/(2kb))·sin(π z/kb)
  const double phi = 0.5 * pi * z1 / kb1;
  const double co = std::cos(phi);
  return {co * co, -(pi / (2.0 * kb1)) * std::sin(2.0 * phi), false};
}

// One RCILC step at one phase of trial i. Pure: no state, same inputs → bit-identical outputs.
[[nodiscard]] inline RcilcOutput rcilc_step(const RcilcGains& g, const RcilcOptions& opt,
                                            const RcilcStepInput& in) noexcept {
  RcilcOutput out;
  const double u_prev = proj(in.u_ilc_prev, g.u_ilc_bound);                  // proj of (16b), (18)
  const Eigen::Vector2d th_prev = proj<2>(in.theta_hat_prev, g.theta_bound);  // proj of (16c), (19)

  const bool finite = std::isfinite(in.x1) && std::isfinite(in.x2) && std::isfinite(in.ref.x1) &&
                      std::isfinite(in.ref.x2) && std::isfinite(in.ref.x2dot) && std::isfinite(in.u_ilc_prev) &&
                      in.theta_hat_prev.allFinite();
  if (!finite) {  // never let NaN into u or into the memory: hold the (projected) feed-forward
    out.u_ilc = u_prev;
    out.u = u_prev;
    out.theta_hat = th_prev;
    out.margin1 = out.margin2 = -1.0;
    out.breached1 = out.breached2 = true;
    out.input_nonfinite = true;
    return out;
  }

  // Errors (II.B).
  const double z1 = in.x1 - in.ref.x1;
  const double z1dot = in.x2 - in.ref.x2;
  const SigmaFactor sf = sigma_factor(z1, g.kb1, opt.sigma_form);
  const double sigma = in.ref.x2 - g.kappa1 * z1 * sf.c;
  const double z2 = in.x2 - sigma;
  // σ̇ = ẋ_r2 − κ1·(c1 + z1·dc1/dz1)·ż1 — (17) with its misprint corrected (π z1² in place of π z1).
  const double sigma_dot = in.ref.x2dot - g.kappa1 * (sf.c + z1 * sf.dc_dz) * z1dot;

  const BarrierValue sec2_z2 = barrier_sec2(z2, g.kb2);
  const BarrierValue sec2_z1 = barrier_sec2(z1, g.kb1);
  const BarrierValue cos2_z2 = barrier_cos2(z2, g.kb2);

  const double s = opt.sign == SignFunction::exact
                       ? detail::sgn(z2)
                       : std::clamp(z2 / opt.sign_width_z2, -1.0, 1.0);  // boundary layer sat(z2/w)

  // (16b): learning with the barrier-weighted gain p·cos⁻²(·), optionally capped.
  double ilc_gain = g.p * sec2_z2.value;
  double robust_gain = g.kappa2 / g.g_min;
  bool capped = false;
  if (opt.cap_gains) {
    if (ilc_gain > opt.max_ilc_gain) { ilc_gain = opt.max_ilc_gain; capped = true; }
    if (robust_gain > opt.max_robust_gain) { robust_gain = opt.max_robust_gain; capped = true; }
  }
  const double u_ilc = u_prev - ilc_gain * z2;

  // (16c): θ̂_i = proj(θ̂_{i−1}) + q z2 z̄ cos⁻²(·), with the same barrier weight (optionally capped).
  double theta_gain = g.q * sec2_z2.value;
  if (opt.cap_gains && theta_gain > opt.max_theta_gain) { theta_gain = opt.max_theta_gain; capped = true; }
  const Eigen::Vector2d zbar{z1, z1dot};
  const Eigen::Vector2d theta_hat = th_prev + (theta_gain * z2) * zbar;

  // (16a), with |θ̂ᵀ z̄|·sgn(z2) as (29) requires.
  const double zbar_norm = zbar.norm();
  const double bracket = (g.alpha * std::abs(u_ilc) + g.beta) * zbar_norm * s +
                         std::abs(theta_hat.dot(zbar)) * s + std::abs(in.ref.x2dot - sigma_dot) * s +
                         std::abs(z1) * s * cos2_z2.value * sec2_z1.value;
  const double u_r = -bracket / g.g_min - robust_gain * z2;

  out.u_ilc = u_ilc;
  out.u_r = u_r;
  out.u = u_ilc + u_r;
  out.theta_hat = theta_hat;
  out.z1 = z1;
  out.z2 = z2;
  out.z1dot = z1dot;
  out.sigma = sigma;
  out.sigma_dot = sigma_dot;
  out.margin1 = barrier_margin(z1, g.kb1);
  out.margin2 = barrier_margin(z2, g.kb2);
  out.ilc_gain = ilc_gain;
  out.breached1 = sec2_z1.breached || sf.breached;
  out.breached2 = sec2_z2.breached;
  out.gain_capped = capped;
  return out;
}

// The RCILC law behind the Controller interface. Memory channels: u_ilc, θ̂1, θ̂2 of the
// previous trial at phase k (read) and of the current trial (written). Reference-free:
// the reference sample arrives in TickInput.
class RcilcController final : public Controller {
 public:
  static constexpr std::size_t kChannelUilc = 0;
  static constexpr std::size_t kChannelTheta1 = 1;
  static constexpr std::size_t kChannelTheta2 = 2;
  static constexpr std::array<std::string_view, 3> kChannelNames{"u_ilc", "theta_hat_1", "theta_hat_2"};

  // trial_length N = T/dt. Gains/options must have passed validate_rcilc() (validation.hpp).
  RcilcController(const RcilcGains& gains, const RcilcOptions& options, std::size_t trial_length)
      : gains_(gains), options_(options), memory_(trial_length, kChannelNames.size()) {}

  // Always rcilc_paper: with options (boundary layer, caps) it is still this file's law, with this
  // file's three memory channels, never the sampled law of rcilc_sampled.hpp (issue 16).
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::rcilc_paper; }

  void step(const TickInput& in, TickOutput& out) noexcept override {
    const std::size_t k = in.k < memory_.trial_length() ? in.k : memory_.trial_length() - 1;
    RcilcStepInput si;
    si.x1 = in.x.x1;
    si.x2 = in.x.x2;
    si.ref = in.ref;
    si.u_ilc_prev = memory_.previous(k, kChannelUilc);
    si.theta_hat_prev = {memory_.previous(k, kChannelTheta1), memory_.previous(k, kChannelTheta2)};
    last_ = rcilc_step(gains_, options_, si);
    memory_.current(k, kChannelUilc) = last_.u_ilc;
    memory_.current(k, kChannelTheta1) = last_.theta_hat(0);
    memory_.current(k, kChannelTheta2) = last_.theta_hat(1);

    out.u = last_.u;
    out.u_ilc = last_.u_ilc;
    out.u_robust = last_.u_r;
    out.theta_hat = last_.theta_hat;
    out.z1 = last_.z1;
    out.z2 = last_.z2;
    out.z1dot = last_.z1dot;
    out.sigma = last_.sigma;
    out.sigma_dot = last_.sigma_dot;
    out.barrier_margin1 = last_.margin1;
    out.barrier_margin2 = last_.margin2;
    out.barrier_breached = last_.breached1 || last_.breached2;
  }

  void end_trial() noexcept override { memory_.swap_trials(); }
  [[nodiscard]] LearningMemory& memory() noexcept override { return memory_; }
  [[nodiscard]] const LearningMemory& memory() const noexcept override { return memory_; }
  [[nodiscard]] std::size_t channel_count() const noexcept override { return kChannelNames.size(); }
  [[nodiscard]] std::string_view channel_name(std::size_t ch) const noexcept override {
    return ch < kChannelNames.size() ? kChannelNames[ch] : std::string_view{};
  }

  // The full output of the last step (flags the TickOutput does not carry).
  [[nodiscard]] const RcilcOutput& last_output() const noexcept { return last_; }
  [[nodiscard]] const RcilcGains& gains() const noexcept { return gains_; }
  [[nodiscard]] const RcilcOptions& options() const noexcept { return options_; }

 private:
  RcilcGains gains_;
  RcilcOptions options_;
  LearningMemory memory_;
  RcilcOutput last_;
};

}  // namespace pmilc::core
