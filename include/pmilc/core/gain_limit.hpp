// Sampled-loop gain limit: the largest feedback gain the 1 kHz loop tolerates.
//
// The paper's barrier feedback (16a)/(16b) is a continuous-time law whose effective
// gain p·cos⁻²(π z2²/(2kb2²)) grows without bound near the barrier. A sampled loop
// cannot follow it there: past some gain the closed discrete loop has an eigenvalue
// outside the unit circle and the barrier is left within a few ticks. This header
// computes that gain from a LOCAL linear model of (1) (worst branch chosen by the
// caller), the tick, the valve lag, the sensor delay and the velocity estimator.
//
// The loop (one tick: sensor delay, estimator, u = −kv·(x̂2 + r·x̂1), ZOH, valve lag, plant) is the
// linear ξ[k+1] = Φ(kv)·ξ[k] of loop_model.hpp. It is stable iff the
// spectral radius ρ(Φ) < 1. The limit kv* is the first kv on a geometric scan at
// which ρ ≥ 1, refined by bisection (ρ need not be monotone in kv: taking the FIRST
// crossing keeps [0, kv*) stable at every scanned point).
// Configure-time only (allocates, uses Eigen's eigen-solver through numerics.hpp): never per tick.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>  // determinant() of the 2×2 estimator block (fixed size: cheap)
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/core/loop_model.hpp"

namespace pmilc::core {

struct GainLimit {
  double kv_max = 0.0;        // largest stable kv [Pa/(m/s)] (first crossing of ρ = 1)
  double rho_at_zero = 0.0;   // ρ(Φ(0)): the open loop (must be < 1)
  bool bounded = true;        // false: still stable at kv_search_max (kv_max = that value)
};

namespace detail {
inline void check_gain_limit_input(const LoopPlant& pl, const LoopTiming& t, double r) {
  if (!(t.dt_s > 0.0) || !(pl.c > 0.0) || !std::isfinite(pl.Kbar) || !std::isfinite(pl.Bbar) || !(r >= 0.0))
    throw std::invalid_argument("gain limit: need dt > 0, input gain c > 0, finite K̄, B̄ and r >= 0");
}
// The search both velocity_gain_limit forms share: a geometric scan from a gain far below any PM
// loop's limit (loop gain c·kv ≈ 1e-6·dt⁻¹), then bisection of the first unstable step.
// stable(kv, ok, m): ok[i] = kv[i] is stable, i < m ≤ W. With W ≥ 3 the scan tests W points per
// call and the bisection two levels per call (its mid and both quarter points: the same points
// and decisions as one level at a time, so the same answer); W independent Schur–Cohn tests
// interleave (each one is a chain of dependent divisions). stable_below: every kv below it is known
// stable (the scan's points there are not tested: the same sequence of points, the same answer).
template <int W, typename Stable>
void first_crossing(GainLimit& g, double lo, double kv_search_max, double rel_tol, Stable&& stable,
                    double stable_below = 0.0) {
  static_assert(W == 1 || W >= 3, "first_crossing: one test, or a mid and two quarter points");
  std::array<double, W> kv{};
  std::array<bool, W> ok{};
  double hi = lo;
  while (hi < kv_search_max && std::min(hi * 1.25, kv_search_max) < stable_below)
    lo = hi = std::min(hi * 1.25, kv_search_max);
  for (bool crossed = false; !crossed && hi < kv_search_max;) {
    int m = 0;
    for (double h = hi; m < W && h < kv_search_max; ++m) kv[static_cast<std::size_t>(m)] = h = std::min(h * 1.25, kv_search_max);
    stable(kv.data(), ok.data(), m);
    for (std::size_t i = 0; i < static_cast<std::size_t>(m) && !crossed; ++i) {
      hi = kv[i];
      crossed = !ok[i];
      if (!crossed) lo = hi;
    }
  }
  if (lo >= kv_search_max) {
    g.kv_max = kv_search_max;
    g.bounded = false;
    return;
  }
  while (hi - lo > rel_tol * hi) {
    const double mid = 0.5 * (lo + hi);
    kv[0] = mid;
    if constexpr (W == 1) {
      stable(kv.data(), ok.data(), 1);
      (ok[0] ? lo : hi) = mid;
    } else {
      kv[1] = 0.5 * (lo + mid);
      kv[2] = 0.5 * (mid + hi);
      stable(kv.data(), ok.data(), 3);
      (ok[0] ? lo : hi) = mid;
      if (hi - lo > rel_tol * hi) (ok[ok[0] ? 2 : 1] ? lo : hi) = kv[ok[0] ? 2 : 1];  // = 0.5·(lo + hi) now
    }
  }
  g.kv_max = lo;
}
}  // namespace detail

// kv* with an eigenvalue solve of Φ(kv) at every tested gain (≈ 80 per limit): the reference
// velocity_gain_limit is checked against (test_gain_limit, test_rcilc_sampled). Throws if the open
// loop is not stable. rel_tol: relative width of the final bisection bracket.
[[nodiscard]] inline GainLimit velocity_gain_limit_by_eigenvalues(const LoopPlant& pl, const LoopTiming& t,
                                                                  const LoopEstimator& est, double r,
                                                                  double kv_search_max = 1e12, double rel_tol = 1e-6) {
  detail::check_gain_limit_input(pl, t, r);
  GainLimit g;
  g.rho_at_zero = spectral_radius(closed_loop_matrix(pl, t, est, 0.0, r));
  if (!(g.rho_at_zero < 1.0))
    throw std::invalid_argument("gain limit: the open loop is not stable (rho = " + std::to_string(g.rho_at_zero) + ")");
  detail::PlantMatrix Ad;
  detail::PlantVector Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  detail::first_crossing<1>(g, 1e-6 / (pl.c * t.dt_s), kv_search_max, rel_tol, [&](const double* kv, bool* ok, int) {
    ok[0] = spectral_radius(detail::closed_loop_matrix_from(Ad, Bd, t, est, kv[0], r)) < 1.0;
  });
  return g;
}

namespace detail {
// Ascending coefficients of det(zI − Φ) (monic, degree n), expanded from Φ's eigenvalues;
// rho (optional): the spectral radius, from the same eigenvalues.
inline Eigen::VectorXd characteristic_polynomial(const Eigen::MatrixXd& Phi, double* rho = nullptr) {
  Eigen::VectorXcd lambda;
  if (!numerics::eigenvalues(balanced(Phi), lambda))
    throw std::invalid_argument("gain limit: eigenvalue computation failed");
  const Eigen::Index n = Phi.rows();
  Eigen::VectorXcd c = Eigen::VectorXcd::Zero(n + 1);
  c(0) = 1.0;
  if (rho) *rho = lambda.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < n; ++i) {  // × (z − λ_i)
    const std::complex<double> l = lambda(i);
    for (Eigen::Index j = i + 1; j > 0; --j) c(j) = c(j - 1) - l * c(j);
    c(0) = -l * c(0);
  }
  return c.real();  // complex roots come in conjugate pairs: the imaginary parts are rounding
}

// A small polynomial, ascending coefficients (the loop's blocks: degree ≤ 5 here).
struct SmallPoly {
  std::array<double, 8> c{};
  int deg = 0;
};
inline SmallPoly small_poly(std::initializer_list<double> coeffs) {
  SmallPoly p;
  int i = 0;
  for (const double x : coeffs) p.c[static_cast<std::size_t>(i++)] = x;
  p.deg = i - 1;
  return p;
}
inline SmallPoly operator*(const SmallPoly& a, const SmallPoly& b) {
  SmallPoly p;
  p.deg = a.deg + b.deg;
  if (p.deg >= static_cast<int>(p.c.size())) throw std::logic_error("gain limit: small polynomial overflow");
  for (int i = 0; i <= a.deg; ++i)
    for (int j = 0; j <= b.deg; ++j) p.c[static_cast<std::size_t>(i + j)] += a.c[static_cast<std::size_t>(i)] * b.c[static_cast<std::size_t>(j)];
  return p;
}
// out += zˢ·a (out sized by the caller).
inline void add_shifted(Eigen::VectorXd& out, const SmallPoly& a, Eigen::Index s) {
  for (int i = 0; i <= a.deg; ++i) out(s + i) += a.c[static_cast<std::size_t>(i)];
}
// |λ1| ≥ |λ2| of [[a, b], [c, d]] from its trace and determinant.
inline std::array<double, 2> root_moduli_2x2(double a, double b, double c, double d) noexcept {
  const double h = 0.5 * (a + d), det = a * d - b * c, disc = h * h - det;
  if (disc < 0.0) return {std::sqrt(det), std::sqrt(det)};
  return {std::abs(h) + std::sqrt(disc), std::abs(std::abs(h) - std::sqrt(disc))};
}

// det(zI − Φ(kv)) = p0(z) + kv·p1(z) in closed form from the loop's blocks (no eigenvalue solve).
// At kv = 0 nothing drives u, so Φ(0) is block triangular in the order [u[k−1] | plant | delay
// line | estimator]: p0 = z·Dp(z)·z^d·De(z), Dp = det(zI − Ad), De = the estimator's own block
// (none; FD: z·(z − (1−α)); Kalman: det(zI − (I − K e1ᵀ)A)). With the loop transfer
// L(z) = S/U from u to s = −(x̂2 + r x̂1) (u = kv·s), p0 + kv·p1 = p0·(1 − kv·L), so p1 = −p0·L:
//   plant state: p1 = z^{1+d}·(N2 + r·N1)
//   FD:          p1 = z²·N1·((α/dt)(z − 1) + r(z − (1−α)))        (V = (α/dt)(z − 1)/(z − 1 + α)·Y)
//   Kalman:      p1 = z^{1+d}·Dp·hᵀw_u + z²·N1·hᵀw_y             (X̂ = (zI − E)⁻¹(F B U + z K Y))
// with Ni = e_iᵀ adj(zI − Ad) Bd (X_i = Ni/Dp·U), Y = z^{−d}X1, hᵀ = [r, 1], E = F·A, F = I − K e1ᵀ,
// w_u = adj(zI − E) F B, w_y = adj(zI − E) K. Checked against the eigenvalue expansion of Φ(kv)
// (test_gain_limit: ClosedFormPolynomialEqualsTheEigenvalueExpansion).
struct LoopPolynomial {
  Eigen::VectorXd p0, p1;    // ascending, p0 monic of degree n, p1 of degree < n
  double rho_at_zero = 0.0;  // ρ(Φ(0)) = the largest |root| of the blocks
  double p0_floor = 1.0;     // Π(1 − |μ_i|) over p0's roots μ_i: |p0(z)| ≥ p0_floor on |z| = 1
  void roots(std::initializer_list<double> moduli) noexcept {
    for (const double m : moduli) {
      rho_at_zero = std::max(rho_at_zero, m);
      p0_floor *= 1.0 - m;
    }
  }
};
inline void loop_polynomial(const PlantMatrix& Ad, const PlantVector& Bd, const LoopTiming& t,
                            const LoopEstimator& est, double r, LoopPolynomial& out) {
  const Eigen::Index np = Ad.rows(), nd = t.sensor_delay_ticks;
  const Eigen::Index n = np + nd + (est.kind == LoopEstimatorKind::plant_state ? 0 : 2) + 1;
  // Faddeev–LeVerrier on Ad (np ≤ 3): adj(zI − Ad) = Σ_k z^k M_k, M_{np−1} = I,
  // M_{k−1} = Ad·M_k + c_k·I, c_k = −tr(Ad·M_k)/(np − k); N1, N2 from M_k·Bd.
  SmallPoly Dp, N1, N2;
  Dp.deg = static_cast<int>(np);
  N1.deg = N2.deg = static_cast<int>(np) - 1;
  Dp.c[static_cast<std::size_t>(np)] = 1.0;
  PlantMatrix M = PlantMatrix::Identity(np, np);
  for (Eigen::Index k = np - 1; k >= 0; --k) {
    const PlantVector v = M * Bd;
    N1.c[static_cast<std::size_t>(k)] = v(0);
    N2.c[static_cast<std::size_t>(k)] = v(1);
    const PlantMatrix AM = Ad * M;
    const double ck = -AM.trace() / static_cast<double>(np - k);
    Dp.c[static_cast<std::size_t>(k)] = ck;
    if (k > 0) M = AM + ck * PlantMatrix::Identity(np, np);
  }
  // ρ of Ad: its 2×2 plant block and, with the valve lag, the lag's own pole (Ad is block upper
  // triangular: the lag state is driven by u only).
  out.rho_at_zero = 0.0;
  out.p0_floor = 1.0;
  const std::array<double, 2> mp = root_moduli_2x2(Ad(0, 0), Ad(0, 1), Ad(1, 0), Ad(1, 1));
  out.roots({mp[0], mp[1]});
  if (np == 3) out.roots({std::abs(Ad(2, 2))});
  out.p0 = Eigen::VectorXd::Zero(n + 1);
  out.p1 = Eigen::VectorXd::Zero(n + 1);
  switch (est.kind) {
    case LoopEstimatorKind::plant_state: {
      add_shifted(out.p0, Dp, 1 + nd);
      SmallPoly s = N2;
      for (int i = 0; i <= s.deg; ++i) s.c[static_cast<std::size_t>(i)] += r * N1.c[static_cast<std::size_t>(i)];
      add_shifted(out.p1, s, 1 + nd);
      break;
    }
    case LoopEstimatorKind::filtered_difference: {
      const double a = est.fd_alpha, beta = 1.0 - a, g = a / t.dt_s;
      add_shifted(out.p0, Dp * small_poly({-beta, 1.0}), 2 + nd);
      add_shifted(out.p1, N1 * small_poly({-(g + r * beta), g + r}), 2);
      out.roots({std::abs(beta)});
      break;
    }
    case LoopEstimatorKind::kalman: {
      Eigen::Matrix2d F = Eigen::Matrix2d::Identity();
      F.col(0) -= est.K;
      const Eigen::Matrix2d E = F * est.A;
      const Eigen::Vector2d FB = F * est.B;
      const SmallPoly De = small_poly({E.determinant(), -E.trace(), 1.0});
      // hᵀ adj(zI − E) v = z·(r v0 + v1) + (−r e11 v0 + r e01 v1 + e10 v0 − e00 v1)
      auto h_adj = [&](const Eigen::Vector2d& v) {
        return small_poly({-r * E(1, 1) * v(0) + r * E(0, 1) * v(1) + E(1, 0) * v(0) - E(0, 0) * v(1), r * v(0) + v(1)});
      };
      add_shifted(out.p0, Dp * De, 1 + nd);
      add_shifted(out.p1, Dp * h_adj(FB), 1 + nd);
      add_shifted(out.p1, N1 * h_adj(est.K), 2);
      const std::array<double, 2> me = root_moduli_2x2(E(0, 0), E(0, 1), E(1, 0), E(1, 1));
      out.roots({me[0], me[1]});
      break;
    }
  }
}
}  // namespace detail

// Schur–Cohn: true iff every root of a(z) = a[0] + a[1]z + … + a[n]zⁿ lies strictly inside the
// unit circle. With k = a0/an, |k| < 1 is necessary, and then a(z) and (a(z) − k·zⁿa(1/z))/z
// (degree n − 1) have the same number of roots inside (Rouché), so n steps of O(n) decide.
// a is overwritten; work: scratch of the same size (no allocation here).
// The same on raw storage: a[0…n] (degree n), work[0…n−1].
[[nodiscard]] inline bool schur_stable(double* a, double* work, Eigen::Index n) noexcept {
  for (; n > 0; --n) {
    const double k = a[0] / a[n];
    if (!(std::abs(k) < 1.0)) return false;
    for (Eigen::Index i = 0; i < n; ++i) work[i] = a[i + 1] - k * a[n - 1 - i];
    std::swap(a, work);  // the first n entries are the reduced polynomial
  }
  return true;
}
[[nodiscard]] inline bool schur_stable(Eigen::VectorXd& a, Eigen::VectorXd& work) noexcept {
  return schur_stable(a.data(), work.data(), a.size() - 1);
}

namespace detail {
// W Schur–Cohn tests of p0 + kv[l]·p1 (degree n) side by side, the same arithmetic per lane as
// schur_stable: ok[l] for l < m. buf: 2·W·(n + 1) doubles (lane-interleaved a and work).
template <int W>
void schur_stable_lanes(const double* p0, const double* p1, Eigen::Index n, const double* kv, bool* ok, int m,
                        double* buf) noexcept {
  double* a = buf;
  double* w = buf + W * (n + 1);
  std::array<double, W> gain{}, k{};
  std::array<bool, W> alive{};
  for (int l = 0; l < W; ++l) {
    gain[static_cast<std::size_t>(l)] = kv[l < m ? l : 0];
    alive[static_cast<std::size_t>(l)] = true;
  }
  for (Eigen::Index i = 0; i <= n; ++i)
    for (int l = 0; l < W; ++l) a[i * W + l] = p0[i] + gain[static_cast<std::size_t>(l)] * p1[i];
  for (Eigen::Index d = n; d > 0; --d) {
    bool any = false;
    for (int l = 0; l < W; ++l) {
      const auto L = static_cast<std::size_t>(l);
      k[L] = a[l] / a[d * W + l];
      alive[L] = alive[L] && std::abs(k[L]) < 1.0;
      any = any || alive[L];
    }
    if (!any) break;
    for (Eigen::Index i = 0; i < d; ++i)
      for (int l = 0; l < W; ++l) w[i * W + l] = a[(i + 1) * W + l] - k[static_cast<std::size_t>(l)] * a[(d - 1 - i) * W + l];
    std::swap(a, w);
  }
  for (int l = 0; l < m; ++l) ok[l] = alive[static_cast<std::size_t>(l)];
}
}  // namespace detail

// kv* for the direction u = −kv·(x̂2 + r·x̂1). Throws if the open loop is not stable.
// rel_tol: relative width of the final bisection bracket.
// u enters Φ as a rank-one term, Φ(kv) = Φ(0) + kv·b·hᵀ, so det(zI − Φ(kv)) = p0(z) + kv·p1(z)
// (matrix determinant lemma), p0 and p1 in closed form (detail::loop_polynomial), and every gain
// the search tests is a Schur–Cohn test of p0 + kv·p1 (O(n²), ≈ 40× cheaper than an eigenvalue
// solve). The same search as velocity_gain_limit_by_eigenvalues; its answer is verified with the
// eigenvalues of Φ(kv*) and, should they disagree (rounding at ρ = 1), the eigenvalue search is returned.
[[nodiscard]] inline GainLimit velocity_gain_limit(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est,
                                                   double r, double kv_search_max = 1e12, double rel_tol = 1e-6) {
  detail::check_gain_limit_input(pl, t, r);
  if (t.sensor_delay_ticks < 0) throw std::invalid_argument("gain limit: sensor delay must be >= 0 ticks");
  GainLimit g;
  detail::PlantMatrix Ad;
  detail::PlantVector Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  detail::LoopPolynomial lp;
  detail::loop_polynomial(Ad, Bd, t, est, r, lp);
  g.rho_at_zero = lp.rho_at_zero;
  if (!(g.rho_at_zero < 1.0))
    throw std::invalid_argument("gain limit: the open loop is not stable (rho = " + std::to_string(g.rho_at_zero) + ")");
  const Eigen::Index n = lp.p0.size() - 1;
  const double* p0 = lp.p0.data();
  const double* p1 = lp.p1.data();
  constexpr int W = 4;
  Eigen::VectorXd buf(2 * W * (n + 1));
  // Rouché: |kv·p1| < |p0| on the unit circle keeps all n roots inside, so every kv below
  // p0_floor/Σ|p1_i| is stable (the scan's points there need no test).
  const double stable_below = 0.99 * lp.p0_floor / lp.p1.cwiseAbs().sum();
  detail::first_crossing<W>(
      g, 1e-6 / (pl.c * t.dt_s), kv_search_max, rel_tol,
      [&](const double* kv, bool* ok, int m) { detail::schur_stable_lanes<W>(p0, p1, n, kv, ok, m, buf.data()); },
      stable_below);
  // A coefficient error δ moves a crossing at z_c by |δ(z_c)|/|p0(z_c)| ≤ ‖δ‖₁/p0_floor (relative
  // in kv). With δ ≤ 1e-14·‖p(kv*)‖₁ (closed form: a few roundings per coefficient; measured
  // ≤ 3.4e-15 against the eigenvalue expansion) that bound is below 0.1·rel_tol on the shipped
  // loops (6e-11 plant state, 1e-8 rig: FD, 10 ms lag, 1 tick): the answer stands. Otherwise (poles clustered at z = 1, e.g. a 20 µs tick) it is verified
  // with the eigenvalues on both sides of the bracket, ρ(Φ(kv*)) < 1 ≤ ρ(Φ(kv*·(1 + 2·rel_tol)))
  // (measured at 20 µs: a Schur–Cohn answer 4.8e-6 below the eigenvalues' crossing), and the
  // eigenvalue search is returned if either fails.
  const double coeff_norm = lp.p0.cwiseAbs().sum() + g.kv_max * lp.p1.cwiseAbs().sum();
  auto rho = [&](double kv) { return spectral_radius(detail::closed_loop_matrix_from(Ad, Bd, t, est, kv, r)); };
  if (1e-14 * coeff_norm / lp.p0_floor > 0.1 * rel_tol &&
      (!(rho(g.kv_max) < 1.0) || (g.bounded && !(rho(g.kv_max * (1.0 + 2.0 * rel_tol)) >= 1.0))))
    return velocity_gain_limit_by_eigenvalues(pl, t, est, r, kv_search_max, rel_tol);
  return g;
}

}  // namespace pmilc::core
