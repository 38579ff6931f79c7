// The lifted ILC laws as a library: trial-domain batch updates u_{i+1} = f(u_i, e_i) on any discrete
// SISO LTI model x[k+1] = A x + B u, y = C x + D u of run-time order (DiscreteLti), with the error
// e = r − y supplied by the caller (the daemon's per-tick laws form it from the state themselves):
//   BatchPdIlc       (46)  u_{i+1}[k] = u_i[k] + Γ ε[k] + Υ ε̇[k]
//   BatchInverseIlc  (47)  u_{i+1} = u_i + Ψ G⁻¹ ε
//   BatchNoilc             u_{i+1} = argmin ‖ε_{i+1}‖² + ρ‖u_{i+1}‖² + λ‖u_{i+1} − u_i‖²
//                          = u_i + (GᵀG + (ρ+λ)I)⁻¹(Gᵀε − ρ u_i)
// each optionally followed by a zero-phase Q filter, u_{i+1} ← Q u_{i+1} (zero_phase_q.hpp).
// They reuse the per-tick laws' arithmetic: LiftedModel (lifted_model.hpp), LiftedInverse
// (lifted_inverse.hpp), NoilcRiccati (noilc_riccati.hpp), pd_ilc_update (pd_ilc.hpp).
//
// d is the relative degree (u[k] first moves y[k+d]; d = 1 for a ZOH model with D = 0), G the
// lower-triangular Toeplitz map of h_d … h_{d+L−1} (h_0 = D, h_j = C A^{j−1} B), ε the errors the
// inputs can move. Which samples those are is the trial convention, a required choice:
//
//   TrialConvention::back_to_back — trials follow each other with no reset (the alignment
//     condition, Assumption 3; the daemon's convention). Trial i+1 starts in the state trial i
//     ended in, so y_i[N … N−1+d] are y_{i+1}[0 … d−1]. Every input u[0 … N−1] is learned (L = N).
//     e holds N samples: the error at ticks d … N−1+d from the start of trial i, i.e.
//     e_i[d … N−1] followed by the first d samples of trial i+1, which u_{i+1} cannot change (call
//     next_input after measuring them; align_back_to_back() builds e). Q extends u periodically.
//   TrialConvention::reset_each_trial — every trial starts from the same initial state (a rest
//     position). e holds N samples: the error at ticks 0 … N−1 of trial i. Its first d samples
//     are not moved by any input and are ignored; the last d inputs u[N−d … N−1] move no sample
//     of the trial (L = N − d): PD and inverse ILC keep them, NOILC gives them its minimiser
//     u·λ/(ρ+λ) (−ρ u/(ρ+λ) added: their cost is ρu² + λΔ² alone). This is the lifted system of
//     IterativeLearningControl2.jl and most textbooks (y = T u, T = Toeplitz(h_0 … h_{N−1})).
//     Q extends u by zero.
//
// next_input() is allocation-free and noexcept (construction allocates, O(N n³) for NOILC); per
// call O(N n²) (PD: O(N); Q: O(N W)). It is a between-trials call, not a per-tick one: the daemon
// uses the per-tick laws, which spread the same work over the ticks (noilc.hpp).
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pmilc/core/ilc/zero_phase_q.hpp"
#include "pmilc/core/lifted_inverse.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc_riccati.hpp"
#include "pmilc/core/pd_ilc.hpp"
#include "pmilc/core/state_space.hpp"

namespace pmilc::core::ilc {

enum class TrialConvention { back_to_back, reset_each_trial };

[[nodiscard]] constexpr std::string_view to_string(TrialConvention c) noexcept {
  return c == TrialConvention::back_to_back ? "back_to_back" : "reset_each_trial";
}

struct BatchOptions {
  std::vector<double> q_taps;  // zero-phase Q (ZeroPhaseQ: symmetric, odd count); empty = no Q
  double rel_tol = 1e-10;      // relative-degree threshold of LiftedModel
};

// The back_to_back error of trial i from what was measured: e_i[d … N−1] then e_{i+1}[0 … d−1].
// Returns false if the lengths are not N, d (N = trial.size(), d = next_head.size() < N) and N.
[[nodiscard]] inline bool align_back_to_back(std::span<const double> trial, std::span<const double> next_head,
                                             std::span<double> out) noexcept {
  const std::size_t N = trial.size(), d = next_head.size();
  if (d >= N || out.size() != N) return false;
  for (std::size_t k = 0; k + d < N; ++k) out[k] = trial[k + d];
  for (std::size_t j = 0; j < d; ++j) out[N - d + j] = next_head[j];
  return true;
}

class BatchIlc {
 public:
  virtual ~BatchIlc() = default;
  BatchIlc(const BatchIlc&) = default;
  BatchIlc& operator=(const BatchIlc&) = default;
  BatchIlc(BatchIlc&&) noexcept = default;
  BatchIlc& operator=(BatchIlc&&) noexcept = default;

  [[nodiscard]] std::size_t trial_length() const noexcept { return n_; }           // N
  [[nodiscard]] std::size_t relative_degree() const noexcept { return d_; }        // d
  [[nodiscard]] std::size_t learned_length() const noexcept { return L_; }         // L: N or N − d
  [[nodiscard]] TrialConvention convention() const noexcept { return convention_; }
  [[nodiscard]] const LiftedModel& lifted_model() const noexcept { return model_; }  // over L ticks

  // u_next = u_{i+1} from u = u_i and e = e_i (N samples each, e as the convention says; u_next
  // may be u). Returns false, u_next untouched, on a wrong length or a non-finite sample.
  [[nodiscard]] bool next_input(std::span<const double> u, std::span<const double> e,
                                std::span<double> u_next) noexcept {
    if (!accept(u, e, u_next)) return false;
    update(u.data(), e.data() + (convention_ == TrialConvention::reset_each_trial ? d_ : 0));
    if (q_.enabled()) q_.apply(work_.data(), u_next.data());
    else
      for (std::size_t k = 0; k < n_; ++k) u_next[k] = work_[k];
    return true;
  }
  // The same, allocating; throws std::invalid_argument where next_input returns false.
  [[nodiscard]] std::vector<double> next_input(const std::vector<double>& u, const std::vector<double>& e) {
    std::vector<double> out(n_);
    if (!next_input(std::span<const double>(u), std::span<const double>(e), std::span<double>(out)))
      throw std::invalid_argument(who_ + ": u and e need N = " + std::to_string(n_) + " finite samples each");
    return out;
  }

 protected:
  BatchIlc(const DiscreteLti& m, std::size_t trial_length, TrialConvention c, const BatchOptions& o, std::string who)
      : n_(trial_length), convention_(c), who_(std::move(who)) {
    if (trial_length < 2) throw std::invalid_argument(who_ + ": trial length N must be ≥ 2 samples");
    if (!m.consistent()) throw std::invalid_argument(who_ + ": A must be n × n and B, C of length n (n ≥ 1)");
    d_ = LiftedModel(m, trial_length, o.rel_tol).relative_degree();
    L_ = c == TrialConvention::back_to_back ? n_ : n_ - d_;
    if (L_ < 2) throw std::invalid_argument(who_ + ": the trial must be ≥ d + 2 samples (d = relative degree)");
    model_ = LiftedModel(m, L_, o.rel_tol);
    if (!o.q_taps.empty())
      q_ = ZeroPhaseQ(o.q_taps, n_, c == TrialConvention::back_to_back ? QBoundary::periodic : QBoundary::zero);
    work_.assign(n_, 0.0);
  }
  // work_[k] = u_{i+1}[k] for k < L from u[0 … L−1] and eps[0 … L−1] (the errors they first move).
  virtual void lifted_input(const double* u, const double* eps) noexcept = 0;
  // u_{i+1}[k] for an input no sample of the trial sees (reset_each_trial, k ≥ L): kept by default.
  [[nodiscard]] virtual double unseen_input(double u) const noexcept { return u; }

  std::vector<double> work_;  // u_{i+1} before Q

 private:
  [[nodiscard]] bool accept(std::span<const double> u, std::span<const double> e,
                            std::span<double> u_next) const noexcept {
    if (u.size() != n_ || e.size() != n_ || u_next.size() != n_) return false;
    for (std::size_t k = 0; k < n_; ++k)
      if (!std::isfinite(u[k]) || !std::isfinite(e[k])) return false;
    return true;
  }
  void update(const double* u, const double* eps) noexcept {
    lifted_input(u, eps);
    for (std::size_t k = L_; k < n_; ++k) work_[k] = unseen_input(u[k]);
  }

  std::size_t n_ = 0, d_ = 0, L_ = 0;
  TrialConvention convention_;
  std::string who_;
  LiftedModel model_;
  ZeroPhaseQ q_;
};

// PD-type ILC (46) on the output error: Γ [input/output], Υ [input/(output/s)]. ε̇ is the central
// difference of ε (one-sided at its ends) over the model's dt_s, or supplied (next_input_with_rate).
class BatchPdIlc final : public BatchIlc {
 public:
  BatchPdIlc(const DiscreteLti& m, std::size_t trial_length, PdIlcGains g, TrialConvention c,
             const BatchOptions& o = {})
      : BatchIlc(m, trial_length, c, o, "batch PD-ILC"), gains_(g), dt_s_(m.dt_s), edot_(learned_length(), 0.0) {
    if (!std::isfinite(g.Gamma_Pa_per_m) || !std::isfinite(g.Upsilon_Pa_per_mps))
      throw std::invalid_argument("batch PD-ILC: gains Γ and Υ must be finite");
    if (g.Upsilon_Pa_per_mps != 0.0 && !(dt_s_ > 0.0 && std::isfinite(dt_s_)))
      throw std::invalid_argument("batch PD-ILC: Υ ≠ 0 needs the model's sample period dt_s > 0");
  }
  // As next_input, with ė (N samples at the same ticks as e) measured instead of differenced.
  [[nodiscard]] bool next_input_with_rate(std::span<const double> u, std::span<const double> e,
                                          std::span<const double> edot, std::span<double> u_next) noexcept {
    if (edot.size() != trial_length()) return false;
    for (const double v : edot)
      if (!std::isfinite(v)) return false;
    rate_ = edot.data() + (convention() == TrialConvention::reset_each_trial ? relative_degree() : 0);
    const bool ok = next_input(u, e, u_next);
    rate_ = nullptr;
    return ok;
  }

 private:
  void lifted_input(const double* u, const double* eps) noexcept override {
    const std::size_t L = learned_length();
    const double* rate = rate_;
    if (rate == nullptr) {
      if (gains_.Upsilon_Pa_per_mps != 0.0 && L >= 2) {
        edot_[0] = (eps[1] - eps[0]) / dt_s_;
        edot_[L - 1] = (eps[L - 1] - eps[L - 2]) / dt_s_;
        for (std::size_t k = 1; k + 1 < L; ++k) edot_[k] = (eps[k + 1] - eps[k - 1]) / (2.0 * dt_s_);
      }
      rate = edot_.data();
    }
    for (std::size_t k = 0; k < L; ++k) work_[k] = pd_ilc_update(u[k], gains_, 1.0, eps[k], rate[k]);
  }
  PdIlcGains gains_;
  double dt_s_;
  std::vector<double> edot_;       // ε̇ when differenced (zeros if Υ = 0)
  const double* rate_ = nullptr;   // ε̇ supplied by next_input_with_rate, during that call
};

// Model-inverse ILC (47): Ψ G⁻¹ε by LiftedInverse (any order; needs the sampled zeros inside the
// unit circle, else G⁻¹ grows over the trial and construction throws when it overflows).
class BatchInverseIlc final : public BatchIlc {
 public:
  BatchInverseIlc(const DiscreteLti& m, std::size_t trial_length, double Psi, TrialConvention c,
                  const BatchOptions& o = {})
      : BatchIlc(m, trial_length, c, o, "batch inverse ILC"), psi_(Psi), inv_(lifted_model().realisation()) {
    if (!std::isfinite(Psi) || !(Psi > 0.0)) throw std::invalid_argument("batch inverse ILC: Ψ must be finite and > 0");
    bool finite = true;
    for (std::size_t k = 0; k < learned_length(); ++k) finite = finite && std::isfinite(inv_.step(k == 0 ? 1.0 : 0.0));
    inv_.reset();
    if (!finite)
      throw std::invalid_argument("batch inverse ILC: G⁻¹ overflows over the trial (non-minimum-phase sampled zero?)");
  }

 private:
  void lifted_input(const double* u, const double* eps) noexcept override {
    inv_.reset();
    for (std::size_t k = 0; k < learned_length(); ++k) work_[k] = u[k] + psi_ * inv_.step(eps[k]);  // (47)
  }
  double psi_;
  LiftedInverse inv_;
};

// Norm-optimal ILC by the Riccati form of noilc.hpp: one backward costate sweep, one forward pass.
class BatchNoilc final : public BatchIlc {
 public:
  BatchNoilc(const DiscreteLti& m, std::size_t trial_length, NoilcWeights w, TrialConvention c,
             const BatchOptions& o = {})
      : BatchIlc(m, trial_length, c, o, "batch NOILC"),
        rc_(lifted_model().realisation(), w, learned_length(), "batch NOILC"),
        keep_(w.lambda / (w.rho + w.lambda)),
        s_((learned_length() + 1) * rc_.order(), 0.0),
        x_(rc_.order(), 0.0),
        scratch_(rc_.order(), 0.0) {}

 private:
  void lifted_input(const double* u, const double* eps) noexcept override {
    const std::size_t L = learned_length(), n = rc_.order();
    for (std::size_t i = 0; i < n; ++i) s_[L * n + i] = 0.0;  // s_L = 0
    for (std::size_t r = L; r-- > 1;) rc_.costate_step(r, eps[r], u[r], s_.data() + (r + 1) * n, s_.data() + r * n);
    for (double& v : x_) v = 0.0;
    for (std::size_t r = 0; r < L; ++r)
      work_[r] = u[r] + rc_.delta_step(r, eps[r], u[r], s_.data() + (r + 1) * n, x_.data(), scratch_.data());
  }
  [[nodiscard]] double unseen_input(double u) const noexcept override { return keep_ * u; }
  NoilcRiccati rc_;
  double keep_;  // λ/(ρ+λ): the minimiser for an input no sample sees
  std::vector<double> s_, x_, scratch_;  // costate s_0 … s_L, forward state, its next value
};

}  // namespace pmilc::core::ilc
