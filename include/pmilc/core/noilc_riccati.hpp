// The model-only half of norm-optimal ILC and the O(n²) step of each of its two sweeps, shared
// by the per-tick law (noilc.hpp, blocked costate sweep) and the batch law (ilc/batch_ilc.hpp,
// one whole sweep). Derivation and symbols: noilc.hpp. Over a lifted trial of L ticks, with the
// realisation x[r+1] = A x + B Δ, ŷ[r] = Cd x + Dd Δ, x[0] = 0 (lifted_model.hpp):
//   q_r = Dd² + ρ + λ + BᵀP_{r+1}B,  K_r = (Dd Cd + BᵀP_{r+1}A)/q_r,  Acl_r = A − B K_r,
//   P_r = CdᵀCd + AᵀP_{r+1}A − q_r K_rᵀK_r,  P_L = 0                        (construction)
//   s_r = Acl_rᵀ s_{r+1} + w_r,  w_r = Ce_rᵀ ε[r] + ρ K_rᵀ u[r],  Ce_r = Cd − Dd K_r   (costate)
//   Δ[r] = −K_r x[r] + (Dd ε[r] − ρ u[r] + Bᵀ s_{r+1})/q_r,  x[r+1] = A x[r] + B Δ[r].
// Any model order n (run time); construction O(L n³) and allocates, the steps do not.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

struct NoilcWeights {
  double rho = 0.0;     // ρ: input-size penalty [m²/Pa²] (the library: [output²/input²])
  double lambda = 0.0;  // λ: input-change penalty [m²/Pa²]
};

class NoilcRiccati {
 public:
  NoilcRiccati() = default;
  // Throws std::invalid_argument on bad weights or a non-finite recursion; `who` names the law.
  NoilcRiccati(const LiftedModel::Realisation& r, NoilcWeights w, std::size_t trial_length, const char* who)
      : L_(trial_length), nx_(static_cast<std::size_t>(r.A.rows())), rho_(w.rho), Dd_(r.Dd) {
    if (!std::isfinite(w.rho) || !std::isfinite(w.lambda) || w.rho < 0.0 || w.lambda < 0.0 || !(w.rho + w.lambda > 0.0))
      throw std::invalid_argument(std::string(who) + ": weights must be finite, ρ ≥ 0, λ ≥ 0 and ρ + λ > 0");
    const auto n = static_cast<Eigen::Index>(nx_);
    A_.assign(nx_ * nx_, 0.0);
    B_.assign(nx_, 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      B_[static_cast<std::size_t>(i)] = r.B(i);
      for (Eigen::Index j = 0; j < n; ++j) A_[static_cast<std::size_t>(i * n + j)] = r.A(i, j);
    }
    K_.assign(L_ * nx_, 0.0);
    Ce_.assign(L_ * nx_, 0.0);
    Acl_.assign(L_ * nx_ * nx_, 0.0);
    invq_.assign(L_, 0.0);
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t k = L_; k-- > 0;) {
      const Eigen::VectorXd PB = P * r.B;
      const double q = r.Dd * r.Dd + w.rho + w.lambda + r.B.dot(PB);
      const Eigen::RowVectorXd K = (r.Dd * r.Cd + PB.transpose() * r.A) / q;
      const Eigen::MatrixXd Acl = r.A - r.B * K;
      P = r.Cd.transpose() * r.Cd + r.A.transpose() * P * r.A - q * K.transpose() * K;
      P = 0.5 * (P + P.transpose()).eval();
      if (!P.allFinite() || !K.allFinite() || !(q > 0.0))
        throw std::invalid_argument(std::string(who) +
                                    ": the Riccati recursion is not finite (model scale against ρ + λ?)");
      invq_[k] = 1.0 / q;
      for (Eigen::Index i = 0; i < n; ++i) {
        K_[k * nx_ + static_cast<std::size_t>(i)] = K(i);
        Ce_[k * nx_ + static_cast<std::size_t>(i)] = r.Cd(i) - r.Dd * K(i);
        for (Eigen::Index j = 0; j < n; ++j)
          Acl_[(k * nx_ + static_cast<std::size_t>(i)) * nx_ + static_cast<std::size_t>(j)] = Acl(i, j);
      }
    }
  }

  [[nodiscard]] std::size_t trial_length() const noexcept { return L_; }
  [[nodiscard]] std::size_t order() const noexcept { return nx_; }
  [[nodiscard]] double rho() const noexcept { return rho_; }
  [[nodiscard]] const double* K(std::size_t r) const noexcept { return K_.data() + r * nx_; }
  [[nodiscard]] const double* Ce(std::size_t r) const noexcept { return Ce_.data() + r * nx_; }
  [[nodiscard]] const double* Acl(std::size_t r) const noexcept { return Acl_.data() + r * nx_ * nx_; }

  // s_r = Acl_rᵀ s_{r+1} + w_r (s, s_next: n each).
  void costate_step(std::size_t r, double eps, double u, const double* s_next, double* s) const noexcept {
    const double ru = rho_ * u;
    const double* M = Acl(r);
    const double* K = this->K(r);
    const double* Ce = this->Ce(r);
    for (std::size_t i = 0; i < nx_; ++i) {
      double t = Ce[i] * eps + K[i] * ru;  // w_r
      for (std::size_t c = 0; c < nx_; ++c) t += M[c * nx_ + i] * s_next[c];
      s[i] = t;
    }
  }
  // Δ[r], and x ← x[r+1] (x, scratch: n each; scratch is overwritten).
  double delta_step(std::size_t r, double eps, double u, const double* s_next, double* x,
                    double* scratch) const noexcept {
    const double* K = this->K(r);
    double fb = 0.0, bs = 0.0;
    for (std::size_t i = 0; i < nx_; ++i) {
      fb += K[i] * x[i];
      bs += B_[i] * s_next[i];
    }
    const double d = -fb + (Dd_ * eps - rho_ * u + bs) * invq_[r];
    for (std::size_t i = 0; i < nx_; ++i) {
      double t = B_[i] * d;
      for (std::size_t c = 0; c < nx_; ++c) t += A_[i * nx_ + c] * x[c];
      scratch[i] = t;
    }
    for (std::size_t i = 0; i < nx_; ++i) x[i] = scratch[i];
    return d;
  }

 private:
  std::size_t L_ = 0, nx_ = 0;
  double rho_ = 0.0, Dd_ = 0.0;
  std::vector<double> A_, B_;                // realisation A (row-major), B
  std::vector<double> K_, Ce_, Acl_, invq_;  // per tick r: K_r (n), Ce_r (n), Acl_r (n×n), 1/q_r
};

}  // namespace pmilc::core
