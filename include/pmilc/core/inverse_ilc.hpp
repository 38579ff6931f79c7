// Model-inverse ILC (47), feedforward only:
//   u_i = u_{i−1} + s·Ψ·G⁻¹ e_{i−1},   e = x_r1 − x1 lifted as y[d … N−1+d]
// (s = +1: LearningSign::error; s = −1: the printed sign on z = −e, which diverges).
// v = G⁻¹ε (ε[r] = e_{i−1}[r+d]) is the input that makes the lifted model (realisation() of
// lifted_model.hpp, x[0] = 0) output ε, found by running the model's inverse forward:
//   v[k] = (ε[k] − Cd x[k]) / Dd,   x[k+1] = A x[k] + B v[k]
// O(n²) per tick (n = model order), no whole-trial work at the boundary. Equals the
// convolution Σ_{r≤k} g[k−r] ε[r] with g the first column of G⁻¹ (the former O(k) row) up to
// rounding: test_inverse_ilc compares the two. The state x is advanced in tick order; at
// k = 0 it restarts from 0, and a jump in k (replay, resume) rebuilds it from tick 0 (O(k n²),
// once). The previous-trial buffers are restored before a trial's first tick, never mid-trial.
// On the exact model with Ψ = 1 and matching initial states, e_{i+1} = (1−Ψ)e_i = 0.
#pragma once

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

struct InverseIlcOptions {
  double Psi = 1.0;  // Ψ of (47); 0 < Ψ < 2 contracts e by |1 − Ψ| per trial on the exact model
  LearningSign sign = LearningSign::error;
  PdFeedback feedback{};
};

class InverseIlc final : public FeedforwardIlcBase {
 public:
  static constexpr Eigen::Index max_order = 8;  // model order n: fixed-size state, no allocation

  InverseIlc(const LiftedModel& model, InverseIlcOptions opt = {})
      : FeedforwardIlcBase(model.trial_length(), model.relative_degree(), 2, opt.feedback, "inverse ILC"),
        psi_signed_((opt.sign == LearningSign::error ? 1.0 : -1.0) * opt.Psi) {
    if (!std::isfinite(opt.Psi) || !(opt.Psi > 0.0)) throw std::invalid_argument("inverse ILC: Ψ must be finite and > 0");
    const LiftedModel::Realisation r = model.realisation();
    n_x_ = r.A.rows();
    if (n_x_ < 1 || n_x_ > max_order)
      throw std::invalid_argument("inverse ILC: model order " + std::to_string(n_x_) + " outside 1 … 8");
    inv_Dd_ = 1.0 / r.Dd;
    for (Eigen::Index i = 0; i < n_x_; ++i) {
      B_[static_cast<std::size_t>(i)] = r.B(i);
      Cd_[static_cast<std::size_t>(i)] = r.Cd(i);
      for (Eigen::Index j = 0; j < n_x_; ++j) A_[static_cast<std::size_t>(i * max_order + j)] = r.A(i, j);
    }
    // g = G⁻¹δ, the impulse response of the inverse (O(N n²); forward substitution is O(N²)).
    g_.resize(static_cast<Eigen::Index>(n_));
    for (Eigen::Index k = 0; k < g_.size(); ++k) g_(k) = inverse_step(k == 0 ? 1.0 : 0.0);
    x_.fill(0.0);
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
      x_.fill(0.0);
      for (std::size_t r = 0; r < k; ++r) (void)inverse_step(lifted_previous(ch_e, r));
    }
    last_k_ = k;
    return memory_.previous(k, ch_u) + psi_signed_ * inverse_step(lifted_previous(ch_e, k));  // (47)
  }
  // One tick of the inverse model: v[k] = (ε[k] − Cd x[k])/Dd [Pa], then x ← x[k+1].
  double inverse_step(double eps_m) noexcept {
    const auto n = static_cast<std::size_t>(n_x_);
    double y = 0.0;
    for (std::size_t i = 0; i < n; ++i) y += Cd_[i] * x_[i];
    const double v = (eps_m - y) * inv_Dd_;
    std::array<double, max_order> nx{};
    for (std::size_t i = 0; i < n; ++i) {
      double a = B_[i] * v;
      for (std::size_t j = 0; j < n; ++j) a += A_[i * max_order + j] * x_[j];
      nx[i] = a;
    }
    x_ = nx;
    return v;
  }
  double psi_signed_;
  Eigen::VectorXd g_;  // first column of G⁻¹ (reported; the law runs the recursion)
  Eigen::Index n_x_ = 0;
  double inv_Dd_ = 0.0;
  std::array<double, max_order * max_order> A_{};  // row-major, stride max_order
  std::array<double, max_order> B_{}, Cd_{};
  std::array<double, max_order> x_{};  // inverse-model state x[k]
  std::size_t last_k_ = 0;
};

}  // namespace pmilc::core
