// v = G⁻¹ε sample by sample: the lifted model's inverse (lifted_model.hpp, realisation(), x[0] = 0)
// run forward, the input that makes the model output ε:
//   v[k] = (ε[k] − Cd x[k]) / Dd,   x[k+1] = A x[k] + B v[k]
// O(n²) per sample for any model order n (run time). Shared by the per-tick inverse ILC (47)
// (inverse_ilc.hpp) and the batch one (ilc/batch_ilc.hpp). Construction allocates; reset() and
// step() do not. Bounded only if the sampled zeros lie inside the unit circle (minimum phase).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

class LiftedInverse {
 public:
  LiftedInverse() = default;
  explicit LiftedInverse(const LiftedModel::Realisation& r)
      : n_(static_cast<std::size_t>(r.A.rows())), inv_Dd_(1.0 / r.Dd), A_(n_ * n_), B_(n_), Cd_(n_), x_(n_, 0.0),
        next_(n_, 0.0) {
    for (std::size_t i = 0; i < n_; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      B_[i] = r.B(ii);
      Cd_[i] = r.Cd(ii);
      for (std::size_t j = 0; j < n_; ++j) A_[i * n_ + j] = r.A(ii, static_cast<Eigen::Index>(j));
    }
  }
  [[nodiscard]] std::size_t order() const noexcept { return n_; }
  void reset() noexcept {
    for (double& v : x_) v = 0.0;
  }
  // v[k] for ε[k], then x ← x[k+1].
  double step(double eps) noexcept {
    double y = 0.0;
    for (std::size_t i = 0; i < n_; ++i) y += Cd_[i] * x_[i];
    const double v = (eps - y) * inv_Dd_;
    for (std::size_t i = 0; i < n_; ++i) {
      double a = B_[i] * v;
      for (std::size_t j = 0; j < n_; ++j) a += A_[i * n_ + j] * x_[j];
      next_[i] = a;
    }
    x_.swap(next_);  // pointer swap: no allocation
    return v;
  }

 private:
  std::size_t n_ = 0;
  double inv_Dd_ = 0.0;
  std::vector<double> A_, B_, Cd_;  // A row-major
  std::vector<double> x_, next_;    // x[k], and x[k+1] while it is formed
};

}  // namespace pmilc::core
