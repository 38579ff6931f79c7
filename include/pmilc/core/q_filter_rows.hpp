// Coarse-grid evaluation of SampledRcilc's learning row (rcilc_sampled.hpp, inverse_of_error):
//   r_k = (K̄_k·A(kc) + B̄_k·B(kc) + G(kc))·(1/c_k),  kc = k + lead,
//   A(p) = Σ_t qa[t]·e[(p − W + t) mod N]  (likewise B with qb, G with qg), t = 0 … 2W,
// where e is the previous trial's z1 column and qa, qb, qg the three combined, reversed
// Gaussian-derivative kernels (σ = q_sigma_s). A, B, G are Gaussian-smoothed, so they are
// band-limited whatever e is: they are evaluated exactly (all 2W+1 taps) only on the grid
// k = m·M and interpolated between grid points with the 4-point (cubic Lagrange) rule. The
// worst-case error over every |e| ≤ E is E·‖k_exact − Σ_j w_j k_j‖₁, which
// test_q_filter_rows computes for the kernels (≈ 1.8e-6 m position-equivalent for |e| ≤ 10 mm
// at σ = 50 ms, M = 5).
//
// Cost: one exact grid point (3 × (2W+1) multiply-adds) per M ticks, computed in M chunks
// during the interval before it is needed (the lead is inside kc, so "ahead of need"
// includes it), plus 12 multiply-adds of interpolation per tick. At a trial start (k not
// following the last k: a new trial, a jump) the four points of the first interval are
// computed in that tick (4 rows, ≈ 1 µs at σ = 50 ms), since they read data the trial
// boundary has just completed.
//
// Cache validity: grid values depend on e only. A new trial (k ≤ the last k) invalidates them
// automatically; anything that rewrites the previous-trial column while k keeps increasing
// (a restore of previous_trial_mutable() by resume/replay mid-trial) must call invalidate().
// Allocation-free after construction; evaluate() is noexcept and needs k in order only for
// speed (any k is correct).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace pmilc::core {

class QFilterRows {
 public:
  // qa, qb, qg: 2W+1 taps each (reversed, as SampledRcilc stores them); N ≥ 2W+1 ticks per
  // trial; lead [ticks]; grid step M ≥ 1 ticks (M = 1: every row exact).
  QFilterRows(std::vector<double> qa, std::vector<double> qb, std::vector<double> qg, std::size_t N, int lead,
              int grid_step)
      : qa_(std::move(qa)), qb_(std::move(qb)), qg_(std::move(qg)), n_(static_cast<std::ptrdiff_t>(N)),
        lead_(lead), M_(grid_step) {
    const std::size_t L = qa_.size();
    if (L == 0 || L % 2 == 0 || qb_.size() != L || qg_.size() != L)
      throw std::invalid_argument("Q-filter rows: three kernels of the same odd length 2W+1 needed");
    if (N < L) throw std::invalid_argument("Q-filter rows: trial length N must be ≥ the kernel length 2W+1");
    if (grid_step < 1 || static_cast<std::size_t>(grid_step) > N)
      throw std::invalid_argument("Q-filter rows: grid step M must be 1 … N ticks");
    W_ = static_cast<std::ptrdiff_t>(L / 2);
    chunk_ = ((static_cast<std::ptrdiff_t>(L) + M_ - 1) / M_ + 3) / 4 * 4;  // whole packets: no peeling
    weights_.resize(static_cast<std::size_t>(M_));
    for (int i = 0; i < M_; ++i) {  // Lagrange weights of the points −1, 0, 1, 2 at u = i/M
      const double u = static_cast<double>(i) / M_;
      weights_[static_cast<std::size_t>(i)] = {-u * (u - 1.0) * (u - 2.0) / 6.0, (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0,
                                               -(u + 1.0) * u * (u - 2.0) / 2.0, (u + 1.0) * u * (u - 1.0) / 6.0};
    }
  }

  // From Gaussian kernels h0…h3 (GaussianKernels of rcilc_sampled.hpp) and τ̂ [s], combined and
  // reversed exactly as SampledRcilc::combine_kernels does (qa = h0 + τ̂h1, qb = h1 + τ̂h2,
  // qg = h2 + τ̂h3).
  template <typename Kernels>
  [[nodiscard]] static QFilterRows from_gaussian(const Kernels& q, double tau_s, std::size_t N, int lead,
                                                 int grid_step) {
    const std::size_t L = q.h0.size();
    std::vector<double> qa(L), qb(L), qg(L);
    for (std::size_t t = 0; t < L; ++t) {
      const std::size_t i = L - 1 - t;
      qa[t] = q.h0[i] + tau_s * q.h1[i];
      qb[t] = q.h1[i] + tau_s * q.h2[i];
      qg[t] = q.h2[i] + tau_s * q.h3[i];
    }
    return QFilterRows(std::move(qa), std::move(qb), std::move(qg), N, lead, grid_step);
  }
  [[nodiscard]] const std::vector<double>& kernel_a() const noexcept { return qa_; }
  [[nodiscard]] const std::vector<double>& kernel_b() const noexcept { return qb_; }
  [[nodiscard]] const std::vector<double>& kernel_g() const noexcept { return qg_; }

  // The grid step for a kernel of σ [ticks]: M = ⌊σ/10⌋ (≥ 1). The interpolation error scales
  // as (M/σ)⁴; at σ = 50 ticks (M = 5) its worst case over every |e| ≤ 10 mm is ≈ 1.8e-6 m
  // position-equivalent (a fifth of the sensor's 0.01 mm), on a smooth error ≈ 6e-8 m
  // (test_q_filter_rows); M = 4 would give 7.7e-7 m at 3.0× instead of 3.3× less work.
  [[nodiscard]] static int grid_step_for(double sigma_ticks) noexcept {
    return std::max(1, static_cast<int>(sigma_ticks / 10.0));
  }

  // Forget every grid value (the previous-trial column was rewritten).
  void invalidate() noexcept {
    for (Slot& s : slots_) s.m = kNone;
    last_k_ = -1;
    cur_m_ = kNone;
  }

  // r_k for phase k (0 … N−1) from the previous-trial column e (N samples).
  [[nodiscard]] double evaluate(std::size_t k, const double* e, double Kbar, double Bbar, double inv_c) noexcept {
    const auto kk = static_cast<std::ptrdiff_t>(k);
    bool new_interval = true;
    if (kk == last_k_ + 1 && last_k_ >= 0) {  // the usual next tick: no division
      new_interval = ++offset_ == M_;
      if (new_interval) {
        offset_ = 0;
        ++m_;
      }
    } else {
      if (kk <= last_k_) invalidate();  // a new trial (or a jump back): grid values are of another e
      m_ = kk / M_;
      offset_ = kk - m_ * M_;
    }
    last_k_ = kk;
    if (new_interval || cur_m_ != m_) {  // the interval's 4 points, completed if need be
      for (std::ptrdiff_t j = 0; j < 4; ++j) {
        const Slot& s = point(m_ - 1 + j, e);
        cur_[static_cast<std::size_t>(j)] = {s.A, s.B, s.G};
      }
      cur_m_ = m_;
    }
    const std::array<double, 4>& w = weights_[static_cast<std::size_t>(offset_)];
    double A = 0.0, B = 0.0, G = 0.0;
    for (std::size_t j = 0; j < 4; ++j) {
      A += w[j] * cur_[j][0];
      B += w[j] * cur_[j][1];
      G += w[j] * cur_[j][2];
    }
    advance(m_ + 3, e);  // the point the next interval needs last: one chunk per tick
    return (Kbar * A + Bbar * B + G) * inv_c;
  }

  // The exact sums (A, B, G) at kc = p (all taps; the reference the grid is evaluated with).
  [[nodiscard]] std::array<double, 3> exact_sums(std::ptrdiff_t p, const double* e) const noexcept {
    Slot s;
    accumulate(s, p, 0, 2 * W_ + 1, e);
    return {total(s.a), total(s.b), total(s.g)};
  }
  [[nodiscard]] int grid_step() const noexcept { return M_; }

 private:
  static constexpr std::ptrdiff_t kNone = std::numeric_limits<std::ptrdiff_t>::min();
  struct Slot {
    std::ptrdiff_t m = kNone;  // grid index held (kNone: empty)
    std::ptrdiff_t done = 0;   // taps accumulated so far (complete at 2W+1)
    std::array<double, 4> a{}, b{}, g{};  // partial sums, lane = tap index mod 4
    double A = 0.0, B = 0.0, G = 0.0;     // totals, set when done
  };

  // Taps [t0, t1) of the window at kc = p into s: 4 partial sums per kernel, lane = tap index
  // mod 4, as two Eigen::Array2d (SSE2) per kernel; each lane sums in increasing tap order
  // (element-wise packet ops do not reorder), so a grid value has the same bits however its
  // taps were split into chunks, on any machine and alignment (Map is unaligned).
  void accumulate(Slot& s, std::ptrdiff_t p, std::ptrdiff_t t0, std::ptrdiff_t t1, const double* e) const noexcept {
    std::ptrdiff_t i = p - W_ + t0;  // e index of tap t0: |p| < 2N, so two wraps at most (no division)
    while (i < 0) i += n_;
    while (i >= n_) i -= n_;
    using P = Eigen::Array2d;  // one SSE2 register on baseline x86-64: lanes (0,1) and (2,3)
    using Map = Eigen::Map<const P>;
    P a01(s.a[0], s.a[1]), a23(s.a[2], s.a[3]), b01(s.b[0], s.b[1]), b23(s.b[2], s.b[3]), g01(s.g[0], s.g[1]),
        g23(s.g[2], s.g[3]);
    const double *qa = qa_.data(), *qb = qb_.data(), *qg = qg_.data();
    auto one = [&](std::ptrdiff_t t, const double* ev) noexcept {  // a single tap into its lane
      const double v = ev[t];
      const std::ptrdiff_t l = t & 3;
      P& a = l < 2 ? a01 : a23;
      P& b = l < 2 ? b01 : b23;
      P& g = l < 2 ? g01 : g23;
      a[l & 1] += qa[t] * v;
      b[l & 1] += qb[t] * v;
      g[l & 1] += qg[t] * v;
    };
    for (std::ptrdiff_t t = t0; t < t1;) {
      const std::ptrdiff_t end = t + std::min(t1 - t, n_ - i);  // contiguous in e until the wrap
      const double* ev = e + (i - t);                           // ev[t] = e[index of tap t]
      for (; t < end && (t & 3) != 0; ++t) one(t, ev);
      for (; t + 4 <= end; t += 4) {
        const Map e01(ev + t), e23(ev + t + 2);
        a01 += Map(qa + t) * e01; a23 += Map(qa + t + 2) * e23;
        b01 += Map(qb + t) * e01; b23 += Map(qb + t + 2) * e23;
        g01 += Map(qg + t) * e01; g23 += Map(qg + t + 2) * e23;
      }
      for (; t < end; ++t) one(t, ev);
      i = 0;
    }
    s.a = {a01[0], a01[1], a23[0], a23[1]};
    s.b = {b01[0], b01[1], b23[0], b23[1]};
    s.g = {g01[0], g01[1], g23[0], g23[1]};
  }
  [[nodiscard]] static double total(const std::array<double, 4>& x) noexcept { return (x[0] + x[1]) + (x[2] + x[3]); }
  [[nodiscard]] std::ptrdiff_t kc(std::ptrdiff_t m) const noexcept { return m * M_ + lead_; }
  Slot& slot(std::ptrdiff_t m) noexcept { return slots_[static_cast<std::size_t>(((m % 5) + 5) % 5)]; }

  // Grid point m, completed now if the spread work has not finished it.
  const Slot& point(std::ptrdiff_t m, const double* e) noexcept {
    Slot& s = slot(m);
    if (s.m != m) s = Slot{m, 0, {}, {}, {}, 0.0, 0.0, 0.0};
    if (s.done < 2 * W_ + 1) finish(s, kc(m), s.done, 2 * W_ + 1, e);
    return s;
  }
  // One chunk (⌈(2W+1)/M⌉ taps) of grid point m.
  void advance(std::ptrdiff_t m, const double* e) noexcept {
    Slot& s = slot(m);
    if (s.m != m) s = Slot{m, 0, {}, {}, {}, 0.0, 0.0, 0.0};
    if (s.done == 2 * W_ + 1) return;
    const std::ptrdiff_t end = std::min(s.done + chunk_, 2 * W_ + 1);
    if (end == 2 * W_ + 1) finish(s, kc(m), s.done, end, e);
    else {
      accumulate(s, kc(m), s.done, end, e);
      s.done = end;
    }
  }
  void finish(Slot& s, std::ptrdiff_t p, std::ptrdiff_t t0, std::ptrdiff_t t1, const double* e) const noexcept {
    accumulate(s, p, t0, t1, e);
    s.done = t1;
    s.A = total(s.a);
    s.B = total(s.b);
    s.G = total(s.g);
  }

  std::vector<double> qa_, qb_, qg_;
  std::ptrdiff_t n_;
  int lead_;
  int M_;
  std::ptrdiff_t W_ = 0;
  std::ptrdiff_t chunk_ = 1;
  std::vector<std::array<double, 4>> weights_;
  std::array<Slot, 5> slots_{};  // points m−1 … m+3 of the current interval m
  std::ptrdiff_t last_k_ = -1;
  std::ptrdiff_t m_ = 0, offset_ = 0;  // interval of last_k_ and its offset in it
  std::ptrdiff_t cur_m_ = kNone;       // interval whose 4 points cur_ holds
  std::array<std::array<double, 3>, 4> cur_{};  // (A, B, G) at points m−1 … m+2
};

}  // namespace pmilc::core
