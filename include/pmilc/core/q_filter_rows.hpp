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
// Cost: one exact grid point (3 × (2W+1) multiply-adds; from_gaussian: 3 over the W lag pairs at
// τ̂ = 0, 4 otherwise, by the kernels' symmetry, see use_symmetry) per M ticks, computed in M chunks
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
    len_ = 2 * W_ + 1;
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
    QFilterRows r(std::move(qa), std::move(qb), std::move(qg), N, lead, grid_step);
    r.use_symmetry(q.h0, q.h1, q.h2, q.h3, tau_s);
    return r;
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
    std::array<double, 8> h{};            // symmetric path: Σh0·S, Σh1·D, Σh2·S, Σh3·D, two lanes each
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
    if (s.m != m) s = Slot{m, 0, {}, {}, {}, {}, 0.0, 0.0, 0.0};
    if (s.done < len_) finish(s, kc(m), s.done, len_, e);
    return s;
  }
  // One chunk (⌈(2W+1)/M⌉ taps) of grid point m.
  void advance(std::ptrdiff_t m, const double* e) noexcept {
    Slot& s = slot(m);
    if (s.m != m) s = Slot{m, 0, {}, {}, {}, {}, 0.0, 0.0, 0.0};
    if (s.done == len_) return;
    const std::ptrdiff_t end = std::min(s.done + chunk_, len_);
    if (end == len_) finish(s, kc(m), s.done, end, e);
    else {
      add_taps(s, kc(m), s.done, end, e);
      s.done = end;
    }
  }
  void add_taps(Slot& s, std::ptrdiff_t p, std::ptrdiff_t t0, std::ptrdiff_t t1, const double* e) const noexcept {
    if (sym_) accumulate_symmetric(s, p, t0 + 1, t1 + 1, e);
    else accumulate(s, p, t0, t1, e);
  }
  void finish(Slot& s, std::ptrdiff_t p, std::ptrdiff_t t0, std::ptrdiff_t t1, const double* e) const noexcept {
    add_taps(s, p, t0, t1, e);
    s.done = t1;
    if (!sym_) {
      s.A = total(s.a);
      s.B = total(s.b);
      s.G = total(s.g);
      return;
    }
    const double ep = e[wrap(p)];  // the centre tap j = 0 (odd kernels vanish there)
    const double P0 = s.h[0] + s.h[1], P1 = s.h[2] + s.h[3], P2 = s.h[4] + s.h[5], P3 = s.h[6] + s.h[7];
    const double E2 = h2_0_ * ep + P2;
    s.A = (h0_0_ * ep + P0) + tau_ * P1;  // (h0 + τh1)⋆e
    s.B = P1 + tau_ * E2;                 // (h1 + τh2)⋆e
    s.G = E2 + tau_ * P3;                 // (h2 + τh3)⋆e
  }
  [[nodiscard]] std::ptrdiff_t wrap(std::ptrdiff_t i) const noexcept {
    while (i < 0) i += n_;
    while (i >= n_) i -= n_;
    return i;
  }

  // Symmetric path (from_gaussian): h0, h2 are even and h1, h3 odd in the lag j, so with
  // S_j = e[p−j] + e[p+j] and D_j = e[p−j] − e[p+j] (j = 1 … W) the three sums need Σh0·S, Σh1·D,
  // Σh2·S (and Σh3·D if τ̂ ≠ 0) over W lags instead of three over 2W+1 taps: at τ̂ = 0, 3 instead
  // of 6 multiply-adds per lag pair (plus the S, D add/sub). Lags j, j+1 (j odd) are one SSE2
  // packet; each lane sums its lags in increasing order whatever the chunks, so a grid value has
  // the same bits however its lags were split (same argument as accumulate).
  void use_symmetry(const std::vector<double>& h0, const std::vector<double>& h1, const std::vector<double>& h2,
                    const std::vector<double>& h3, double tau) {
    const auto W = static_cast<std::size_t>(W_);
    if (W == 0 || h0.size() != 2 * W + 1) return;
    for (std::size_t j = 1; j <= W; ++j)  // the symmetry the path relies on, exactly (GaussianKernels builds it so)
      if (h0[W + j] != h0[W - j] || h2[W + j] != h2[W - j] || h1[W + j] != -h1[W - j] || h3[W + j] != -h3[W - j])
        return;
    sym_ = true;
    tau_ = tau;
    h0_0_ = h0[W];
    h2_0_ = h2[W];
    for (std::vector<double>* k : {&k0_, &k1_, &k2_, &k3_}) k->assign(W + 2, 0.0);
    for (std::size_t j = 1; j <= W; ++j) {  // lane order of a packet (j, j+1), j odd: (j+1, j)
      const std::size_t i = (j - 1) / 2 * 2 + ((j - 1) % 2 == 0 ? 1 : 0);
      k0_[i] = h0[W + j];
      k1_[i] = h1[W + j];
      k2_[i] = h2[W + j];
      k3_[i] = h3[W + j];
    }
    len_ = W_;
    chunk_ = ((W_ + M_ - 1) / M_ + 1) / 2 * 2;  // whole packets
  }
  // Lags [j0, j1) of the grid point at kc = p into s.h.
  void accumulate_symmetric(Slot& s, std::ptrdiff_t p, std::ptrdiff_t j0, std::ptrdiff_t j1,
                            const double* e) const noexcept {
    p = wrap(p);
    std::ptrdiff_t a = j0;  // e[p − j], e[p + j]: each side wraps at most once over j ≤ W < N/2
    for (const std::ptrdiff_t cut : {std::min(p + 1, n_ - p), std::max(p + 1, n_ - p)}) {
      if (cut > a && cut < j1) {
        symmetric_run(s, p, a, cut, e);
        a = cut;
      }
    }
    symmetric_run(s, p, a, j1, e);
  }
  void symmetric_run(Slot& s, std::ptrdiff_t p, std::ptrdiff_t ja, std::ptrdiff_t jb, const double* e) const noexcept {
    if (tau_ != 0.0) symmetric_lags<true>(s, e + (ja > p ? p + n_ : p), e + (ja >= n_ - p ? p - n_ : p), ja, jb);
    else symmetric_lags<false>(s, e + (ja > p ? p + n_ : p), e + (ja >= n_ - p ? p - n_ : p), ja, jb);
  }
  // Lags [ja, jb) with e[p − j] = em[−j] and e[p + j] = ep[j] (no wrap inside).
  template <bool Odd3>
  void symmetric_lags(Slot& s, const double* em, const double* ep, std::ptrdiff_t ja, std::ptrdiff_t jb) const noexcept {
    using P = Eigen::Array2d;
    using Map = Eigen::Map<const P>;
    P s0(s.h[0], s.h[1]), s1(s.h[2], s.h[3]), s2(s.h[4], s.h[5]), s3(s.h[6], s.h[7]);
    const double *k0 = k0_.data(), *k1 = k1_.data(), *k2 = k2_.data(), *k3 = k3_.data();
    auto one = [&](std::ptrdiff_t j) noexcept {  // a single lag into its lane (0 added to the other: exact)
      const double S = em[-j] + ep[j], D = em[-j] - ep[j];
      const auto i = static_cast<std::size_t>((j - 1) / 2 * 2 + ((j - 1) % 2 == 0 ? 1 : 0));
      const P mS = (i & 1) ? P(0.0, S) : P(S, 0.0), mD = (i & 1) ? P(0.0, D) : P(D, 0.0);
      const std::size_t i0 = i & ~std::size_t{1};
      s0 += Map(k0 + i0) * mS;
      s1 += Map(k1 + i0) * mD;
      s2 += Map(k2 + i0) * mS;
      if constexpr (Odd3) s3 += Map(k3 + i0) * mD;
    };
    std::ptrdiff_t j = ja;
    if (j < jb && (j - 1) % 2 != 0) one(j++);
    for (; j + 1 < jb; j += 2) {  // lanes (j+1, j)
      const Map m(em - j - 1);
      const P pl = Map(ep + j).reverse();
      const P S = m + pl, D = m - pl;
      const auto i = static_cast<std::size_t>(j - 1);
      s0 += Map(k0 + i) * S;
      s1 += Map(k1 + i) * D;
      s2 += Map(k2 + i) * S;
      if constexpr (Odd3) s3 += Map(k3 + i) * D;
    }
    if (j < jb) one(j);
    s.h = {s0[0], s0[1], s1[0], s1[1], s2[0], s2[1], s3[0], s3[1]};
  }

  std::vector<double> qa_, qb_, qg_;
  std::ptrdiff_t n_;
  int lead_;
  int M_;
  std::ptrdiff_t W_ = 0;
  std::ptrdiff_t chunk_ = 1;
  std::ptrdiff_t len_ = 0;  // taps (generic path: 2W+1) or lags (symmetric: W) per grid point
  bool sym_ = false;        // the symmetric path (from_gaussian)
  double tau_ = 0.0, h0_0_ = 0.0, h2_0_ = 0.0;  // τ̂ [s], h0 and h2 at lag 0
  std::vector<double> k0_, k1_, k2_, k3_;        // h0 … h3 at lags 1 … W, in packet lane order
  std::vector<std::array<double, 4>> weights_;
  std::array<Slot, 5> slots_{};  // points m−1 … m+3 of the current interval m
  std::ptrdiff_t last_k_ = -1;
  std::ptrdiff_t m_ = 0, offset_ = 0;  // interval of last_k_ and its offset in it
  std::ptrdiff_t cur_m_ = kNone;       // interval whose 4 points cur_ holds
  std::array<std::array<double, 3>, 4> cur_{};  // (A, B, G) at points m−1 … m+2
};

}  // namespace pmilc::core
