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
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pmilc/core/barrier.hpp"
#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/branch_side.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/gain_limit.hpp"
#include "pmilc/core/learning_limit.hpp"
#include "pmilc/core/model_inverse.hpp"
#include "pmilc/core/q_filter_rows.hpp"
#include "pmilc/core/rcilc.hpp"

namespace pmilc::core {

struct SampledRcilcSettings {
  // Barrier errors of II.B (shared with the paper's law).
  double kb1 = 0.005;          // [m]
  double kb2 = 0.03;           // [m/s]
  double kappa1 = 3.0;         // σ gain [1/s]
  // Robust feedback (16a), in acceleration units so one value fits both branches:
  double kappa2 = 8.0;         // nominal velocity loop gain c_k·kv [1/s] (kv_nom,k = κ2/c_k [Pa/(m/s)])
  double position_ratio = 0.0; // extra position feedback r [1/s]: u_r ∝ −(z2 + r·z1)
  double beta = 0.0;           // β‖z̄‖·sat(z2/w) robust term [1/s²]
  double boundary_layer_mps = 5e-3;  // w [m/s]
  double gain_margin = 0.5;    // η: kv_eff ≤ η·kv*_k in every tick
  // Learning (row by row from the previous trial's buffers).
  double learning_gain = 0.5;  // γ: u_ilc,i = u_ilc,i−1 − γ_k·(Q·Ĝ_k⁻¹ e_{i−1})[k + lead], γ_k ≤ η·γ*_k
  double q_sigma_s = 0.01;     // Gaussian zero-phase Q-filter σ [s] (support ±6σ)
  int lead_ticks = 0;          // extra learning lead [ticks]
  int measurement_delay_ticks = 0;  // d: x[k] describes the plant at k − d
  double model_valve_lag_s = 0.0;   // τ̂ the inverse and the warm start compensate [s]
  bool warm_start = true;      // u_ilc,0 = exact model inverse (+ τ̂ dP/dt) instead of 0
  double P0_Pa = 1.8e5;
  double valve_min_Pa = 0.0;   // proj bound (18) = what the valve can deliver
  double valve_max_Pa = 6e5;
  int gain_limit_stride_ticks = 10;  // kv* computed every stride ticks, min of the two neighbours used
  // Learning step per phase (docs/control.md, "Learning gain per phase"). The inverse divides by
  // c̃_k = max of the local input gain c over ±learning_gain_window_s (< 0: the whole trial, one
  // conservative c_max; 0: the local c_k). Learning is off within ±switch_guard_s of a spring-branch
  // switch of the exact input and comes back over the next switch_guard_s (raised cosine): across
  // the switch (44) is discontinuous and lowering P raises the contraction (the local gain's sign flips).
  double learning_gain_window_s = 0.0;  // [s]
  double switch_guard_s = 0.05;          // [s]
  // ≥ 0: learn next to the switches too, keeping the learned feed-forward P0 + u_ilc on the side of
  // P_th the warm start is on at each phase, by this margin [Pa] (branch_side.hpp); the guard above
  // then sits on the warm start's crossings. < 0: off (the guard on the exact input's switches).
  double switch_side_margin_Pa = -1.0;
  // The learning row is evaluated exactly on a grid every M ticks (its cost spread over the ticks
  // before it is needed) and cubic-interpolated between (q_filter_rows.hpp): Q⋆e is band-limited.
  // 0 = auto, M = ⌊σ/(10·dt)⌋ (5 at σ = 50 ms: ≤ 1.8e-6 m position-equivalent worst case, 3.5×
  // cheaper); 1 = every row exact (inverse_of_error).
  int q_grid_ticks = 0;
};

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

// Zero-phase Gaussian Q-filter and its first three derivatives, sampled at the tick (support ±6σ):
// (Q⋆e)^{(n)}[k] = Σ_j h_n[j]·e[k−j], j = −W…W. Normalised so Σ h0 = 1 (unit DC gain).
struct GaussianKernels {
  int half_width = 0;
  std::vector<double> h0, h1, h2, h3;  // [1], [1/s], [1/s²], [1/s³]
  GaussianKernels() = default;
  GaussianKernels(double sigma_s, double dt_s) {
    if (!(sigma_s > 0.0) || !(dt_s > 0.0)) throw std::invalid_argument("Q-filter: sigma and dt must be > 0");
    const double s = sigma_s / dt_s;  // [ticks]
    half_width = static_cast<int>(std::ceil(6.0 * s));  // ±6σ: the t³·g tail of h3 is ~1e-6 there (±4σ cut h3 by 60 %)
    const auto n = static_cast<std::size_t>(2 * half_width + 1);
    h0.resize(n); h1.resize(n); h2.resize(n); h3.resize(n);
    double sum = 0.0;
    for (int j = -half_width; j <= half_width; ++j) sum += std::exp(-0.5 * j * j / (s * s));
    for (int j = -half_width; j <= half_width; ++j) {
      const double t = j * dt_s, g = std::exp(-0.5 * j * j / (s * s)) / sum, v = sigma_s * sigma_s;
      const auto i = static_cast<std::size_t>(j + half_width);
      h0[i] = g;                                              // analytic derivatives of the Gaussian in t
      h1[i] = -t / v * g;
      h2[i] = (t * t / (v * v) - 1.0 / v) * g;
      h3[i] = (-t * t * t / (v * v * v) + 3.0 * t / (v * v)) * g;
    }
  }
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
      : s_(s), ref_(ref), q_(checked(s, timing).q_sigma_s, timing.dt_s), memory_(ref.size(), kChannelNames.size()) {
    const std::size_t N = ref.size();
    if (q_.half_width * 2 + 1 > static_cast<int>(N)) throw std::invalid_argument("rcilc: Q-filter longer than the trial");
    combine_kernels(s.model_valve_lag_s);
    const int M = s.q_grid_ticks > 0 ? s.q_grid_ticks : QFilterRows::grid_step_for(s.q_sigma_s / timing.dt_s);
    if (M > 1) rows_.emplace(QFilterRows::from_gaussian(q_, s.model_valve_lag_s, N, s.lead_ticks, M));
    delay_ = static_cast<std::size_t>(s.measurement_delay_ticks) % N;
    const InverseTrace tr = invert_along_reference(model, s.P0_Pa, ref);
    c_.resize(N); Kbar_.resize(N); Bbar_.resize(N); kv_limit_.resize(N);
    for (std::size_t k = 0; k < N; ++k) {
      c_[k] = tr.local[k].c;
      Kbar_[k] = tr.local[k].Kbar;
      Bbar_[k] = tr.local[k].Bbar;
      c_max_ = std::max(c_max_, c_[k]);
      if (!(c_[k] > 0.0)) throw std::invalid_argument("rcilc: the model's input gain along the reference is not > 0 (Property 1)");
    }
    // kv*_k on a stride, each phase takes the smaller of its two neighbouring samples.
    const auto S = static_cast<std::size_t>(s.gain_limit_stride_ticks);
    const std::size_t nS = (N + S - 1) / S;
    std::vector<double> kvs(nS + 1);
    for (std::size_t j = 0; j < nS; ++j)
      kvs[j] = velocity_gain_limit(tr.local[j * S], timing, estimator, s.kappa1 + s.position_ratio).kv_max;
    kvs[nS] = kvs[0];  // periodic
    for (std::size_t k = 0; k < N; ++k) kv_limit_[k] = std::min(kvs[k / S], kvs[k / S + 1]);
    // The smaller neighbour is conservative where kv* is monotone between two samples. It is not
    // around a sampled local minimum (the true one may lie between samples: measured 3e-6 above at
    // k = 11, 12 on the target loop) nor next to a branch switch of the local model (44), where kv*
    // jumps and can dip between samples (measured 19 % above at k = 826): the ticks within one
    // interval next to either get their own kv* (test: GainLimitsConservativeAgainstTheExactEveryTickComputation).
    std::vector<bool> dense(N, false);
    auto mark_interval = [&](std::size_t k) {  // the ticks strictly between the samples around k
      const std::size_t j0 = k / S * S;
      for (std::size_t i = j0 + 1; i < std::min(j0 + S, N); ++i) dense[i] = true;
    };
    for (std::size_t j = 0; j < nS; ++j)
      if (kvs[j] <= kvs[(j + nS - 1) % nS] && kvs[j] <= kvs[j + 1]) {
        mark_interval(j * S);
        mark_interval(j == 0 ? N - 1 : j * S - 1);
      }
    for (std::size_t k = 0; k < N; ++k) {
      const std::size_t km = (k + N - 1) % N;
      if (model.spring_branch(tr.P_Pa[k]) != model.spring_branch(tr.P_Pa[km]) || tr.damping[k] != tr.damping[km]) {
        mark_interval(k);
        mark_interval(km);
      }
    }
    for (std::size_t k = 0; k < N; ++k)
      if (dense[k] && k % S != 0)
        kv_limit_[k] = std::min(kv_limit_[k],
                                velocity_gain_limit(tr.local[k], timing, estimator, s.kappa1 + s.position_ratio).kv_max);
    // The warm-start feed-forward P_k + τ̂·dP/dt (central difference, periodic) [Pa].
    std::vector<double> P_ff(N);
    for (std::size_t k = 0; k < N; ++k) {
      const double dP = (tr.P_Pa[(k + 1) % N] - tr.P_Pa[(k + N - 1) % N]) / (2.0 * timing.dt_s);
      P_ff[k] = tr.P_Pa[k] + s.model_valve_lag_s * dP;
    }
    if (s.switch_side_margin_Pa >= 0.0) side_.emplace(P_ff, model.spring_threshold_Pa, s.switch_side_margin_Pa);
    schedule_learning(model, tr, timing.dt_s);
    bound_learning_gain(tr, timing, estimator);
    inv_c_learn_.resize(N);
    kv_nominal_.resize(N);
    inv_kv_limit_.resize(N);
    for (std::size_t k = 0; k < N; ++k) {
      inv_c_learn_[k] = 1.0 / c_learn_[k];
      kv_nominal_[k] = s.kappa2 / c_[k];
      inv_kv_limit_[k] = 1.0 / kv_limit_[k];
    }
    inv_kb1_ = 1.0 / s.kb1;
    inv_kb2_ = 1.0 / s.kb2;
    inv_w_ = 1.0 / s.boundary_layer_mps;
    // Warm start: u_ilc,0 = P_k + τ̂·dP/dt − P0, in the valve range.
    u_lo_ = s.valve_min_Pa - s.P0_Pa;
    u_hi_ = s.valve_max_Pa - s.P0_Pa;
    if (s.warm_start) {
      Eigen::MatrixXd& prev = memory_.previous_trial_mutable();
      for (std::size_t k = 0; k < N; ++k)
        prev(static_cast<Eigen::Index>(k), kChannelUilc) = std::clamp(P_ff[k] - s.P0_Pa, u_lo_, u_hi_);
    }
  }

  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::rcilc; }

  void step(const TickInput& in, TickOutput& out) noexcept override {
    const std::size_t N = ref_.size();
    const std::size_t k = in.k < N ? in.k : N - 1;
    const std::size_t kd = k >= delay_ ? k - delay_ : k + N - delay_;  // the phase the measurement describes
    SampledRcilcOutput o;
    const double u_prev = memory_.previous(k, kChannelUilc);
    // Learned part: row k of u_ilc,i = proj(u_ilc,i−1 − γ·Q·Ĝ⁻¹ e_{i−1}), evaluated at k + lead.
    o.u_ilc = std::clamp(u_prev - gamma_[k] * learning_row(k), u_lo_, u_hi_);
    if (side_) {  // keep P0 + u_ilc on the warm start's side of P_th (no rounding when it already is)
      const double P = s_.P0_Pa + o.u_ilc, Pc = side_->clamp(k, P);
      if (Pc != P) o.u_ilc = Pc - s_.P0_Pa;
    }
    o.kv_limit = kv_limit_[k];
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
      const double ck = c_[kd];
      const double kv_lin = kv_nominal_[kd] * sec12;  // κ2/c_k precomputed
      const double rho = s_.beta > 0.0 ? s_.beta * std::hypot(o.z1, o.z1dot) / ck : 0.0;  // [Pa] (hypot is slow: skip at β = 0)
      const double kv_sat = rho * inv_w_;
      const double kv_cap = s_.gain_margin * o.kv_limit;
      const double total = kv_lin + kv_sat;
      o.capped = total > kv_cap;
      o.kv_eff = o.capped ? kv_cap : total;
      o.gain_ratio = o.kv_eff * inv_kv_limit_[k];
      if (rho > 0.0) {  // both terms scaled alike by kv_eff/total
        const double scale = o.capped ? kv_cap / total : 1.0;
        const double sat = std::clamp(o.z2 * inv_w_, -1.0, 1.0);
        o.u_r = -scale * (kv_lin * (o.z2 + s_.position_ratio * o.z1) + rho * sat);
      } else {  // β = 0 (or z̄ = 0): scale·kv_lin = kv_eff, no division on the path to u
        o.u_r = -o.kv_eff * (o.z2 + s_.position_ratio * o.z1);
      }
      o.u = std::clamp(o.u_ilc + o.u_r, u_lo_, u_hi_);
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

  [[nodiscard]] const SampledRcilcOutput& last_output() const noexcept { return last_; }
  [[nodiscard]] const SampledRcilcSettings& settings() const noexcept { return s_; }
  [[nodiscard]] double gain_limit(std::size_t k) const noexcept { return kv_limit_[k % kv_limit_.size()]; }
  [[nodiscard]] double input_gain(std::size_t k) const noexcept { return c_[k % c_.size()]; }
  // K̄_k of the local model (1) at phase k [1/s²] (the position term of the learning inverse).
  [[nodiscard]] double local_stiffness(std::size_t k) const noexcept { return Kbar_[k % Kbar_.size()]; }
  // c̃_k the learning inverse divides by, and γ_k = γ·(switch guard weight) at phase k.
  [[nodiscard]] double learning_input_gain(std::size_t k) const noexcept { return c_learn_[k % c_learn_.size()]; }
  [[nodiscard]] double learning_gain(std::size_t k) const noexcept { return gamma_[k % gamma_.size()]; }
  // γ*_k: the frozen-phase learning limit at phase k (γ_k ≤ gain_margin·γ*_k).
  [[nodiscard]] double learning_gain_limit(std::size_t k) const noexcept { return learning_limit_[k % learning_limit_.size()]; }
  [[nodiscard]] const GaussianKernels& q_filter() const noexcept { return q_; }
  // M of the learning row's grid (1: every row exact).
  [[nodiscard]] int q_grid_ticks() const noexcept { return rows_ ? rows_->grid_step() : 1; }

  // (Q·Ĝ_k⁻¹ e_{i−1})[k + lead] [Pa]: the local inverse of (1) with the valve lag,
  // (1 + τ̂ d/dt)(ë + B̄ ė + K̄ e)/c, on the Q-filtered previous-trial error (periodic wrap).
  // Expanded: [K̄·(Q⋆e + τ̂ Q⋆ė) + B̄·(Q⋆ė + τ̂ Q⋆ë) + (Q⋆ë + τ̂ Q⋆e⃛)]/c. τ̂ is fixed, so the three
  // bracketed kernels are combined once at construction (qa_, qb_, qg_); only K̄_k, B̄_k, c vary
  // per phase, outside the sums. Each tick: 3 dot products over the window e[kc−W … kc+W], read
  // straight from the previous trial's z1 column (contiguous in the column-major buffer), split
  // at the trial end into at most two contiguous runs (no per-tap index wrapping).
  // Same value as the tap-by-tap sum up to reassociation (test_rcilc_sampled: FastPathEqualsPlainRows).
  [[nodiscard]] double inverse_of_error(std::size_t k) const noexcept {
    const auto N = static_cast<std::ptrdiff_t>(ref_.size());
    const std::ptrdiff_t W = q_.half_width, L = 2 * W + 1;
    const std::ptrdiff_t kc = static_cast<std::ptrdiff_t>(k) + s_.lead_ticks;
    const std::size_t km = static_cast<std::size_t>(((kc % N) + N) % N);
    const std::ptrdiff_t start = (((kc - W) % N) + N) % N;  // e index of window tap 0
    const double* e = memory_.previous_trial().col(static_cast<Eigen::Index>(kChannelZ1)).data();
    const std::ptrdiff_t run1 = std::min(L, N - start);  // taps before the wrap (L ≤ N: checked at construction)
    Acc3 acc;
    accumulate(acc, 0, e + start, run1);
    if (run1 < L) accumulate(acc, run1, e, L - run1);  // the window wraps past N−1 to 0
    const double a = Acc3::sum(acc.a0, acc.a1, acc.ra), b = Acc3::sum(acc.b0, acc.b1, acc.rb),
                 g = Acc3::sum(acc.g0, acc.g1, acc.rg);
    return (Kbar_[km] * a + Bbar_[km] * b + g) / c_learn_[km];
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
    return rows_->evaluate(k, e, Kbar_[km], Bbar_[km], inv_c_learn_[km]);
  }

  // The three window sums in one pass over e, with 4 independent partial sums per kernel (lane =
  // tap index mod 4 within the run, held as two Eigen::Array2d = one SSE2 register each on
  // baseline x86-64, no -march): 12 independent add chains instead of 3 latency-bound ones. Every
  // addition's order is fixed by this source (element-wise packet ops do not reorder), so the
  // result is the same bits on any machine and at any alignment.
  struct Acc3 {
    Eigen::Array2d a0 = Eigen::Array2d::Zero(), a1 = a0, b0 = a0, b1 = a0, g0 = a0, g1 = a0;
    double ra = 0.0, rb = 0.0, rg = 0.0;  // taps of the runs' remainders (n mod 4)
    [[nodiscard]] static double sum(const Eigen::Array2d& x, const Eigen::Array2d& y, double r) noexcept {
      return ((x[0] + x[1]) + (y[0] + y[1])) + r;
    }
  };
  void accumulate(Acc3& acc, std::ptrdiff_t tap0, const double* e, std::ptrdiff_t n) const noexcept {
    using P = Eigen::Map<const Eigen::Array2d>;
    const double* qa = qa_.data() + tap0;
    const double* qb = qb_.data() + tap0;
    const double* qg = qg_.data() + tap0;
    std::ptrdiff_t t = 0;
    for (; t + 4 <= n; t += 4) {
      const P e0(e + t), e1(e + t + 2);
      acc.a0 += P(qa + t) * e0; acc.a1 += P(qa + t + 2) * e1;
      acc.b0 += P(qb + t) * e0; acc.b1 += P(qb + t + 2) * e1;
      acc.g0 += P(qg + t) * e0; acc.g1 += P(qg + t + 2) * e1;
    }
    for (; t < n; ++t) {
      acc.ra += qa[t] * e[t];
      acc.rb += qb[t] * e[t];
      acc.rg += qg[t] * e[t];
    }
  }

  // The window runs over e in increasing index, tap t ↔ j = W − t of Σ_j h[j]·e[k−j]: kernels reversed.
  void combine_kernels(double tau) {
    const auto L = q_.h0.size();
    qa_.resize(L); qb_.resize(L); qg_.resize(L);
    for (std::size_t t = 0; t < L; ++t) {
      const std::size_t i = L - 1 - t;
      qa_[t] = q_.h0[i] + tau * q_.h1[i];  // multiplies K̄
      qb_[t] = q_.h1[i] + tau * q_.h2[i];  // multiplies B̄
      qg_[t] = q_.h2[i] + tau * q_.h3[i];
    }
  }

  // c̃_k = max c_j over |j − k| ≤ window (periodic; sliding-window maximum, O(N)), and γ_k.
  void schedule_learning(const PhysicalParams& model, const InverseTrace& tr, double dt_s) {
    const std::size_t N = c_.size();
    c_learn_.assign(N, c_max_);
    if (s_.learning_gain_window_s >= 0.0) {
      const auto W = std::min(static_cast<std::size_t>(std::llround(s_.learning_gain_window_s / dt_s)), N / 2);
      std::vector<std::size_t> dq(2 * W + N + 1);  // monotone deque of indices into the unrolled c
      std::size_t head = 0, tail = 0;
      auto at = [&](std::size_t j) { return c_[(j + N - W) % N]; };  // unrolled index j ↔ phase j − W
      for (std::size_t j = 0; j < N + 2 * W; ++j) {
        while (tail > head && at(dq[tail - 1]) <= at(j)) --tail;
        dq[tail++] = j;
        if (j >= 2 * W) {  // the unrolled window [j − 2W, j] is centred on phase j − 2W
          while (dq[head] + 2 * W < j) ++head;
          c_learn_[j - 2 * W] = at(dq[head]);
        }
      }
    }
    // Distance (ticks, periodic) to the nearest spring-branch switch of the exact input, or of the
    // warm start's feed-forward when the learning keeps its sides (branch_side.hpp).
    std::vector<std::size_t> switches;
    if (side_) switches = side_->switches();
    else
      for (std::size_t k = 0; k < N; ++k)
        if (model.spring_branch(tr.P_Pa[k]) != model.spring_branch(tr.P_Pa[(k + N - 1) % N])) switches.push_back(k);
    const double G = s_.switch_guard_s / dt_s;  // [ticks]
    gamma_.assign(N, s_.learning_gain);
    if (!(G > 0.0)) return;
    for (std::size_t k = 0; k < N; ++k) {
      std::size_t d = N;
      for (const std::size_t sw : switches) d = std::min({d, (k + N - sw) % N, (sw + N - k) % N});
      const double x = (static_cast<double>(d) - G) / G;  // < 0 inside the guard, 0…1 on the ramp
      const double w = x <= 0.0 ? 0.0 : x >= 1.0 ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * x);
      gamma_[k] = s_.learning_gain * w;
    }
  }

  // γ_k ≤ η·γ*_k: γ*_k = the largest learning gain for which the frozen-phase model at phase k
  // decays every frequency (learning_convergence, gain_limit.hpp: nominal plant, the law's own
  // feedback κ2/c_k, estimator, lag and delay), sampled every kLearningCheckStride ticks, each
  // phase taking the smaller neighbour; η = gain_margin, the same 6 dB as the feedback cap.
  static constexpr std::size_t kLearningCheckStride = 50;
  void bound_learning_gain(const InverseTrace& tr, const LoopTiming& timing, const LoopEstimator& estimator) {
    const std::size_t N = c_.size(), S = kLearningCheckStride, nS = (N + S - 1) / S;
    std::vector<double> gs(nS + 1);
    const LearningGrid grid(timing.dt_s, s_.q_sigma_s, 600, true);  // one frequency grid for all phases
    for (std::size_t j = 0; j < nS; ++j) {
      const LoopPlant& m = tr.local[j * S];
      gs[j] = learning_convergence(grid, m, timing, estimator, s_.kappa2 / m.c, s_.kappa1 + s_.position_ratio, m,
                                   s_.model_valve_lag_s, c_learn_[j * S], s_.learning_gain)
                  .gamma_max;
    }
    gs[nS] = gs[0];  // periodic
    learning_limit_.resize(N);
    for (std::size_t k = 0; k < N; ++k) {
      learning_limit_[k] = std::min(gs[k / S], gs[k / S + 1]);
      if (gamma_[k] > 0.0 && !(learning_limit_[k] > 0.0))
        throw std::invalid_argument("rcilc: no learning gain decays every frequency at tick " + std::to_string(k) +
                                    " (frozen-phase check; q_sigma too small for the tick?)");
      gamma_[k] = std::min(gamma_[k], s_.gain_margin * learning_limit_[k]);
    }
  }

  static const SampledRcilcSettings& checked(const SampledRcilcSettings& s, const LoopTiming& t) {
    auto bad = [](const std::string& what) { throw std::invalid_argument("rcilc: " + what); };
    if (!(s.kb1 > 0.0) || !(s.kb2 > 0.0)) bad("kb1 and kb2 must be > 0");
    if (!(s.kappa1 > 0.0) || !(s.kappa2 >= 0.0) || !(s.position_ratio >= 0.0) || !(s.beta >= 0.0))
      bad("kappa1 must be > 0; kappa2, position_ratio, beta >= 0");
    if (!(s.boundary_layer_mps > 0.0)) bad("boundary_layer must be > 0 m/s");
    if (!(s.gain_margin > 0.0 && s.gain_margin < 1.0)) bad("gain_margin must be in (0, 1) (a fraction of the limit)");
    if (!(s.learning_gain >= 0.0 && s.learning_gain < 2.0)) bad("learning_gain must be in [0, 2)");
    if (!(s.q_sigma_s > 0.0)) bad("q_sigma must be > 0 s");
    if (s.measurement_delay_ticks < 0 || s.gain_limit_stride_ticks < 1) bad("delay >= 0 and stride >= 1 tick");
    if (s.q_grid_ticks < 0) bad("q_grid_ticks must be >= 0 (0 = auto, 1 = every row exact)");
    if (!(s.model_valve_lag_s >= 0.0)) bad("model valve lag must be >= 0 s");
    if (!(s.switch_guard_s >= 0.0) || std::isnan(s.learning_gain_window_s)) bad("switch_guard must be >= 0 s");
    if (std::isnan(s.switch_side_margin_Pa)) bad("switch_side_margin must be a number (< 0: off)");
    if (!(s.valve_max_Pa > s.valve_min_Pa) || !(s.P0_Pa >= s.valve_min_Pa && s.P0_Pa <= s.valve_max_Pa))
      bad("need valve_min < valve_max and P0 inside the valve range");
    if (!(t.dt_s > 0.0)) bad("dt must be > 0");
    return s;
  }

  SampledRcilcSettings s_;
  ReferenceTrajectory ref_;
  GaussianKernels q_;
  LearningMemory memory_;
  std::vector<double> c_, Kbar_, Bbar_, kv_limit_;
  std::vector<double> c_learn_, gamma_;  // c̃_k and γ_k of the learning row (schedule_learning)
  std::vector<double> learning_limit_;   // γ*_k of the frozen-phase check (bound_learning_gain)
  std::vector<double> qa_, qb_, qg_;  // combined, reversed Q-filter kernels (see inverse_of_error)
  std::optional<QFilterRows> rows_;   // the grid evaluator (absent when M = 1)
  std::optional<BranchSideClamp> side_;  // switch_side_margin_Pa ≥ 0: the sides the learned input keeps
  std::vector<double> inv_c_learn_;   // 1/c̃_k (the grid path multiplies)
  std::vector<double> kv_nominal_;    // κ2/c_k [Pa/(m/s)]: the barrier gain's nominal part at phase k
  std::vector<double> inv_kv_limit_;  // 1/kv*_k (the step multiplies)
  double inv_kb1_ = 0.0, inv_kb2_ = 0.0, inv_w_ = 0.0;  // 1/kb1 [1/m], 1/kb2, 1/w [s/m]
  std::size_t delay_ = 0;             // d mod N [ticks]
  double u_lo_ = 0.0, u_hi_ = 0.0;
  double c_max_ = 0.0;  // largest local input gain along the reference [(m/s²)/Pa]
  SampledRcilcOutput last_;
};

}  // namespace pmilc::core
