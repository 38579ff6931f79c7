// Sampled-loop gain limit: the largest feedback gain the 1 kHz loop tolerates.
//
// The paper's barrier feedback (16a)/(16b) is a continuous-time law whose effective
// gain p·cos⁻²(π z2²/(2kb2²)) grows without bound near the barrier. A sampled loop
// cannot follow it there: past some gain the closed discrete loop has an eigenvalue
// outside the unit circle and the barrier is left within a few ticks. This header
// computes that gain from a LOCAL linear model of (1) (worst branch chosen by the
// caller), the tick, the valve lag, the sensor delay and the velocity estimator.
//
// Loop, one tick k (what the study runner and the daemon do, in this order):
//   y[k]  = x1(t_{k−d})                            sensor, d ticks of delay
//   x̂[k]  = estimator(y[k], u[k−1])                plant-state | filtered FD | Kalman
//   u[k]  = −kv·(x̂2[k] + r·x̂1[k])                 the feedback under test (r = kp/kv [1/s])
//   over [t_k, t_{k+1}]: u held (ZOH) → valve lag τ Ṗa = u − Pa → plant
//   plant:  ẋ1 = x2,  ẋ2 = −K̄ x1 − B̄ x2 + c·Pa    (3) linearised on one branch of (44)
// The loop is linear in the stacked state ξ = [x1, x2, (Pa), y-delay line (d),
// estimator state (0 or 2), u[k−1]], ξ[k+1] = Φ(kv)·ξ[k]. It is stable iff the
// spectral radius ρ(Φ) < 1. The limit kv* is the first kv on a geometric scan at
// which ρ ≥ 1, refined by bisection (ρ need not be monotone in kv: taking the FIRST
// crossing keeps [0, kv*) stable at every scanned point).
// Configure-time only (allocates, uses Eigen's eigen-solver): never per tick.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

#include "pmilc/core/discretize.hpp"

namespace pmilc::core {

// Local linear model of (1) on one branch of (44): ẍ = −K̄ x − B̄ ẋ + c·Pa.
struct LoopPlant {
  double Kbar = 0.0;  // K(P)/M [1/s²]
  double Bbar = 0.0;  // B(P)/M [1/s]
  double c = 0.0;     // ∂ẍ/∂P = (F1 − K1 x_s − B1 ẋ_s)/M [(m/s²)/Pa]
};

// Local model of the physical plant (1) at an operating point (x_s, ẋ_s, P) on the given
// damping branch: the spring branch is the one P lies on.
[[nodiscard]] inline LoopPlant local_plant(const PhysicalParams& p, double x_s_m, double xdot_s_mps, double P_Pa,
                                           DampingBranch branch) noexcept {
  const AffineInPressure& K = p.spring_coeffs(p.spring_branch(P_Pa));
  const AffineInPressure& B = p.damping_coeffs(branch);
  return {K.at(P_Pa) / p.mass_kg, B.at(P_Pa) / p.mass_kg,
          (p.force.slope - K.slope * x_s_m - B.slope * xdot_s_mps) / p.mass_kg};
}

enum class LoopEstimatorKind { plant_state, filtered_difference, kalman };

// The velocity estimator in the loop, as a linear map (matches core/estimator.hpp).
struct LoopEstimator {
  LoopEstimatorKind kind = LoopEstimatorKind::plant_state;
  double fd_alpha = 1.0;                                  // FilteredDifference::alpha()
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();        // Kalman model (ZOH at dt), may differ from the plant
  Eigen::Vector2d B = Eigen::Vector2d::Zero();
  Eigen::Vector2d K = Eigen::Vector2d::Zero();            // SteadyStateKalman::gain()
};

struct LoopTiming {
  double dt_s = 1e-3;          // tick [s]
  double valve_lag_s = 0.0;    // first-order valve lag τ [s]; 0 = none
  int sensor_delay_ticks = 0;  // d
};

namespace detail {
// ZOH of the plant with the valve lag as a third state (or without it when τ = 0).
inline void plant_zoh(const LoopPlant& pl, const LoopTiming& t, Eigen::MatrixXd& Ad, Eigen::VectorXd& Bd) {
  if (t.valve_lag_s > 0.0) {
    ContinuousLti<3> c;
    c.A << 0.0, 1.0, 0.0, -pl.Kbar, -pl.Bbar, pl.c, 0.0, 0.0, -1.0 / t.valve_lag_s;
    c.B << 0.0, 0.0, 1.0 / t.valve_lag_s;
    const DiscreteStateSpace<3> d = discretize_zoh(c, t.dt_s);
    Ad = d.A;
    Bd = d.B;
  } else {
    ContinuousLti<2> c;
    c.A << 0.0, 1.0, -pl.Kbar, -pl.Bbar;
    c.B << 0.0, pl.c;
    const DiscreteStateSpace<2> d = discretize_zoh(c, t.dt_s);
    Ad = d.A;
    Bd = d.B;
  }
}
}  // namespace detail

// Φ(kv) of the loop above for u = −kv·(x̂2 + r·x̂1).
[[nodiscard]] inline Eigen::MatrixXd closed_loop_matrix(const LoopPlant& pl, const LoopTiming& t,
                                                        const LoopEstimator& est, double kv, double r) {
  if (t.sensor_delay_ticks < 0) throw std::invalid_argument("gain limit: sensor delay must be >= 0 ticks");
  Eigen::MatrixXd Ad;
  Eigen::VectorXd Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  const Eigen::Index np = Ad.rows();
  const Eigen::Index nd = t.sensor_delay_ticks;
  const Eigen::Index ne = est.kind == LoopEstimatorKind::plant_state ? 0 : 2;
  const Eigen::Index iy = np, ie = np + nd, iu = np + nd + ne, n = iu + 1;
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(n, n);
  // Columns of Φ: advance each unit vector through one tick (the map is linear).
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::VectorXd xi = Eigen::VectorXd::Zero(n);
    xi(j) = 1.0;
    const double y = nd == 0 ? xi(0) : xi(iy + nd - 1);  // x1(t_{k−d})
    const double u_prev = xi(iu);
    Eigen::Vector2d xhat = Eigen::Vector2d::Zero(), est_next = Eigen::Vector2d::Zero();
    switch (est.kind) {
      case LoopEstimatorKind::plant_state: xhat << xi(0), xi(1); break;
      case LoopEstimatorKind::filtered_difference: {  // estimator state [y[k−1], v[k−1]]
        const double v = xi(ie + 1) + est.fd_alpha * ((y - xi(ie)) / t.dt_s - xi(ie + 1));
        xhat << y, v;
        est_next << y, v;
        break;
      }
      case LoopEstimatorKind::kalman: {  // estimator state x̂[k−1]
        const Eigen::Vector2d prior = est.A * xi.segment<2>(ie) + est.B * u_prev;
        xhat = prior + est.K * (y - prior(0));
        est_next = xhat;
        break;
      }
    }
    const double u = -kv * (xhat(1) + r * xhat(0));
    Eigen::VectorXd next = Eigen::VectorXd::Zero(n);
    next.head(np) = Ad * xi.head(np) + Bd * u;
    if (nd > 0) {
      next(iy) = xi(0);
      for (Eigen::Index m = 1; m < nd; ++m) next(iy + m) = xi(iy + m - 1);
    }
    if (ne > 0) next.segment<2>(ie) = est_next;
    next(iu) = u;
    Phi.col(j) = next;
  }
  return Phi;
}

// Φ balanced by a diagonal similarity of powers of 2 (Osborne / Parlett–Reinsch, as LAPACK's
// dgebal without permutations: exact in floating point, same eigenvalues). Φ mixes entries of
// ~1e-11 (ZOH terms) with kv·(…) ~ 1e7 in the u row; unbalanced, the QR eigenvalues near
// |z| = 1 scatter by ~1e-3 from gain to gain (measured against numpy's balanced dgeev).
// scale (optional): D with the result = D⁻¹·A·D.
[[nodiscard]] inline Eigen::MatrixXd balanced(Eigen::MatrixXd A, Eigen::VectorXd* scale = nullptr) {
  const Eigen::Index n = A.rows();
  if (scale) scale->setOnes(n);
  for (bool done = false; !done;) {
    done = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;  // off-diagonal column / row 1-norms
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          c += std::abs(A(j, i));
          r += std::abs(A(i, j));
        }
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      while (c < r / 2.0) { f *= 2.0; c *= 4.0; }
      while (c >= r * 2.0) { f /= 2.0; c /= 4.0; }
      if ((c + r) / f < 0.95 * s) {
        done = false;
        A.row(i) /= f;
        A.col(i) *= f;
        if (scale) (*scale)(i) *= f;
      }
    }
  }
  return A;
}

[[nodiscard]] inline double spectral_radius(const Eigen::MatrixXd& Phi) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(balanced(Phi), false);
  if (es.info() != Eigen::Success) throw std::invalid_argument("gain limit: eigenvalue computation failed");
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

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
template <typename Stable>
void first_crossing(GainLimit& g, double lo, double kv_search_max, double rel_tol, Stable&& stable) {
  double hi = lo;
  while (hi < kv_search_max) {
    hi = std::min(hi * 1.25, kv_search_max);
    if (!stable(hi)) break;
    lo = hi;
  }
  if (lo >= kv_search_max) {
    g.kv_max = kv_search_max;
    g.bounded = false;
    return;
  }
  while (hi - lo > rel_tol * hi) {
    const double mid = 0.5 * (lo + hi);
    (stable(mid) ? lo : hi) = mid;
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
  detail::first_crossing(g, 1e-6 / (pl.c * t.dt_s), kv_search_max, rel_tol,
                         [&](double kv) { return spectral_radius(closed_loop_matrix(pl, t, est, kv, r)) < 1.0; });
  return g;
}

namespace detail {
// Ascending coefficients of det(zI − Φ) (monic, degree n), expanded from Φ's eigenvalues;
// rho (optional): the spectral radius, from the same eigenvalues.
inline Eigen::VectorXd characteristic_polynomial(const Eigen::MatrixXd& Phi, double* rho = nullptr) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(balanced(Phi), false);
  if (es.info() != Eigen::Success) throw std::invalid_argument("gain limit: eigenvalue computation failed");
  const Eigen::Index n = Phi.rows();
  Eigen::VectorXcd c = Eigen::VectorXcd::Zero(n + 1);
  c(0) = 1.0;
  if (rho) *rho = es.eigenvalues().cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < n; ++i) {  // × (z − λ_i)
    const std::complex<double> l = es.eigenvalues()(i);
    for (Eigen::Index j = i + 1; j > 0; --j) c(j) = c(j - 1) - l * c(j);
    c(0) = -l * c(0);
  }
  return c.real();  // complex roots come in conjugate pairs: the imaginary parts are rounding
}
}  // namespace detail

// Schur–Cohn: true iff every root of a(z) = a[0] + a[1]z + … + a[n]zⁿ lies strictly inside the
// unit circle. With k = a0/an, |k| < 1 is necessary, and then a(z) and (a(z) − k·zⁿa(1/z))/z
// (degree n − 1) have the same number of roots inside (Rouché), so n steps of O(n) decide.
// a is overwritten; work: scratch of the same size (no allocation here).
[[nodiscard]] inline bool schur_stable(Eigen::VectorXd& a, Eigen::VectorXd& work) noexcept {
  for (Eigen::Index n = a.size() - 1; n > 0; --n) {
    const double k = a(0) / a(n);
    if (!(std::abs(k) < 1.0)) return false;
    for (Eigen::Index i = 0; i < n; ++i) work(i) = a(i + 1) - k * a(n - 1 - i);
    a.swap(work);  // the first n entries are the reduced polynomial
  }
  return true;
}

// kv* for the direction u = −kv·(x̂2 + r·x̂1). Throws if the open loop is not stable.
// rel_tol: relative width of the final bisection bracket.
// u enters Φ as a rank-one term, Φ(kv) = Φ(0) + kv·b·hᵀ, so det(zI − Φ(kv)) = p0(z) + kv·p1(z)
// (matrix determinant lemma): two eigenvalue solves give p0 and p1, and every gain the search
// tests is a Schur–Cohn test of p0 + kv·p1 (O(n²), ≈ 40× cheaper than an eigenvalue solve). The
// same search as velocity_gain_limit_by_eigenvalues; its answer is verified with the eigenvalues
// of Φ(kv*) and, should they disagree (rounding at ρ = 1), the eigenvalue search is returned.
[[nodiscard]] inline GainLimit velocity_gain_limit(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est,
                                                   double r, double kv_search_max = 1e12, double rel_tol = 1e-6) {
  detail::check_gain_limit_input(pl, t, r);
  GainLimit g;
  const Eigen::MatrixXd Phi0 = closed_loop_matrix(pl, t, est, 0.0, r);
  const Eigen::VectorXd p0 = detail::characteristic_polynomial(Phi0, &g.rho_at_zero);
  if (!(g.rho_at_zero < 1.0))
    throw std::invalid_argument("gain limit: the open loop is not stable (rho = " + std::to_string(g.rho_at_zero) + ")");
  const double kappa = 1.0 / (pl.c * t.dt_s);  // loop gain c·dt·κ = 1: p(κ) − p0 without cancellation
  const Eigen::VectorXd p1 = (detail::characteristic_polynomial(closed_loop_matrix(pl, t, est, kappa, r)) - p0) / kappa;
  Eigen::VectorXd a(p0.size()), work(p0.size());
  detail::first_crossing(g, 1e-6 / (pl.c * t.dt_s), kv_search_max, rel_tol, [&](double kv) {
    a = p0 + kv * p1;
    return schur_stable(a, work);
  });
  if (!(spectral_radius(closed_loop_matrix(pl, t, est, g.kv_max, r)) < 1.0))
    return velocity_gain_limit_by_eigenvalues(pl, t, est, r, kv_search_max, rel_tol);
  return g;
}

// Feed-forward input of the loop above: ξ[k+1] = Φ ξ[k] + Γ u_ff[k], u = u_ff − kv(x̂2 + r x̂1)
// (u_ff enters the valve like u and the u[k−1] register the Kalman filter reads).
[[nodiscard]] inline Eigen::VectorXd closed_loop_input(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est) {
  Eigen::MatrixXd Ad;
  Eigen::VectorXd Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  const Eigen::Index ne = est.kind == LoopEstimatorKind::plant_state ? 0 : 2;
  const Eigen::Index n = Ad.rows() + t.sensor_delay_ticks + ne + 1;
  Eigen::VectorXd G = Eigen::VectorXd::Zero(n);
  G.head(Ad.rows()) = Bd;
  G(n - 1) = 1.0;
  return G;
}

// Frozen-phase check of the inverse-model learning of rcilc_sampled.hpp (docs/control.md,
// "Learning gain per phase"). At one phase the law learns u_{i+1} = u_i − γ·Q·Ĝ⁻¹e_i with
// Ĝ⁻¹(s) = (1 + τ̂s)(s² + B̄̂s + K̄̂)/ĉ (its model `model`, lag τ̂, input gain c_hat) and
// Q(ω) = exp(−ω²σ²/2). Frozen there, e_{i+1}(ω) = [1 − γQ(ω)·ρe^{jφ}]·e_i(ω), ρe^{jφ} =
// T(e^{jωdt})·Ĝ⁻¹(jω), T = the sampled closed loop above (the TRUE plant `pl` with ITS lag in t,
// feedback −kv(x̂2 + r x̂1) through the estimator) from u_ff to the true x1. Every component
// decays iff γQρ < 2cos φ. Configure-time only (allocates).
struct LearningCheck {
  double worst_factor = 0.0;  // max over ω ∈ (0, π/dt] of |1 − γQρe^{jφ}| (ω with Q ≥ 1e-6 only if gamma_max_only)
  double dc_factor = 0.0;     // the same at ω → 0 (per-trial decay of a constant error)
  double gamma_max = 0.0;     // min over ω with Q ≥ 1e-6 of 2cos φ/(Qρ): the largest γ that decays there
};

namespace detail {
// The frequency sweep both learning_convergence forms share; T(ω) = the loop's u_ff → x1 response
// at z = e^{jωdt}. 2cos φ/(Qρ) is evaluated as 2·Re X/(Q·|X|²), X = ρe^{jφ} (no atan2/hypot).
template <typename Transfer>
LearningCheck learning_sweep(const LoopTiming& t, const LoopPlant& model, double model_lag_s, double c_hat,
                             double gamma, double q_sigma_s, int n_freq, bool gamma_max_only, Transfer&& T) {
  auto X = [&](double w) {
    const std::complex<double> s(0.0, w);
    return T(w) * ((1.0 + model_lag_s * s) * (s * s + model.Bbar * s + model.Kbar) / c_hat);
  };
  LearningCheck c;
  c.gamma_max = INFINITY;
  c.dc_factor = std::abs(1.0 - gamma * X(1e-6));
  const double w_lo = 1e-2, w_hi = 3.14159265358979 / t.dt_s;
  double worst2 = 0.0;  // worst_factor² (|·|² needs no hypot)
  for (int i = 0; i < n_freq; ++i) {
    const double w = w_lo * std::pow(w_hi / w_lo, static_cast<double>(i) / (n_freq - 1));
    const double q = std::exp(-0.5 * w * w * q_sigma_s * q_sigma_s);
    if (gamma_max_only && q < 1e-6) break;  // ω increases, Q decreases: nothing left that γ* reads
    const std::complex<double> x = X(w);
    worst2 = std::max(worst2, std::norm(1.0 - gamma * q * x));
    if (q >= 1e-6) c.gamma_max = std::min(c.gamma_max, 2.0 * x.real() / (q * std::norm(x)));
  }
  c.worst_factor = std::sqrt(worst2);
  return c;
}
inline void check_learning_input(double c_hat, double q_sigma_s, int n_freq) {
  if (!(c_hat > 0.0) || !(q_sigma_s > 0.0) || n_freq < 2)
    throw std::invalid_argument("learning check: need c_hat > 0, q_sigma > 0 and >= 2 frequencies");
}
}  // namespace detail

// The frozen-phase check with one LU solve of (zI − Φ)·x = Γ per frequency: the reference
// learning_convergence is checked against (test_gain_limit).
[[nodiscard]] inline LearningCheck learning_convergence_by_lu(const LoopPlant& pl, const LoopTiming& t,
                                                              const LoopEstimator& est, double kv, double r,
                                                              const LoopPlant& model, double model_lag_s, double c_hat,
                                                              double gamma, double q_sigma_s, int n_freq = 600,
                                                              bool gamma_max_only = false) {
  detail::check_learning_input(c_hat, q_sigma_s, n_freq);
  const Eigen::MatrixXcd Phi = closed_loop_matrix(pl, t, est, kv, r).cast<std::complex<double>>();
  const Eigen::VectorXcd G = closed_loop_input(pl, t, est).cast<std::complex<double>>();
  const Eigen::Index n = Phi.rows();
  return detail::learning_sweep(t, model, model_lag_s, c_hat, gamma, q_sigma_s, n_freq, gamma_max_only, [&](double w) {
    const std::complex<double> z = std::exp(std::complex<double>(0.0, w * t.dt_s));
    return (z * Eigen::MatrixXcd::Identity(n, n) - Phi).partialPivLu().solve(G)(0);
  });
}

// Frozen-phase check of the inverse-model learning of rcilc_sampled.hpp (docs/control.md,
// "Learning gain per phase"). At one phase the law learns u_{i+1} = u_i − γ·Q·Ĝ⁻¹e_i with
// Ĝ⁻¹(s) = (1 + τ̂s)(s² + B̄̂s + K̄̂)/ĉ (its model `model`, lag τ̂, input gain c_hat) and
// Q(ω) = exp(−ω²σ²/2). Frozen there, e_{i+1}(ω) = [1 − γQ(ω)·ρe^{jφ}]·e_i(ω), ρe^{jφ} =
// T(e^{jωdt})·Ĝ⁻¹(jω), T = the sampled closed loop above (the TRUE plant `pl` with ITS lag in t,
// feedback −kv(x̂2 + r x̂1) through the estimator) from u_ff to the true x1. Every component
// decays iff γQρ < 2cos φ. Configure-time only (allocates).
// T is evaluated in Φ's modal form, T(z) = Σ_i r_i/(z − λ_i) (r_i = (V)_{0i}·(V⁻¹Γ)_i, one
// eigen-decomposition, n complex divisions per frequency instead of an LU). It is checked against
// the LU solve at four frequencies; if the eigenvectors are ill-conditioned (relative mismatch
// > 1e-9 or rcond(V) < 1e-10) the LU form is used throughout. gamma_max_only: stop the sweep where
// Q < 1e-6 (what gamma_max reads; worst_factor then covers only that band).
[[nodiscard]] inline LearningCheck learning_convergence(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est,
                                                        double kv, double r, const LoopPlant& model, double model_lag_s,
                                                        double c_hat, double gamma, double q_sigma_s, int n_freq = 600,
                                                        bool gamma_max_only = false) {
  detail::check_learning_input(c_hat, q_sigma_s, n_freq);
  const Eigen::MatrixXd Phi = closed_loop_matrix(pl, t, est, kv, r);
  const Eigen::VectorXd G = closed_loop_input(pl, t, est);
  auto fallback = [&] {
    return learning_convergence_by_lu(pl, t, est, kv, r, model, model_lag_s, c_hat, gamma, q_sigma_s, n_freq,
                                      gamma_max_only);
  };
  Eigen::VectorXd D;  // modal form of the balanced Φb = D⁻¹ΦD: T = (e1ᵀD)(zI − Φb)⁻¹(D⁻¹Γ)
  Eigen::EigenSolver<Eigen::MatrixXd> es(balanced(Phi, &D), true);
  if (es.info() != Eigen::Success) return fallback();
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
  if (!(lu.rcond() >= 1e-10)) return fallback();
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::VectorXcd res =
      (D(0) * V.row(0)).transpose().cwiseProduct(lu.solve(G.cwiseQuotient(D).cast<std::complex<double>>()));
  auto modal = [&](double w) {
    const std::complex<double> z = std::polar(1.0, w * t.dt_s);
    std::complex<double> sum = 0.0;
    for (Eigen::Index i = 0; i < lam.size(); ++i) {  // r_i/(z − λ_i) = r_i·conj(d)/|d|²
      const std::complex<double> d = z - lam(i);
      sum += res(i) * std::conj(d) / std::norm(d);
    }
    return sum;
  };
  const Eigen::MatrixXcd Phic = Phi.cast<std::complex<double>>();
  const Eigen::VectorXcd Gc = G.cast<std::complex<double>>();
  for (const double w : {1e-6, 1.0, 100.0, 3.14159265358979 / t.dt_s}) {
    const std::complex<double> z = std::polar(1.0, w * t.dt_s);
    const std::complex<double> ref =
        (z * Eigen::MatrixXcd::Identity(Phi.rows(), Phi.rows()) - Phic).partialPivLu().solve(Gc)(0);
    if (!(std::abs(modal(w) - ref) <= 1e-9 * std::abs(ref))) return fallback();
  }
  return detail::learning_sweep(t, model, model_lag_s, c_hat, gamma, q_sigma_s, n_freq, gamma_max_only, modal);
}

}  // namespace pmilc::core
