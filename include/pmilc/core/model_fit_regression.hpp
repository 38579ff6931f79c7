// The estimator's machinery (model_fit.hpp is the API): the samples aligned to ticks, the
// equation of (1) integrated over short windows, and a linear least-squares solve with the
// parameters' covariance from the residual.
//
// Why windows: (1) integrated over a window [a, b] of ticks needs no acceleration and no
// noisy velocity inside it,
//   M (v_b − v_a) + Σ_k B(P_k)·Δx_k + Σ_k K(P_k)·x̄_k·dt = Σ_k G(P_k)·dt        (1), per tick k
// (Δx_k = x_{k+1} − x_k, x̄_k = (x_k + x_{k+1})/2, P_k held over tick k): linear in the
// coefficients of B, K and G = F − M g − K x0. Position noise enters Σ B Δx only through
// the window's end samples (the sum telescopes), and the end velocities v_a, v_b (a local
// least-squares slope) only multiply the small mass term.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "pmilc/core/model_fit_valve.hpp"

namespace pmilc::core::model_fit_detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The samples aligned to ticks: x[k] is the state at the start of tick k (the sensor's
// delay removed), v[k] a local least-squares slope (NaN where its stencil is not valid).
struct Aligned {
  std::vector<double> x, v;
  std::vector<std::uint8_t> ok;  // x[k] usable
  std::size_t ticks = 0;         // ticks k = 0 … ticks−1 have x[k] and x[k+1]
};

inline Aligned align(std::span<const double> x_m, std::span<const std::uint8_t> valid, int delay_ticks, double dt_s,
                     int half_width_ticks, int smooth_half_width_ticks) {
  Aligned a;
  const auto d = static_cast<std::size_t>(std::max(0, delay_ticks));
  if (x_m.size() < d + 2) return a;
  const std::size_t n = x_m.size() - d;
  a.x.resize(n);
  a.ok.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    a.x[k] = x_m[k + d];
    a.ok[k] = std::isfinite(a.x[k]) && (valid.empty() || valid[k + d] != 0);
  }
  a.ticks = n - 1;
  a.v.assign(n, kNaN);
  const int h = std::max(1, half_width_ticks);
  double den = 0.0;
  for (int j = 1; j <= h; ++j) den += 2.0 * j * j;
  den *= dt_s;
  // Valid-run lengths so that a stencil is checked in O(1).
  std::vector<std::size_t> run(n, 0);  // consecutive ok samples ending at k
  for (std::size_t k = 0; k < n; ++k) run[k] = a.ok[k] ? (k ? run[k - 1] : 0) + 1 : 0;
  for (std::size_t k = static_cast<std::size_t>(h); k + static_cast<std::size_t>(h) < n; ++k) {
    if (run[k + h] < static_cast<std::size_t>(2 * h + 1)) continue;
    double s = 0.0;
    for (int j = 1; j <= h; ++j) s += j * (a.x[k + j] - a.x[k - j]);
    a.v[k] = s / den;
  }
  // Position smoothed by a quadratic Savitzky–Golay filter of ±m samples (no bias up to the
  // cubic term): the window sums' B·Δx telescopes to the end samples, whose noise B·σ would
  // otherwise be as large as the signal. Near gaps and the ends: the raw sample.
  const int m = smooth_half_width_ticks;
  if (m > 0) {
    const double md = m, norm = (2 * md + 1) * (4 * md * md + 4 * md - 3);
    std::vector<double> c(static_cast<std::size_t>(m) + 1);
    for (int j = 0; j <= m; ++j) c[static_cast<std::size_t>(j)] = (3 * (3 * md * md + 3 * md - 1) - 15.0 * j * j) / norm;
    std::vector<double> xs(a.x);
    for (std::size_t k = static_cast<std::size_t>(m); k + static_cast<std::size_t>(m) < n; ++k) {
      if (run[k + m] < static_cast<std::size_t>(2 * m + 1)) continue;
      double s = c[0] * a.x[k];
      for (int j = 1; j <= m; ++j) s += c[static_cast<std::size_t>(j)] * (a.x[k + j] + a.x[k - j]);
      xs[k] = s;
    }
    a.x.swap(xs);
  }
  return a;
}

// A window of ticks [first, first + length); held_back: kept out of the fit.
struct Window {
  std::size_t first = 0;
  bool held_back = false;
};

inline std::vector<Window> make_windows(const Aligned& a, std::size_t length, std::size_t block_windows,
                                        int holdout_every) {
  std::vector<Window> w;
  std::vector<std::size_t> run(a.x.size(), 0);
  for (std::size_t k = 0; k < a.x.size(); ++k) run[k] = a.ok[k] ? (k ? run[k - 1] : 0) + 1 : 0;
  for (std::size_t s = 0; s + length <= a.ticks; s += length) {
    const std::size_t e = s + length;
    if (run[e] < length + 1 || !std::isfinite(a.v[s]) || !std::isfinite(a.v[e])) continue;
    const std::size_t block = s / (length * block_windows);
    w.push_back({s, holdout_every > 1 && block % static_cast<std::size_t>(holdout_every) ==
                                             static_cast<std::size_t>(holdout_every - 1)});
  }
  return w;
}

// Linear least squares A θ ≈ b on the active columns; inactive ones are 0 with NaN variance.
struct LsSolution {
  Eigen::VectorXd theta;
  Eigen::MatrixXd cov;  // σ̂² (AᵀA)⁻¹, σ̂² = RSS / (rows − active)
  double rss = kNaN;
  std::size_t rows = 0, dof = 0;
  bool ok = false;
};

inline LsSolution solve_ls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const std::vector<bool>& active) {
  LsSolution s;
  const Eigen::Index p = A.cols();
  s.theta = Eigen::VectorXd::Zero(p);
  s.cov = Eigen::MatrixXd::Constant(p, p, kNaN);
  std::vector<Eigen::Index> idx;
  for (Eigen::Index j = 0; j < p; ++j)
    if (active[static_cast<std::size_t>(j)]) idx.push_back(j);
  const auto q = static_cast<Eigen::Index>(idx.size());
  s.rows = static_cast<std::size_t>(A.rows());
  if (q == 0 || A.rows() <= q) return s;
  Eigen::MatrixXd As(A.rows(), q);
  Eigen::VectorXd scale(q);
  for (Eigen::Index j = 0; j < q; ++j) {
    const double nrm = A.col(idx[static_cast<std::size_t>(j)]).norm();
    scale(j) = nrm > 0.0 ? 1.0 / nrm : 1.0;
    As.col(j) = A.col(idx[static_cast<std::size_t>(j)]) * scale(j);
  }
  const Eigen::MatrixXd N = As.transpose() * As;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(N);
  if (es.info() != Eigen::Success || !(es.eigenvalues()(0) > 1e-13 * es.eigenvalues()(q - 1))) return s;
  const Eigen::MatrixXd Ninv = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                               es.eigenvectors().transpose();
  const Eigen::VectorXd ts = Ninv * (As.transpose() * b);
  s.rss = (As * ts - b).squaredNorm();
  s.dof = static_cast<std::size_t>(A.rows() - q);
  const double sigma2 = s.rss / static_cast<double>(s.dof);
  for (Eigen::Index i = 0; i < q; ++i) {
    s.theta(idx[static_cast<std::size_t>(i)]) = ts(i) * scale(i);
    for (Eigen::Index j = 0; j < q; ++j)
      s.cov(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(j)]) = sigma2 * Ninv(i, j) * scale(i) * scale(j);
  }
  s.ok = true;
  return s;
}

// 1-D minimisation of f on [lo, hi]: a grid of `points`, then golden section around the best
// point to `tol`. Returns the argmin.
template <class F>
double grid_golden_min(F&& f, double lo, double hi, int points, double tol) {
  if (!(hi > lo)) return lo;
  double best = lo, fbest = f(lo);
  const double step = (hi - lo) / std::max(1, points - 1);
  for (int i = 1; i < points; ++i) {
    const double t = lo + step * i;
    const double ft = f(t);
    if (ft < fbest) { fbest = ft; best = t; }
  }
  double a = std::max(lo, best - step), b = std::min(hi, best + step);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
  while (b - a > tol) {
    if (fc < fd) { b = d; d = c; fd = fc; c = b - g * (b - a); fc = f(c); }
    else { a = c; c = d; fc = fd; d = a + g * (b - a); fd = f(d); }
  }
  const double m = 0.5 * (a + b);
  return f(m) <= fbest ? m : best;
}

// Profile-likelihood 95 % interval of a separable parameter t̂: where RSS(t) ≤ RSS(t̂)·(1 + 3.84/dof)
// (F-test with one parameter), found by stepping out from t̂ and bisecting. Clamped to [lo, hi].
template <class F>
void profile_interval(F&& rss, double t_hat, double rss_min, std::size_t dof, double lo, double hi, double step,
                      double& out_lo, double& out_hi) {
  const double limit = rss_min * (1.0 + 3.84 / static_cast<double>(std::max<std::size_t>(dof, 1)));
  auto side = [&](double dir, double bound) {
    double inside = t_hat, t = t_hat;
    for (int i = 0; i < 60; ++i) {
      t = t_hat + dir * step * std::pow(1.6, i);
      if ((dir > 0 && t >= bound) || (dir < 0 && t <= bound)) { t = bound; if (rss(t) <= limit) return bound; break; }
      if (rss(t) > limit) break;
      inside = t;
    }
    double a = inside, b = t;
    for (int i = 0; i < 30; ++i) {
      const double m = 0.5 * (a + b);
      (rss(m) <= limit ? a : b) = m;
    }
    return a;
  };
  out_lo = side(-1.0, lo);
  out_hi = side(+1.0, hi);
}

}  // namespace pmilc::core::model_fit_detail
