// The former implementations of NOILC and inverse ILC, kept as references for the tests
// (test_noilc, test_inverse_ilc) and as the "old" side of the benchmarks (bench_laws). Not
// used by the product (laws::make_controller builds noilc.hpp / inverse_ilc.hpp).
//   DenseNoilc:            u_{i+1} = P u_i + M e_i, M = (GᵀG + (ρ+λ)I)⁻¹Gᵀ, P = I − ρ(GᵀG + (ρ+λ)I)⁻¹
//                          (Cholesky, O(N³) set-up, 8·N² bytes per matrix, O(N) row per tick).
//   ConvolutionInverseIlc: u_i[k] = u_{i−1}[k] + sΨ Σ_{r≤k} g[k−r] ε[r], g = first column of G⁻¹
//                          (forward substitution O(N²), O(k) row per tick).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <stdexcept>

#include "pmilc/core/inverse_ilc.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc.hpp"

namespace pmilc::core::reference {

class DenseNoilc final : public FeedforwardIlcBase {
 public:
  DenseNoilc(const LiftedModel& model, NoilcWeights w)
      : FeedforwardIlcBase(model.trial_length(), model.relative_degree(), 2, {}, "dense NOILC"), rho_(w.rho) {
    const auto N = static_cast<Eigen::Index>(n_);
    Eigen::MatrixXd H = model.gram();
    H.diagonal().array() += w.rho + w.lambda;
    const Eigen::LLT<Eigen::MatrixXd> llt(H);
    if (llt.info() != Eigen::Success) throw std::invalid_argument("dense NOILC: GᵀG + (ρ+λ)I not positive definite");
    M_ = llt.solve(model.dense().transpose());
    P_ = Eigen::MatrixXd::Identity(N, N) - w.rho * llt.solve(Eigen::MatrixXd::Identity(N, N));
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::noilc; }
  // The whole update from trial i's u and lifted ε.
  [[nodiscard]] Eigen::VectorXd next(const Eigen::VectorXd& u, const Eigen::VectorXd& eps) const {
    return P_ * u + M_ * eps;
  }

 private:
  [[nodiscard]] double learned_input(std::size_t k) const noexcept override {
    const auto N = static_cast<Eigen::Index>(n_), d = static_cast<Eigen::Index>(shift_), kk = static_cast<Eigen::Index>(k);
    double acc = M_.row(kk).head(N - d).dot(memory_.previous_trial().col(ch_e).segment(d, N - d).transpose());
    if (d > 0) acc += M_.row(kk).tail(d).dot(memory_.current_trial().col(ch_e).head(d).transpose());
    return acc + ((rho_ > 0.0) ? P_.row(kk).dot(memory_.previous_trial().col(ch_u).transpose()) : memory_.previous(k, ch_u));
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  double rho_;
  RowMajor M_, P_;
};

class ConvolutionInverseIlc final : public FeedforwardIlcBase {
 public:
  ConvolutionInverseIlc(const LiftedModel& model, InverseIlcOptions opt = {})
      : FeedforwardIlcBase(model.trial_length(), model.relative_degree(), 2, {}, "convolution inverse ILC"),
        psi_signed_((opt.sign == LearningSign::error ? 1.0 : -1.0) * opt.Psi),
        ginv_rev_(model.inverse_markov().reverse()) {}
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::inverse_ilc; }

 private:
  [[nodiscard]] double learned_input(std::size_t k) const noexcept override {
    const auto N = static_cast<Eigen::Index>(n_), d = static_cast<Eigen::Index>(shift_), kk = static_cast<Eigen::Index>(k);
    const Eigen::Index a = std::min(kk + 1, N - d);
    double acc = ginv_rev_.segment(N - 1 - kk, a).dot(memory_.previous_trial().col(ch_e).segment(d, a));
    if (kk >= N - d) {
      const Eigen::Index b = kk - (N - d) + 1;
      acc += ginv_rev_.segment(N - 1 - kk + (N - d), b).dot(memory_.current_trial().col(ch_e).head(b));
    }
    return memory_.previous(k, ch_u) + psi_signed_ * acc;
  }
  double psi_signed_;
  Eigen::VectorXd ginv_rev_;
};

}  // namespace pmilc::core::reference
