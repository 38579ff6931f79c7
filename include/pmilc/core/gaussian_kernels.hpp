// The learning row's kernels of the product law (rcilc_sampled.hpp), beside their coarse-grid
// evaluator (q_filter_rows.hpp): the zero-phase Gaussian Q-filter with its first three
// derivatives, and the three combined, reversed kernels of the inverse (1) with the valve lag,
// summed over one window of the previous trial's error with vectorised, fixed-order accumulation.
// Construction allocates; window_sums() is noexcept and allocation-free.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace pmilc::core {

// Zero-phase Gaussian Q-filter and its first three derivatives, sampled at the tick (support ±6σ):
// (Q⋆e)^{(n)}[k] = Σ_j h_n[j]·e[k−j], j = −W…W. Normalised so Σ h0 = 1 (unit DC gain).
struct GaussianKernels {
  int half_width = 0;
  std::vector<double> h0, h1, h2, h3;  // [1], [1/s], [1/s²], [1/s³]
  GaussianKernels() = default;
  GaussianKernels(double sigma_s, double dt_s) {
    if (!(sigma_s > 0.0) || !(dt_s > 0.0)) throw std::invalid_argument("Q-filter: sigma and dt must be > 0");
    const double s = sigma_s / dt_s;  // [ticks]
    half_width = static_cast<int>(std::ceil(6.0 * s));  // ±6σ: the t³·g tail of h3 is ~1e-6 there (±4σ cut h3 by 60 %)
    const auto n = static_cast<std::size_t>(2 * half_width + 1);
    h0.resize(n); h1.resize(n); h2.resize(n); h3.resize(n);
    double sum = 0.0;
    for (int j = -half_width; j <= half_width; ++j) sum += std::exp(-0.5 * j * j / (s * s));
    for (int j = -half_width; j <= half_width; ++j) {
      const double t = j * dt_s, g = std::exp(-0.5 * j * j / (s * s)) / sum, v = sigma_s * sigma_s;
      const auto i = static_cast<std::size_t>(j + half_width);
      h0[i] = g;                                              // analytic derivatives of the Gaussian in t
      h1[i] = -t / v * g;
      h2[i] = (t * t / (v * v) - 1.0 / v) * g;
      h3[i] = (-t * t * t / (v * v * v) + 3.0 * t / (v * v)) * g;
    }
  }
};

// The three window sums of the learning inverse, (1 + τ̂ d/dt)(ë + B̄ ė + K̄ e) on Q⋆e, with τ̂ fixed:
//   A = Σ qa·e (multiplies K̄), B = Σ qb·e (multiplies B̄), G = Σ qg·e,
//   qa = h0 + τ̂h1, qb = h1 + τ̂h2, qg = h2 + τ̂h3, combined once at construction.
// The window runs over e in increasing index, tap t ↔ j = W − t of Σ_j h[j]·e[k−j]: kernels reversed.
class InverseKernels {
 public:
  struct Sums { double a = 0.0, b = 0.0, g = 0.0; };

  InverseKernels() = default;
  InverseKernels(const GaussianKernels& q, double tau_s) {
    const auto L = q.h0.size();
    qa_.resize(L); qb_.resize(L); qg_.resize(L);
    for (std::size_t t = 0; t < L; ++t) {
      const std::size_t i = L - 1 - t;
      qa_[t] = q.h0[i] + tau_s * q.h1[i];  // multiplies K̄
      qb_[t] = q.h1[i] + tau_s * q.h2[i];  // multiplies B̄
      qg_[t] = q.h2[i] + tau_s * q.h3[i];
    }
  }

  // The window e[start … start + L − 1] of a periodic column of N values (L ≤ N), split at the
  // trial end into at most two contiguous runs (no per-tap index wrapping).
  [[nodiscard]] Sums window_sums(const double* e, std::ptrdiff_t start, std::ptrdiff_t N) const noexcept {
    const auto L = static_cast<std::ptrdiff_t>(qa_.size());
    const std::ptrdiff_t run1 = std::min(L, N - start);  // taps before the wrap
    Acc3 acc;
    accumulate(acc, 0, e + start, run1);
    if (run1 < L) accumulate(acc, run1, e, L - run1);  // the window wraps past N−1 to 0
    return {Acc3::sum(acc.a0, acc.a1, acc.ra), Acc3::sum(acc.b0, acc.b1, acc.rb), Acc3::sum(acc.g0, acc.g1, acc.rg)};
  }

 private:
  // The three window sums in one pass over e, with 4 independent partial sums per kernel (lane =
  // tap index mod 4 within the run, held as two Eigen::Array2d = one SSE2 register each on
  // baseline x86-64, no -march): 12 independent add chains instead of 3 latency-bound ones. Every
  // addition's order is fixed by this source (element-wise packet ops do not reorder), so the
  // result is the same bits on any machine and at any alignment.
  struct Acc3 {
    Eigen::Array2d a0 = Eigen::Array2d::Zero(), a1 = a0, b0 = a0, b1 = a0, g0 = a0, g1 = a0;
    double ra = 0.0, rb = 0.0, rg = 0.0;  // taps of the runs' remainders (n mod 4)
    [[nodiscard]] static double sum(const Eigen::Array2d& x, const Eigen::Array2d& y, double r) noexcept {
      return ((x[0] + x[1]) + (y[0] + y[1])) + r;
    }
  };
  void accumulate(Acc3& acc, std::ptrdiff_t tap0, const double* e, std::ptrdiff_t n) const noexcept {
    using P = Eigen::Map<const Eigen::Array2d>;
    const double* qa = qa_.data() + tap0;
    const double* qb = qb_.data() + tap0;
    const double* qg = qg_.data() + tap0;
    std::ptrdiff_t t = 0;
    for (; t + 4 <= n; t += 4) {
      const P e0(e + t), e1(e + t + 2);
      acc.a0 += P(qa + t) * e0; acc.a1 += P(qa + t + 2) * e1;
      acc.b0 += P(qb + t) * e0; acc.b1 += P(qb + t + 2) * e1;
      acc.g0 += P(qg + t) * e0; acc.g1 += P(qg + t + 2) * e1;
    }
    for (; t < n; ++t) {
      acc.ra += qa[t] * e[t];
      acc.rb += qb[t] * e[t];
      acc.rg += qg[t] * e[t];
    }
  }

  std::vector<double> qa_, qb_, qg_;
};

}  // namespace pmilc::core
