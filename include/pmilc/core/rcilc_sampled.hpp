// "rcilc": the product's constrained learning, made safe for the 1 kHz sampled loop.
// Same structure as the paper's (16): u = u_ilc + u_r, a learned feed-forward plus a
// robust barrier feedback, with the BLF errors of II.B. What differs, and why
// (derivations and measurements in docs/control.md):
//  - u_r's effective gain is barrier-shaped but never above η·kv*_k, the sampled-loop
//    limit of gain_limit.hpp on the local branch of (44) at phase k (η < 1 is the gain
//    margin): near the barrier the paper's p·cos⁻² outgrows kv* and the loop diverges.
//  - gains are scheduled with the local input gain c_k along the reference (the low-K
//    branch has c ≈ 9× larger), not with the global g_min of Property 1 (which fails).
//  - the sign functions of (16a) are a boundary layer sat(z2/w) whose slope counts in the cap.
//  - learning uses the previous trial's POSITION error only (a velocity estimate is
//    biased where the plant leaves the estimator's model, which would leave a repeating
//    error), through the local model inverse (1) with the valve lag and a zero-phase
//    Gaussian Q-filter, computed row by row (O(filter length) per tick, contiguous and
//    vectorised: see inverse_of_error), plus a lead. The step divides by the local c_k of the
//    branch (not one c_max: 9× too slow on the high-K branch), and learning is off near the two
//    spring-branch switches of the exact input, where the plant's response to P flips sign.
//  - proj (18) is the valve range; the learned input starts from the model inverse.
//  - the measurement delay is compensated by comparing y[k] with x_r[k − d].
// Dropped: θ̂ adaptation (16c) and the α|u_ilc|, |θ̂ᵀz̄|, |ẋr2 − σ̇| sign terms (they
// reached ~1e5 Pa, switching every tick, at 1 kHz); β‖z̄‖·sat(z2/w) is kept (β ≥ 0).
// This file is the law alone: settings + schedule (rcilc_schedule.hpp) + kernels
// (gaussian_kernels.hpp, q_filter_rows.hpp) + learning memory + step().
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "pmilc/core/barrier.hpp"
#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/gaussian_kernels.hpp"
#include "pmilc/core/q_filter_rows.hpp"
#include "pmilc/core/rcilc_schedule.hpp"

namespace pmilc::core {

struct SampledRcilcOutput {
  double u = 0.0, u_ilc = 0.0, u_r = 0.0;  // [Pa]
  double z1 = 0.0, z2 = 0.0, z1dot = 0.0, sigma = 0.0;
  double margin1 = 1.0, margin2 = 1.0;
  double kv_eff = 0.0;      // effective velocity gain of u_r this tick [Pa/(m/s)]
  double kv_limit = 0.0;    // kv*_k, the sampled-loop stability limit at this phase [Pa/(m/s)]
  double gain_ratio = 0.0;  // kv_eff / kv*_k (≤ η by construction)
  bool capped = false;      // the barrier gain hit η·kv*_k
  bool breached1 = false, breached2 = false;
  bool input_nonfinite = false;
};

class SampledRcilc final : public Controller {
 public:
  static constexpr std::size_t kChannelUilc = 0;
  static constexpr std::size_t kChannelZ1 = 1;  // position error at true-time index (k − d)
  static constexpr std::array<std::string_view, 2> kChannelNames{"u_ilc", "z1_position"};

  // model: the controller's physical model (1)/(44); ref: one trial at dt; timing/estimator:
  // the loop the gain limit is computed for. Throws std::invalid_argument (one line) on bad settings.
  SampledRcilc(const SampledRcilcSettings& s, const PhysicalParams& model, const ReferenceTrajectory& ref,
               const LoopTiming& timing, const LoopEstimator& estimator)
      : s_(s), ref_(ref), q_(checked_settings(s, timing).q_sigma_s, timing.dt_s), memory_(ref.size(), kChannelNames.size()) {
    const std::size_t N = ref.size();
    if (q_.half_width * 2 + 1 > static_cast<int>(N)) throw std::invalid_argument("rcilc: Q-filter longer than the trial");
    inverse_ = InverseKernels(q_, s.model_valve_lag_s);
    const int M = s.q_grid_ticks > 0 ? s.q_grid_ticks : QFilterRows::grid_step_for(s.q_sigma_s / timing.dt_s);
    if (M > 1) rows_.emplace(QFilterRows::from_gaussian(q_, s.model_valve_lag_s, N, s.lead_ticks, M));
    delay_ = static_cast<std::size_t>(s.measurement_delay_ticks) % N;
    const InverseTrace tr = invert_along_reference(model, s.P0_Pa, ref);
    sc_ = make_schedule(s, model, tr, timing, estimator);
    inv_kb1_ = 1.0 / s.kb1;
    inv_kb2_ = 1.0 / s.kb2;
    inv_w_ = 1.0 / s.boundary_layer_mps;
    u_lo_ = s.valve_min_Pa - s.P0_Pa;
    u_hi_ = s.valve_max_Pa - s.P0_Pa;
    if (s.warm_start) warm_start(tr, timing.dt_s);
  }

  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::rcilc_sampled; }

  void step(const TickInput& in, TickOutput& out) noexcept override {
    const std::size_t N = ref_.size();
    const std::size_t k = in.k < N ? in.k : N - 1;
    const std::size_t kd = k >= delay_ ? k - delay_ : k + N - delay_;  // the phase the measurement describes
    SampledRcilcOutput o;
    const double u_prev = memory_.previous(k, kChannelUilc);
    // Learned part: row k of u_ilc,i = proj(u_ilc,i−1 − γ·Q·Ĝ⁻¹ e_{i−1}), evaluated at k + lead.
    o.u_ilc = std::clamp(u_prev - sc_.gamma[k] * learning_row(k), u_lo_, u_hi_);
    if (sc_.side) {  // keep P0 + u_ilc on the warm start's side of P_th (no rounding when it already is)
      const double P = s_.P0_Pa + o.u_ilc, Pc = sc_.side->clamp(k, P);
      if (Pc != P) o.u_ilc = Pc - s_.P0_Pa;
    }
    o.kv_limit = sc_.kv_limit[k];
    const RefSample& r = ref_[kd];
    if (!std::isfinite(in.x.x1) || !std::isfinite(in.x.x2) || !std::isfinite(u_prev)) {
      o.u_ilc = std::isfinite(u_prev) ? std::clamp(u_prev, u_lo_, u_hi_) : 0.0;  // feed-forward only, no learning
      o.u = o.u_ilc;
      o.margin1 = o.margin2 = -1.0;
      o.breached1 = o.breached2 = o.input_nonfinite = true;
      memory_.current(kd, kChannelZ1) = 0.0;
    } else {
      o.z1 = in.x.x1 - r.x1;
      o.z1dot = in.x.x2 - r.x2;
      // σ's factor cos²(φ1) (II.B, squared form) and the barrier cos⁻²(φ1) share φ1 = π z1²/(2kb1²): one cos
      // per barrier, inline (barrier_cos.hpp: ≤ 4e-16 relative, also next to the barrier, where std::cos of
      // the rounded φ was off by up to 3.5e-11), and r = z/kb by the reciprocal: the same values as
      // sigma_factor(), barrier_sec2() and barrier_margin() up to rounding (x, ref finite here, so z is).
      const double r1 = o.z1 * inv_kb1_;
      const bool inside1 = std::abs(r1) < 1.0;
      const double co1 = inside1 ? barrier_cos(r1 * r1) : 0.0;
      const double sigma_c = co1 * co1;  // 0 at/beyond the barrier, as sigma_factor
      o.sigma = r.x2 - s_.kappa1 * o.z1 * sigma_c;  // II.B
      o.z2 = in.x.x2 - o.sigma;
      const double r2 = o.z2 * inv_kb2_;
      const bool inside2 = std::abs(r2) < 1.0;
      const double co2 = inside2 ? barrier_cos(r2 * r2) : 0.0;
      o.breached1 = !inside1;
      o.breached2 = !inside2;
      o.margin1 = 1.0 - std::abs(r1);
      o.margin2 = 1.0 - std::abs(r2);
      // (16a) sampled: barrier-shaped gain κ2·cos⁻²(z1)·cos⁻²(z2)/c_k, plus the boundary-layer term's
      // slope β‖z̄‖/(c_k·w); the sum is capped at η·kv*_k (both scaled alike). Each cos⁻² saturates at
      // kBarrierSaturation as barrier_sec2 (breached or within ~1e-15 of the barrier); otherwise one
      // division for both.
      const double s2 = co2 * co2;
      const double sec12 = sigma_c >= 1e-15 && s2 >= 1e-15
                               ? 1.0 / (sigma_c * s2)
                               : (inside1 ? detail::cap(1.0 / sigma_c) : kBarrierSaturation) *
                                     (inside2 ? detail::cap(1.0 / s2) : kBarrierSaturation);
      const double ck = sc_.c[kd];
      const double kv_lin = sc_.kv_nominal[kd] * sec12;  // κ2/c_k precomputed
      const double rho = s_.beta > 0.0 ? s_.beta * std::hypot(o.z1, o.z1dot) / ck : 0.0;  // [Pa] (hypot is slow: skip at β = 0)
      const double kv_sat = rho * inv_w_;
      const double kv_cap = s_.gain_margin * o.kv_limit;
      const double total = kv_lin + kv_sat;
      o.capped = total > kv_cap;
      o.kv_eff = o.capped ? kv_cap : total;
      o.gain_ratio = o.kv_eff * sc_.inv_kv_limit[k];
      if (rho > 0.0) {  // both terms scaled alike by kv_eff/total
        const double scale = o.capped ? kv_cap / total : 1.0;
        const double sat = std::clamp(o.z2 * inv_w_, -1.0, 1.0);
        o.u_r = -scale * (kv_lin * (o.z2 + s_.position_ratio * o.z1) + rho * sat);
      } else {  // β = 0 (or z̄ = 0): scale·kv_lin = kv_eff, no division on the path to u
        o.u_r = -o.kv_eff * (o.z2 + s_.position_ratio * o.z1);
      }
      o.u = std::clamp(o.u_ilc + o.u_r, u_lo_, u_hi_);
      if (sc_.side && sc_.side->hold(k)) o.u = sc_.side->clamp(k, s_.P0_Pa + o.u) - s_.P0_Pa;  // after a crossing
      memory_.current(kd, kChannelZ1) = o.z1;
    }
    memory_.current(k, kChannelUilc) = o.u_ilc;
    last_ = o;
    out = TickOutput{};
    out.u = o.u;
    out.u_ilc = o.u_ilc;
    out.u_robust = o.u - o.u_ilc;
    out.z1 = o.z1;
    out.z2 = o.z2;
    out.z1dot = o.z1dot;
    out.sigma = o.sigma;
    out.barrier_margin1 = o.margin1;
    out.barrier_margin2 = o.margin2;
    out.barrier_breached = o.breached1 || o.breached2;
  }

  void end_trial() noexcept override {
    memory_.swap_trials();
    if (rows_) rows_->invalidate();  // its grid values are of the column just retired
  }
  [[nodiscard]] LearningMemory& memory() noexcept override { return memory_; }
  [[nodiscard]] const LearningMemory& memory() const noexcept override { return memory_; }
  [[nodiscard]] std::size_t channel_count() const noexcept override { return kChannelNames.size(); }
  [[nodiscard]] std::string_view channel_name(std::size_t ch) const noexcept override {
    return ch < kChannelNames.size() ? kChannelNames[ch] : std::string_view{};
  }

  // θ̂ swap at a trial boundary (src/theta, issue 14): take every model-derived part of `built` — a law
  // of the same trial, Q-filter and sensor delay built off the RT thread from the θ̂-scaled model — and
  // give it ours (its owner destroys them off the RT thread). The learned memory stays: u_ilc is stored
  // as P − P0, not relative to the warm start, so the applied feed-forward is continuous across the swap.
  // O(1): moves of vectors and a settings copy, no allocation.
  void exchange_model(SampledRcilc& built) noexcept {
    std::swap(s_, built.s_);
    std::swap(sc_, built.sc_);
    std::swap(inverse_, built.inverse_);
    std::swap(rows_, built.rows_);
    if (rows_) rows_->invalidate();
  }

  // θ̂ (src/theta): no learning (γ_k = 0) wherever the reference law does not learn, off the RT thread on
  // a law built from a θ̂-scaled model. That law's switch guard comes from its model's exact input, whose
  // switch phases move with θ̂, while the adopted feed-forward still crosses P_th where the configured
  // model's does (learning is off there, so it never moved): the configured law's guard must stay
  // (measured on the B −20 % edge of rig-realistic: without it, 227 barrier breaches from trial 10 on).
  // For the same reason the branch side clamp (switch_side_margin_Pa ≥ 0) is the reference's: the sides
  // of P_th the adopted feed-forward keeps are where the configured warm start crosses (measured with
  // the gated option, rig-realistic edges: the θ̂ model's own sides gave K− 1 239 and B+ 844 breaches).
  // Allocates (a copy of the clamp): off the RT thread only, like the build it completes.
  void keep_switch_guard_of(const SampledRcilc& reference) {
    const std::size_t n = std::min(sc_.gamma.size(), reference.sc_.gamma.size());
    for (std::size_t k = 0; k < n; ++k)
      if (reference.sc_.gamma[k] == 0.0) sc_.gamma[k] = 0.0;
    if (sc_.side && reference.sc_.side) sc_.side = reference.sc_.side;
  }

  [[nodiscard]] const SampledRcilcOutput& last_output() const noexcept { return last_; }
  [[nodiscard]] const SampledRcilcSettings& settings() const noexcept { return s_; }
  [[nodiscard]] double gain_limit(std::size_t k) const noexcept { return sc_.kv_limit[k % sc_.kv_limit.size()]; }
  [[nodiscard]] double input_gain(std::size_t k) const noexcept { return sc_.c[k % sc_.c.size()]; }
  // K̄_k of the local model (1) at phase k [1/s²] (the position term of the learning inverse).
  [[nodiscard]] double local_stiffness(std::size_t k) const noexcept { return sc_.Kbar[k % sc_.Kbar.size()]; }
  // c̃_k the learning inverse divides by, and γ_k = γ·(switch guard weight) at phase k.
  [[nodiscard]] double learning_input_gain(std::size_t k) const noexcept { return sc_.c_learn[k % sc_.c_learn.size()]; }
  [[nodiscard]] double learning_gain(std::size_t k) const noexcept { return sc_.gamma[k % sc_.gamma.size()]; }
  // γ*_k: the frozen-phase learning limit at phase k (γ_k ≤ gain_margin·γ*_k).
  [[nodiscard]] double learning_gain_limit(std::size_t k) const noexcept { return sc_.learning_limit[k % sc_.learning_limit.size()]; }
  [[nodiscard]] const GaussianKernels& q_filter() const noexcept { return q_; }
  // The side clamp of switch_side_margin_Pa ≥ 0 (branch_side.hpp), or null.
  [[nodiscard]] const BranchSideClamp* side_clamp() const noexcept { return sc_.side ? &*sc_.side : nullptr; }
  // M of the learning row's grid (1: every row exact).
  [[nodiscard]] int q_grid_ticks() const noexcept { return rows_ ? rows_->grid_step() : 1; }

  // (Q·Ĝ_k⁻¹ e_{i−1})[k + lead] [Pa]: the local inverse of (1) with the valve lag,
  // (1 + τ̂ d/dt)(ë + B̄ ė + K̄ e)/c, on the Q-filtered previous-trial error (periodic wrap).
  // Expanded: [K̄·(Q⋆e + τ̂ Q⋆ė) + B̄·(Q⋆ė + τ̂ Q⋆ë) + (Q⋆ë + τ̂ Q⋆e⃛)]/c. τ̂ is fixed, so the three
  // bracketed kernels are combined once at construction (InverseKernels); only K̄_k, B̄_k, c vary
  // per phase, outside the sums. Each tick: 3 dot products over the window e[kc−W … kc+W], read
  // straight from the previous trial's z1 column (contiguous in the column-major buffer), split
  // at the trial end into at most two contiguous runs (no per-tap index wrapping).
  // Same value as the tap-by-tap sum up to reassociation (test_rcilc_sampled: FastPathEqualsPlainRows).
  [[nodiscard]] double inverse_of_error(std::size_t k) const noexcept {
    const auto N = static_cast<std::ptrdiff_t>(ref_.size());
    const std::ptrdiff_t W = q_.half_width;
    const std::ptrdiff_t kc = static_cast<std::ptrdiff_t>(k) + s_.lead_ticks;
    const std::size_t km = static_cast<std::size_t>(((kc % N) + N) % N);
    const std::ptrdiff_t start = (((kc - W) % N) + N) % N;  // e index of window tap 0
    const double* e = memory_.previous_trial().col(static_cast<Eigen::Index>(kChannelZ1)).data();
    const InverseKernels::Sums q = inverse_.window_sums(e, start, N);  // L = 2W + 1 ≤ N: checked at construction
    return (sc_.Kbar[km] * q.a + sc_.Bbar[km] * q.b + q.g) / sc_.c_learn[km];
  }

 private:
  // The row step() uses: inverse_of_error(k) itself (M = 1) or its grid-interpolated twin. The
  // grid forgets its values when k goes back (a new trial) and at end_trial(); a restore of
  // previous_trial_mutable() happens before a trial's first tick (resume, replay), never mid-trial.
  [[nodiscard]] double learning_row(std::size_t k) noexcept {
    if (!rows_) return inverse_of_error(k);
    const auto N = static_cast<std::ptrdiff_t>(ref_.size());
    const std::ptrdiff_t kc = static_cast<std::ptrdiff_t>(k) + s_.lead_ticks;
    const auto km = static_cast<std::size_t>(kc >= 0 && kc < N ? kc : ((kc % N) + N) % N);  // no division at lead 0
    const double* e = memory_.previous_trial().col(static_cast<Eigen::Index>(kChannelZ1)).data();
    return rows_->evaluate(k, e, sc_.Kbar[km], sc_.Bbar[km], sc_.inv_c_learn[km]);
  }

  // Warm start: u_ilc,0 = P_k + τ̂·dP/dt − P0 (central difference, periodic), in the valve range.
  void warm_start(const InverseTrace& tr, double dt_s) {
    const std::size_t N = ref_.size();
    Eigen::MatrixXd& prev = memory_.previous_trial_mutable();
    const std::vector<double> P_ff = warm_start_pressure(tr, s_.model_valve_lag_s, dt_s);
    for (std::size_t k = 0; k < N; ++k)
      prev(static_cast<Eigen::Index>(k), kChannelUilc) = std::clamp(P_ff[k] - s_.P0_Pa, u_lo_, u_hi_);
  }

  SampledRcilcSettings s_;
  ReferenceTrajectory ref_;
  GaussianKernels q_;
  LearningMemory memory_;
  SampledRcilcSchedule sc_;           // per-phase gains and limits (rcilc_schedule.hpp)
  InverseKernels inverse_;            // combined, reversed Q-filter kernels (see inverse_of_error)
  std::optional<QFilterRows> rows_;   // the grid evaluator (absent when M = 1)
  double inv_kb1_ = 0.0, inv_kb2_ = 0.0, inv_w_ = 0.0;  // 1/kb1 [1/m], 1/kb2, 1/w [s/m]
  std::size_t delay_ = 0;             // d mod N [ticks]
  double u_lo_ = 0.0, u_hi_ = 0.0;
  SampledRcilcOutput last_;
};

}  // namespace pmilc::core
