// Model-inverse ILC (47), feedforward only:
//   u_i = u_{i−1} + s·Ψ·G⁻¹ e_{i−1},   e = x_r1 − x1 lifted as y[d … N−1+d]
// (s = +1: LearningSign::error; s = −1: the printed sign on z = −e, which diverges).
// v = G⁻¹ε (ε[r] = e_{i−1}[r+d]) is the input that makes the lifted model (realisation() of
// lifted_model.hpp, x[0] = 0) output ε, found by running the model's inverse forward
// (lifted_inverse.hpp):
//   v[k] = (ε[k] − Cd x[k]) / Dd,   x[k+1] = A x[k] + B v[k]
// O(n²) per tick (n = model order, any), no whole-trial work at the boundary. Equals the
// convolution Σ_{r≤k} g[k−r] ε[r] with g the first column of G⁻¹ (the former O(k) row) up to
// rounding: test_inverse_ilc compares the two. The state x is advanced in tick order; at
// k = 0 it restarts from 0, and a jump in k (replay, resume) rebuilds it from tick 0 (O(k n²),
// once). The previous-trial buffers are restored before a trial's first tick, never mid-trial.
// On the exact model with Ψ = 1 and matching initial states, e_{i+1} = (1−Ψ)e_i = 0.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "pmilc/core/lifted_inverse.hpp"
#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

struct InverseIlcOptions {
  double Psi = 1.0;  // Ψ of (47); 0 < Ψ < 2 contracts e by |1 − Ψ| per trial on the exact model
  LearningSign sign = LearningSign::error;
  PdFeedback feedback{};
};

class InverseIlc final : public FeedforwardIlcBase {
 public:
  InverseIlc(const LiftedModel& model, InverseIlcOptions opt = {})
      : FeedforwardIlcBase(model.trial_length(), model.relative_degree(), 2, opt.feedback, "inverse ILC"),
        psi_signed_((opt.sign == LearningSign::error ? 1.0 : -1.0) * opt.Psi) {
    if (!std::isfinite(opt.Psi) || !(opt.Psi > 0.0)) throw std::invalid_argument("inverse ILC: Ψ must be finite and > 0");
    inv_ = LiftedInverse(model.realisation());
    // g = G⁻¹δ, the impulse response of the inverse (O(N n²); forward substitution is O(N²)).
    g_.resize(static_cast<Eigen::Index>(n_));
    for (Eigen::Index k = 0; k < g_.size(); ++k) g_(k) = inv_.step(k == 0 ? 1.0 : 0.0);
    inv_.reset();
    if (!g_.allFinite())
      throw std::invalid_argument("inverse ILC: G⁻¹ overflows over the trial (non-minimum-phase sampled zero?)");
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::inverse_ilc; }
  // First column of G⁻¹ [Pa/m].
  [[nodiscard]] const Eigen::VectorXd& inverse_markov() const noexcept { return g_; }

 private:
  [[nodiscard]] double tick_input(std::size_t k) noexcept override {
    if (!has_previous_) return memory_.previous(k, ch_u);
    if (k == 0 || k != last_k_ + 1) {  // a trial start, or a jump: rebuild x[k] from x[0] = 0
      inv_.reset();
      for (std::size_t r = 0; r < k; ++r) (void)inv_.step(lifted_previous(ch_e, r));
    }
    last_k_ = k;
    return memory_.previous(k, ch_u) + psi_signed_ * inv_.step(lifted_previous(ch_e, k));  // (47)
  }
  double psi_signed_;
  Eigen::VectorXd g_;  // first column of G⁻¹ (reported; the law runs the recursion)
  LiftedInverse inv_;  // the inverse model and its state x[k]
  std::size_t last_k_ = 0;
};

}  // namespace pmilc::core
