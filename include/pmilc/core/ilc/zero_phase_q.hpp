// Zero-phase Q filter of the batch ILC laws (batch_ilc.hpp): u ← Q u with a symmetric FIR kernel
//   (Q u)[k] = Σ_{j=−W…W} q[j]·u[k+j],  q[−j] = q[j]   (no phase shift: no delay of the learned input)
// over one trial of N samples. Outside the trial u is taken as
//   periodic: u[k ± N] = u[k] — trials back to back (alignment), the daemon's SampledRcilc Q;
//   zero:     u = 0        — each trial starts from rest (what a forward–backward IIR filter
//             started from zero state, as IterativeLearningControl2.jl's filtfilt does, assumes).
// The sums are QFilterRows' (q_filter_rows.hpp, grid step 1: every row exact) on a copy of u
// padded with W samples each side, so either extension is a fill of the padding.
// Construction allocates; apply() does not.
#pragma once

#include <cmath>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/core/q_filter_rows.hpp"

namespace pmilc::core::ilc {

enum class QBoundary { periodic, zero };

class ZeroPhaseQ {
 public:
  ZeroPhaseQ() = default;  // no filter (enabled() false; apply() must not be called)
  // taps: q[−W … W] (odd count 2W+1, symmetric, finite; W < N). Q passes a constant (away from
  // a zero boundary) unchanged only if the taps sum to 1: gaussian_taps() do.
  ZeroPhaseQ(std::vector<double> taps, std::size_t trial_length, QBoundary boundary)
      : n_(trial_length), boundary_(boundary) {
    const std::size_t L = taps.size();
    if (L % 2 == 0) throw std::invalid_argument("zero-phase Q: an odd number 2W+1 of taps needed");
    W_ = L / 2;
    if (W_ >= trial_length)
      throw std::invalid_argument("zero-phase Q: half-width W = " + std::to_string(W_) +
                                  " must be < the trial length N = " + std::to_string(trial_length));
    for (std::size_t j = 0; j < L; ++j) {
      if (!std::isfinite(taps[j])) throw std::invalid_argument("zero-phase Q: taps must be finite");
      if (taps[j] != taps[L - 1 - j]) throw std::invalid_argument("zero-phase Q: taps must be symmetric, q[−j] = q[j]");
    }
    pad_.assign(n_ + 2 * W_, 0.0);
    std::vector<double> none(L, 0.0);
    rows_.emplace(std::move(taps), none, none, pad_.size(), 0, 1);
  }

  // Gaussian kernel of standard deviation σ [samples] (> 0), W = ⌈4σ⌉, normalised to sum 1; the
  // filter's gain is exp(−(ωσ)²/2) at ω rad/sample.
  [[nodiscard]] static std::vector<double> gaussian_taps(double sigma_samples) {
    if (!(sigma_samples > 0.0) || !std::isfinite(sigma_samples))
      throw std::invalid_argument("zero-phase Q: Gaussian σ must be finite and > 0 samples");
    const auto W = static_cast<std::size_t>(std::ceil(4.0 * sigma_samples));
    std::vector<double> q(2 * W + 1);
    double sum = 0.0;
    for (std::size_t j = 0; j <= W; ++j) {
      const double x = static_cast<double>(j) / sigma_samples;
      q[W + j] = q[W - j] = std::exp(-0.5 * x * x);
      sum += j == 0 ? q[W] : 2.0 * q[W + j];
    }
    for (double& v : q) v /= sum;
    return q;
  }

  [[nodiscard]] bool enabled() const noexcept { return rows_.has_value(); }
  [[nodiscard]] std::size_t half_width() const noexcept { return W_; }

  // out = Q in (N samples each; out may be in). Only when enabled().
  void apply(const double* in, double* out) noexcept {
    if (!rows_) return;
    for (std::size_t k = 0; k < n_; ++k) pad_[W_ + k] = in[k];
    for (std::size_t j = 0; j < W_; ++j) {  // W < N: one wrap at most
      pad_[j] = boundary_ == QBoundary::periodic ? in[n_ - W_ + j] : 0.0;
      pad_[W_ + n_ + j] = boundary_ == QBoundary::periodic ? in[j] : 0.0;
    }
    rows_->invalidate();  // new data under the same indices
    for (std::size_t k = 0; k < n_; ++k) out[k] = rows_->evaluate(W_ + k, pad_.data(), 1.0, 0.0, 1.0);
  }

 private:
  std::size_t n_ = 0, W_ = 0;
  QBoundary boundary_ = QBoundary::periodic;
  std::optional<QFilterRows> rows_;  // kernels (q, 0, 0): evaluate() returns 1·(q⋆u) + 0 + 0
  std::vector<double> pad_;          // u with W samples of extension each side
};

}  // namespace pmilc::core::ilc
