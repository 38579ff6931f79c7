// Model-inverse ILC (47), feedforward only:
//   u_i = u_{i−1} + s·Ψ·G⁻¹ e_{i−1},   e = x_r1 − x1 lifted as y[d … N−1+d]
// (s = +1: LearningSign::error; s = −1: the printed sign on z = −e, which diverges).
// G is lower-triangular Toeplitz, so G⁻¹ is too: only its first column g is stored
// (N doubles) and row k of the update, Σ_{r≤k} g[k−r]·e_{i−1}[r+d], is computed at
// tick k: O(k) ≤ O(N) per tick, no whole-trial work at the boundary.
// On the exact model with Ψ = 1 and matching initial states, e_{i+1} = (1−Ψ)e_i = 0.
#pragma once

#include <cmath>
#include <stdexcept>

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
    const Eigen::VectorXd g = model.inverse_markov();
    if (!g.allFinite())
      throw std::invalid_argument("inverse ILC: G⁻¹ overflows over the trial (non-minimum-phase sampled zero?)");
    ginv_rev_ = g.reverse();
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::inverse_ilc; }
  // First column of G⁻¹ [Pa/m].
  [[nodiscard]] Eigen::VectorXd inverse_markov() const { return ginv_rev_.reverse(); }

 private:
  [[nodiscard]] double learned_input(std::size_t k) const noexcept override {
    const auto N = static_cast<Eigen::Index>(n_);
    const auto d = static_cast<Eigen::Index>(shift_);
    const auto kk = static_cast<Eigen::Index>(k);
    // Σ_{r=0}^{k} g[k−r] ε[r] = Σ_r g_rev[N−1−k+r] ε[r]; ε[r] = e_{i−1}[r+d], which for
    // r ≥ N−d lies at the start of the current trial (alignment).
    const Eigen::Index a = std::min(kk + 1, N - d);
    double acc = ginv_rev_.segment(N - 1 - kk, a).dot(memory_.previous_trial().col(ch_e).segment(d, a));
    if (kk >= N - d) {
      const Eigen::Index b = kk - (N - d) + 1;
      acc += ginv_rev_.segment(N - 1 - kk + (N - d), b).dot(memory_.current_trial().col(ch_e).head(b));
    }
    return memory_.previous(k, ch_u) + psi_signed_ * acc;  // (47)
  }
  double psi_signed_;
  Eigen::VectorXd ginv_rev_;  // first column of G⁻¹, reversed (contiguous dot products)
};

}  // namespace pmilc::core
