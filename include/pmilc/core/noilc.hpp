// Norm-optimal ILC (NOILC), feedforward only. Trial i+1 minimises
//   J = ‖e_{i+1}‖² + ρ‖u_{i+1}‖² + λ‖u_{i+1} − u_i‖²   (ρ, λ in m²/Pa²: weights against ‖e‖² in m²)
// subject to the lifted prediction e_{i+1} ≈ e_i − G(u_{i+1} − u_i), which gives
//   u_{i+1} = u_i + L(Gᵀe_i − ρu_i),  L = (GᵀG + (ρ+λ)I)⁻¹
//           = P u_i + M e_i,          P = I − ρL,  M = L Gᵀ.
// Since J_{i+1}(u_{i+1}) ≤ J_{i+1}(u_i), ‖e_{i+1}‖² + ρ‖u_{i+1}‖² ≤ ‖e_i‖² + ρ‖u_i‖²
// on the exact model (for ρ = 0: ‖e‖ non-increasing).
// Gᵀ is anticausal, so u_{i+1}[k] needs all of e_i: row k is computed at tick k of
// trial i+1 from the stored trial i (O(N) per tick, ≈ 2N multiply-adds); the trial
// boundary is a buffer swap. Storage: M (and P when ρ > 0) as dense N×N row-major
// matrices, 8·N² bytes each — N ≤ 4000 (≤ 256 MB) is accepted; larger N is refused.
// Construction costs O(N³) (a Cholesky and N solves): seconds at N = 2000.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

struct NoilcWeights {
  double rho = 0.0;     // ρ: input-size penalty [m²/Pa²]
  double lambda = 0.0;  // λ: input-change penalty [m²/Pa²]
};

class Noilc final : public FeedforwardIlcBase {
 public:
  static constexpr std::size_t max_trial_length = 4000;  // two 4000² double matrices = 256 MB

  Noilc(const LiftedModel& model, NoilcWeights w, PdFeedback feedback = {})
      : FeedforwardIlcBase(checked_length(model.trial_length()), model.relative_degree(), 2, feedback, "NOILC"),
        weights_(w) {
    if (!std::isfinite(w.rho) || !std::isfinite(w.lambda) || w.rho < 0.0 || w.lambda < 0.0 || !(w.rho + w.lambda > 0.0))
      throw std::invalid_argument("NOILC: weights must be finite, ρ ≥ 0, λ ≥ 0 and ρ + λ > 0");
    const auto N = static_cast<Eigen::Index>(n_);
    const Eigen::MatrixXd G = model.dense();
    Eigen::MatrixXd H = model.gram();  // GᵀG in O(N²)
    H.diagonal().array() += w.rho + w.lambda;
    const Eigen::LLT<Eigen::MatrixXd> llt(H);
    if (llt.info() != Eigen::Success)
      throw std::invalid_argument("NOILC: GᵀG + (ρ+λ)I is not positive definite numerically (ρ + λ too small for G's scale)");
    M_ = llt.solve(G.transpose());
    if (w.rho > 0.0) P_ = Eigen::MatrixXd::Identity(N, N) - w.rho * llt.solve(Eigen::MatrixXd::Identity(N, N));
    if (!M_.allFinite() || !P_.allFinite()) throw std::invalid_argument("NOILC: learning matrices are not finite");
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::noilc; }
  [[nodiscard]] const NoilcWeights& weights() const noexcept { return weights_; }

 private:
  static std::size_t checked_length(std::size_t n) {
    if (n > max_trial_length)
      throw std::invalid_argument("NOILC: trial length N = " + std::to_string(n) + " exceeds " +
                                  std::to_string(max_trial_length) +
                                  " (dense N×N learning matrices would need > 256 MB)");
    return n;
  }
  [[nodiscard]] double learned_input(std::size_t k) const noexcept override {
    const auto N = static_cast<Eigen::Index>(n_);
    const auto d = static_cast<Eigen::Index>(shift_);
    const auto kk = static_cast<Eigen::Index>(k);
    const auto u_prev = memory_.previous_trial().col(ch_u);
    // Lifted e_i: ticks d … N−1 of the stored trial, then ticks 0 … d−1 of this one (alignment).
    double acc = M_.row(kk).head(N - d).dot(memory_.previous_trial().col(ch_e).segment(d, N - d).transpose());
    if (d > 0) acc += M_.row(kk).tail(d).dot(memory_.current_trial().col(ch_e).head(d).transpose());
    acc += (weights_.rho > 0.0) ? P_.row(kk).dot(u_prev.transpose()) : u_prev(kk);
    return acc;
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  NoilcWeights weights_;
  RowMajor M_;
  RowMajor P_;
};

}  // namespace pmilc::core
