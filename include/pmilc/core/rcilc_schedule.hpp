// The product law's settings and its per-phase schedule (rcilc_sampled.hpp reads both; docs/control.md):
// the local input gain c_k and the local model K̄_k, B̄_k along the reference (44), the sampled-loop
// gain limit kv*_k (gain_limit.hpp), the learning divisor c̃_k and gain γ_k with its switch guard,
// and the frozen-phase learning limit γ*_k (learning_limit.hpp). A plain struct, built once at
// construction (allocates, throws std::invalid_argument with one line) and only read per tick —
// the law holds schedule + memory, as pinocchio separates Model from Data.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/core/branch_side.hpp"
#include "pmilc/core/gain_limit.hpp"
#include "pmilc/core/learning_limit.hpp"
#include "pmilc/core/model_inverse.hpp"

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
  // The guard's width after each switch (the side the pressure has crossed to) [s]; < 0: switch_guard_s.
  // Before a switch, learning moves the crossing (the wrong-sign mode); after it, it does not.
  double switch_guard_after_s = -1.0;
  // ≥ 0: learn next to the switches too, keeping the learned feed-forward P0 + u_ilc on the side of
  // P_th the warm start is on at each phase, by this margin [Pa] (branch_side.hpp); the guard above
  // then sits on the warm start's crossings. < 0: off (the guard on the exact input's switches).
  double switch_side_margin_Pa = -1.0;
  // With the side clamp: for this long after each crossing of the warm start, the whole command
  // P0 + u_ilc + u_r (not only the learned part) stays on the new side [s]; 0: off. Right after a
  // crossing the plant's response to a pressure that falls back across P_th has the wrong sign, and
  // the barrier feedback, reacting to the error, pulled the command back (the slow valve then crossed
  // tens of ms late). The hold only shortens u_r towards 0 (the bound is between u_ilc and u_ilc + u_r),
  // so the gain cap η·kv*_k still holds.
  double switch_command_hold_s = 0.0;
  // The learning row is evaluated exactly on a grid every M ticks (its cost spread over the ticks
  // before it is needed) and cubic-interpolated between (q_filter_rows.hpp): Q⋆e is band-limited.
  // 0 = auto, M = ⌊σ/(10·dt)⌋ (5 at σ = 50 ms: ≤ 1.8e-6 m position-equivalent worst case, 3.5×
  // cheaper); 1 = every row exact (inverse_of_error).
  int q_grid_ticks = 0;
};

// Throws std::invalid_argument ("rcilc: …", one line) for settings the law cannot run with.
inline const SampledRcilcSettings& checked_settings(const SampledRcilcSettings& s, const LoopTiming& t) {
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
  if (!(s.switch_guard_s >= 0.0) || std::isnan(s.learning_gain_window_s) || std::isnan(s.switch_guard_after_s))
    bad("switch_guard must be >= 0 s (switch_guard_after: < 0 = the same)");
  if (std::isnan(s.switch_side_margin_Pa)) bad("switch_side_margin must be a number (< 0: off)");
  if (!(s.switch_command_hold_s >= 0.0)) bad("switch_command_hold must be >= 0 s");
  if (!(s.valve_max_Pa > s.valve_min_Pa) || !(s.P0_Pa >= s.valve_min_Pa && s.P0_Pa <= s.valve_max_Pa))
    bad("need valve_min < valve_max and P0 inside the valve range");
  if (!(t.dt_s > 0.0)) bad("dt must be > 0");
  return s;
}

// Everything the law reads per phase k (N entries each; reciprocals precomputed: the step multiplies).
struct SampledRcilcSchedule {
  std::vector<double> c, Kbar, Bbar;  // local model (1)/(44) along the reference: c_k [(m/s²)/Pa], K̄_k, B̄_k
  std::vector<double> kv_limit;       // kv*_k, the sampled-loop stability limit [Pa/(m/s)]
  std::vector<double> c_learn, gamma; // c̃_k and γ_k of the learning row
  std::vector<double> learning_limit; // γ*_k of the frozen-phase check
  std::vector<double> inv_c_learn;    // 1/c̃_k (the grid path multiplies)
  std::vector<double> kv_nominal;     // κ2/c_k [Pa/(m/s)]: the barrier gain's nominal part at phase k
  std::vector<double> inv_kv_limit;   // 1/kv*_k
  double c_max = 0.0;                 // largest local input gain along the reference [(m/s²)/Pa]
  std::optional<BranchSideClamp> side; // switch_side_margin_Pa ≥ 0: the side of P_th the learned input keeps
};

namespace detail {

// kv*_k on a stride, each phase taking the smaller of its two neighbouring samples, with the ticks
// around a sampled local minimum and a branch switch of (44) computed exactly.
inline void schedule_gain_limit(SampledRcilcSchedule& sc, const SampledRcilcSettings& s, const PhysicalParams& model,
                                const InverseTrace& tr, const LoopTiming& timing, const LoopEstimator& estimator) {
  const std::size_t N = sc.c.size();
  sc.kv_limit.resize(N);
  const auto S = static_cast<std::size_t>(s.gain_limit_stride_ticks);
  const std::size_t nS = (N + S - 1) / S;
  std::vector<double> kvs(nS + 1);
  for (std::size_t j = 0; j < nS; ++j)
    kvs[j] = velocity_gain_limit(tr.local[j * S], timing, estimator, s.kappa1 + s.position_ratio).kv_max;
  kvs[nS] = kvs[0];  // periodic
  for (std::size_t k = 0; k < N; ++k) sc.kv_limit[k] = std::min(kvs[k / S], kvs[k / S + 1]);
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
      sc.kv_limit[k] = std::min(sc.kv_limit[k],
                                velocity_gain_limit(tr.local[k], timing, estimator, s.kappa1 + s.position_ratio).kv_max);
}

// c̃_k = max c_j over |j − k| ≤ window (periodic; sliding-window maximum, O(N)), and γ_k.
inline void schedule_learning(SampledRcilcSchedule& sc, const SampledRcilcSettings& s, const PhysicalParams& model,
                              const InverseTrace& tr, double dt_s) {
  const std::vector<double>& c = sc.c;
  const std::size_t N = c.size();
  sc.c_learn.assign(N, sc.c_max);
  if (s.learning_gain_window_s >= 0.0) {
    const auto W = std::min(static_cast<std::size_t>(std::llround(s.learning_gain_window_s / dt_s)), N / 2);
    std::vector<std::size_t> dq(2 * W + N + 1);  // monotone deque of indices into the unrolled c
    std::size_t head = 0, tail = 0;
    auto at = [&](std::size_t j) { return c[(j + N - W) % N]; };  // unrolled index j ↔ phase j − W
    for (std::size_t j = 0; j < N + 2 * W; ++j) {
      while (tail > head && at(dq[tail - 1]) <= at(j)) --tail;
      dq[tail++] = j;
      if (j >= 2 * W) {  // the unrolled window [j − 2W, j] is centred on phase j − 2W
        while (dq[head] + 2 * W < j) ++head;
        sc.c_learn[j - 2 * W] = at(dq[head]);
      }
    }
  }
  // Distance (ticks, periodic) to the nearest spring-branch switch of the exact input, or of the
  // warm start's feed-forward when the learning keeps its sides (branch_side.hpp).
  std::vector<std::size_t> switches;
  if (sc.side) switches = sc.side->switches();
  else
    for (std::size_t k = 0; k < N; ++k)
      if (model.spring_branch(tr.P_Pa[k]) != model.spring_branch(tr.P_Pa[(k + N - 1) % N])) switches.push_back(k);
  const double Gb = s.switch_guard_s / dt_s;  // [ticks] before a switch
  const double Ga = (s.switch_guard_after_s < 0.0 ? s.switch_guard_s : s.switch_guard_after_s) / dt_s;  // after
  sc.gamma.assign(N, s.learning_gain);
  if (!(Gb > 0.0) && !(Ga > 0.0)) return;
  // w = 0 within the guard, back to 1 along a raised cosine over the next guard width.
  auto ramp = [](double d, double G) {
    if (!(G > 0.0)) return 1.0;
    const double x = (d - G) / G;  // < 0 inside the guard, 0…1 on the ramp
    return x <= 0.0 ? 0.0 : x >= 1.0 ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * x);
  };
  for (std::size_t k = 0; k < N; ++k) {
    double w = 1.0;
    for (const std::size_t sw : switches) {
      const std::size_t before = (sw + N - k) % N, after = (k + N - sw) % N;  // ticks to / since the switch
      w = std::min(w, before <= after ? ramp(static_cast<double>(before), Gb) : ramp(static_cast<double>(after), Ga));
    }
    sc.gamma[k] = s.learning_gain * w;
  }
}

// γ_k ≤ η·γ*_k: γ*_k = the largest learning gain for which the frozen-phase model at phase k
// decays every frequency (learning_convergence, learning_limit.hpp: nominal plant, the law's own
// feedback κ2/c_k, estimator, lag and delay), sampled every kLearningCheckStride ticks, each
// phase taking the smaller neighbour; η = gain_margin, the same 6 dB as the feedback cap.
inline constexpr std::size_t kLearningCheckStride = 50;
inline void bound_learning_gain(SampledRcilcSchedule& sc, const SampledRcilcSettings& s, const InverseTrace& tr,
                                const LoopTiming& timing, const LoopEstimator& estimator) {
  const std::size_t N = sc.c.size(), S = kLearningCheckStride, nS = (N + S - 1) / S;
  std::vector<double> gs(nS + 1);
  const LearningGrid grid(timing.dt_s, s.q_sigma_s, 600, true);  // one frequency grid for all phases
  for (std::size_t j = 0; j < nS; ++j) {
    const LoopPlant& m = tr.local[j * S];
    gs[j] = learning_convergence(grid, m, timing, estimator, s.kappa2 / m.c, s.kappa1 + s.position_ratio, m,
                                 s.model_valve_lag_s, sc.c_learn[j * S], s.learning_gain)
                .gamma_max;
  }
  gs[nS] = gs[0];  // periodic
  sc.learning_limit.resize(N);
  for (std::size_t k = 0; k < N; ++k) {
    sc.learning_limit[k] = std::min(gs[k / S], gs[k / S + 1]);
    if (sc.gamma[k] > 0.0 && !(sc.learning_limit[k] > 0.0))
      throw std::invalid_argument("rcilc: no learning gain decays every frequency at tick " + std::to_string(k) +
                                  " (frozen-phase check; q_sigma too small for the tick?)");
    sc.gamma[k] = std::min(sc.gamma[k], s.gain_margin * sc.learning_limit[k]);
  }
}

}  // namespace detail

// The warm-start feed-forward pressure P_k + τ̂·dP/dt (central difference, periodic) [Pa].
[[nodiscard]] inline std::vector<double> warm_start_pressure(const InverseTrace& tr, double lag_s, double dt_s) {
  const std::size_t N = tr.P_Pa.size();
  std::vector<double> P(N);
  for (std::size_t k = 0; k < N; ++k) {
    const double dP = (tr.P_Pa[(k + 1) % N] - tr.P_Pa[(k + N - 1) % N]) / (2.0 * dt_s);
    P[k] = tr.P_Pa[k] + lag_s * dP;
  }
  return P;
}

// The whole schedule from the model's inverse along the reference (tr = invert_along_reference).
[[nodiscard]] inline SampledRcilcSchedule make_schedule(const SampledRcilcSettings& s, const PhysicalParams& model,
                                                        const InverseTrace& tr, const LoopTiming& timing,
                                                        const LoopEstimator& estimator) {
  SampledRcilcSchedule sc;
  const std::size_t N = tr.local.size();
  sc.c.resize(N); sc.Kbar.resize(N); sc.Bbar.resize(N);
  for (std::size_t k = 0; k < N; ++k) {
    sc.c[k] = tr.local[k].c;
    sc.Kbar[k] = tr.local[k].Kbar;
    sc.Bbar[k] = tr.local[k].Bbar;
    sc.c_max = std::max(sc.c_max, sc.c[k]);
    if (!(sc.c[k] > 0.0)) throw std::invalid_argument("rcilc: the model's input gain along the reference is not > 0 (Property 1)");
  }
  detail::schedule_gain_limit(sc, s, model, tr, timing, estimator);
  if (s.switch_side_margin_Pa >= 0.0)
    sc.side.emplace(warm_start_pressure(tr, s.model_valve_lag_s, timing.dt_s), model.spring_threshold_Pa, s.switch_side_margin_Pa,
                    static_cast<std::size_t>(std::lround(s.switch_command_hold_s / timing.dt_s)));
  detail::schedule_learning(sc, s, model, tr, timing.dt_s);
  detail::bound_learning_gain(sc, s, tr, timing, estimator);
  sc.inv_c_learn.resize(N);
  sc.kv_nominal.resize(N);
  sc.inv_kv_limit.resize(N);
  for (std::size_t k = 0; k < N; ++k) {
    sc.inv_c_learn[k] = 1.0 / sc.c_learn[k];
    sc.kv_nominal[k] = s.kappa2 / sc.c[k];
    sc.inv_kv_limit[k] = 1.0 / sc.kv_limit[k];
  }
  return sc;
}

}  // namespace pmilc::core
