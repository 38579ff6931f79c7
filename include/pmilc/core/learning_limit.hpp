// γ*: the frozen-phase learning limit of rcilc_sampled.hpp's inverse-model learning, on the loop of
// loop_model.hpp. Configure-time only (allocates): never per tick.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/core/loop_model.hpp"
#include "pmilc/core/numerics.hpp"

namespace pmilc::core {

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
inline void check_learning_input(double c_hat, double q_sigma_s, int n_freq) {
  if (!(c_hat > 0.0) || !(q_sigma_s > 0.0) || n_freq < 2)
    throw std::invalid_argument("learning check: need c_hat > 0, q_sigma > 0 and >= 2 frequencies");
}
}  // namespace detail

// The check's frequencies ω_i = ω_lo·(ω_hi/ω_lo)^{i/(n−1)} on [1e-2, π/dt] rad/s with Q(ω_i) and
// z_i = e^{jω_i·dt}: the pow, exp and sincos per frequency (60 % of a check), computed once for all
// the checks of one loop (the law runs 40 per trial at N = 2000). gamma_max_only: the grid stops
// where Q < 1e-6 (what γ* reads; worst_factor then covers only that band).
struct LearningGrid {
  double dt_s = 0.0;
  std::vector<double> w, q;            // [rad/s], [1]
  std::vector<double> z_re, z_im;      // z = e^{jω·dt}, split for the vectorised modal sum
  std::complex<double> z_dc;           // z at ω = 1e-6 rad/s (the DC factor)
  [[nodiscard]] std::complex<double> z(std::size_t i) const noexcept { return {z_re[i], z_im[i]}; }
  [[nodiscard]] std::size_t size() const noexcept { return w.size(); }
  LearningGrid(double dt, double q_sigma_s, int n_freq = 600, bool gamma_max_only = false) : dt_s(dt) {
    detail::check_learning_input(1.0, q_sigma_s, n_freq);
    if (!(dt > 0.0)) throw std::invalid_argument("learning check: need dt > 0");
    const double w_lo = 1e-2, w_hi = 3.14159265358979 / dt;
    for (int i = 0; i < n_freq; ++i) {
      const double wi = w_lo * std::pow(w_hi / w_lo, static_cast<double>(i) / (n_freq - 1));
      const double qi = std::exp(-0.5 * wi * wi * q_sigma_s * q_sigma_s);
      if (gamma_max_only && qi < 1e-6) break;  // ω increases, Q decreases: nothing left that γ* reads
      w.push_back(wi);
      q.push_back(qi);
      const std::complex<double> zi = std::polar(1.0, wi * dt);
      z_re.push_back(zi.real());
      z_im.push_back(zi.imag());
    }
    z_dc = std::polar(1.0, 1e-6 * dt);
  }
};

namespace detail {
// The frequency sweep both learning_convergence forms share, on T_i = the loop's u_ff → x1
// response at the grid's z_i (T_dc at ω = 1e-6). 2cos φ/(Qρ) is evaluated as 2·Re X/(Q·|X|²),
// X = ρe^{jφ} (no atan2/hypot).
inline LearningCheck learning_sweep(const LearningGrid& g, const LoopPlant& model, double model_lag_s, double c_hat,
                                    double gamma, const double* T_re, const double* T_im, std::complex<double> T_dc) {
  auto X = [&](double w, std::complex<double> T) {
    const std::complex<double> s(0.0, w);
    return T * ((1.0 + model_lag_s * s) * (s * s + model.Bbar * s + model.Kbar) / c_hat);
  };
  LearningCheck c;
  c.dc_factor = std::abs(1.0 - gamma * X(1e-6, T_dc));
  double worst2 = 0.0;  // worst_factor² (|·|² needs no hypot)
  // γ* = min 2·Re X/(Q·|X|²) as the fraction num/den it was reached at (den > 0: compared by
  // cross-multiplication, one division at the end), Ĝ⁻¹ times 1/ĉ: no division per frequency.
  double num = INFINITY, den = 1.0;
  const double K = model.Kbar, B = model.Bbar, inv_c = 1.0 / c_hat;
  for (std::size_t i = 0; i < g.size(); ++i) {  // X(w, T) in real arithmetic
    const double w = g.w[i], q = g.q[i], tw = model_lag_s * w, a = K - w * w, b = B * w;
    const double gr = (a - tw * b) * inv_c, gi = (b + tw * a) * inv_c;  // Ĝ⁻¹(jω)
    const double xr = T_re[i] * gr - T_im[i] * gi, xi = T_re[i] * gi + T_im[i] * gr;
    const double gq = gamma * q, er = 1.0 - gq * xr, ei = -(gq * xi);
    worst2 = std::max(worst2, er * er + ei * ei);
    const double n_i = 2.0 * xr, d_i = q * (xr * xr + xi * xi);
    if (q >= 1e-6 && n_i * den < num * d_i) {
      num = n_i;
      den = d_i;
    }
  }
  c.gamma_max = num / den;
  c.worst_factor = std::sqrt(worst2);
  return c;
}
// learning_sweep with T evaluated point by point.
template <typename Transfer>
LearningCheck learning_sweep(const LearningGrid& g, const LoopPlant& model, double model_lag_s, double c_hat,
                             double gamma, Transfer&& T) {
  std::vector<double> re(g.size()), im(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) {
    const std::complex<double> v = T(g.z(i));
    re[i] = v.real();
    im[i] = v.imag();
  }
  return learning_sweep(g, model, model_lag_s, c_hat, gamma, re.data(), im.data(), T(g.z_dc));
}
inline void check_grid(const LearningGrid& g, const LoopTiming& t, double c_hat) {
  check_learning_input(c_hat, 1.0, 2);
  if (g.dt_s != t.dt_s) throw std::invalid_argument("learning check: the grid is for another tick");
}
}  // namespace detail

// The frozen-phase check with one LU solve of (zI − Φ)·x = Γ per frequency: the reference
// learning_convergence is checked against (test_gain_limit).
[[nodiscard]] inline LearningCheck learning_convergence_by_lu(const LearningGrid& grid, const LoopPlant& pl,
                                                              const LoopTiming& t, const LoopEstimator& est, double kv,
                                                              double r, const LoopPlant& model, double model_lag_s,
                                                              double c_hat, double gamma) {
  detail::check_grid(grid, t, c_hat);
  const Eigen::MatrixXcd Phi = closed_loop_matrix(pl, t, est, kv, r).cast<std::complex<double>>();
  const Eigen::VectorXcd G = closed_loop_input(pl, t, est).cast<std::complex<double>>();
  const Eigen::Index n = Phi.rows();
  return detail::learning_sweep(grid, model, model_lag_s, c_hat, gamma, [&](std::complex<double> z) {
    return numerics::first_of_solution(z * Eigen::MatrixXcd::Identity(n, n) - Phi, G);
  });
}
[[nodiscard]] inline LearningCheck learning_convergence_by_lu(const LoopPlant& pl, const LoopTiming& t,
                                                              const LoopEstimator& est, double kv, double r,
                                                              const LoopPlant& model, double model_lag_s, double c_hat,
                                                              double gamma, double q_sigma_s, int n_freq = 600,
                                                              bool gamma_max_only = false) {
  detail::check_learning_input(c_hat, q_sigma_s, n_freq);
  return learning_convergence_by_lu(LearningGrid(t.dt_s, q_sigma_s, n_freq, gamma_max_only), pl, t, est, kv, r, model,
                                    model_lag_s, c_hat, gamma);
}

// The frozen-phase check above on a grid (LearningGrid: one per loop, shared by its checks).
// T is evaluated in Φ's modal form, T(z) = Σ_i r_i/(z − λ_i) (r_i = (V)_{0i}·(V⁻¹Γ)_i, one
// eigen-decomposition, n complex divisions per frequency instead of an LU). It is checked against
// the LU solve at four frequencies; if the eigenvectors are ill-conditioned (relative mismatch
// > 1e-9 or rcond(V) < 1e-10) the LU form is used throughout.
[[nodiscard]] inline LearningCheck learning_convergence(const LearningGrid& grid, const LoopPlant& pl,
                                                        const LoopTiming& t, const LoopEstimator& est, double kv,
                                                        double r, const LoopPlant& model, double model_lag_s,
                                                        double c_hat, double gamma) {
  detail::check_grid(grid, t, c_hat);
  if (t.sensor_delay_ticks < 0) throw std::invalid_argument("gain limit: sensor delay must be >= 0 ticks");
  detail::PlantMatrix Ad;
  detail::PlantVector Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  const Eigen::MatrixXd Phi = detail::closed_loop_matrix_from(Ad, Bd, t, est, kv, r);
  const Eigen::VectorXd G = detail::closed_loop_input_from(Bd, t, est);
  auto fallback = [&] { return learning_convergence_by_lu(grid, pl, t, est, kv, r, model, model_lag_s, c_hat, gamma); };
  Eigen::VectorXd D;  // modal form of the balanced Φb = D⁻¹ΦD: T = (e1ᵀD)(zI − Φb)⁻¹(D⁻¹Γ)
  Eigen::VectorXcd lam;
  Eigen::MatrixXcd V;
  if (!numerics::eigen_decomposition(balanced(Phi, &D), lam, V)) return fallback();
  Eigen::VectorXcd modal_input;  // V⁻¹·D⁻¹Γ, only where V is well conditioned
  if (!numerics::solve_if_conditioned(V, G.cwiseQuotient(D).cast<std::complex<double>>(), 1e-10, modal_input))
    return fallback();
  const Eigen::VectorXcd res = (D(0) * V.row(0)).transpose().cwiseProduct(modal_input);
  auto modal = [&](std::complex<double> z) {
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
        numerics::first_of_solution(z * Eigen::MatrixXcd::Identity(Phi.rows(), Phi.rows()) - Phic, Gc);
    if (!(std::abs(modal(z) - ref) <= 1e-9 * std::abs(ref))) return fallback();
  }
  // T_i = Σ_m r_m·conj(z_i − λ_m)/|z_i − λ_m|², mode by mode over the whole grid (independent
  // frequencies: the inner loop vectorises).
  const std::size_t nf = grid.size();
  std::vector<double> T_re(nf, 0.0), T_im(nf, 0.0);
  const double* zr = grid.z_re.data();
  const double* zi = grid.z_im.data();
  for (Eigen::Index m = 0; m < lam.size(); ++m) {
    const double lr = lam(m).real(), li = lam(m).imag(), rr = res(m).real(), ri = res(m).imag();
    for (std::size_t i = 0; i < nf; ++i) {
      const double dr = zr[i] - lr, di = zi[i] - li, inv = 1.0 / (dr * dr + di * di);
      T_re[i] += (rr * dr + ri * di) * inv;
      T_im[i] += (ri * dr - rr * di) * inv;
    }
  }
  return detail::learning_sweep(grid, model, model_lag_s, c_hat, gamma, T_re.data(), T_im.data(), modal(grid.z_dc));
}
// The same, building the grid (n_freq frequencies; gamma_max_only: the band Q ≥ 1e-6).
[[nodiscard]] inline LearningCheck learning_convergence(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est,
                                                        double kv, double r, const LoopPlant& model, double model_lag_s,
                                                        double c_hat, double gamma, double q_sigma_s, int n_freq = 600,
                                                        bool gamma_max_only = false) {
  detail::check_learning_input(c_hat, q_sigma_s, n_freq);
  return learning_convergence(LearningGrid(t.dt_s, q_sigma_s, n_freq, gamma_max_only), pl, t, est, kv, r, model,
                              model_lag_s, c_hat, gamma);
}

}  // namespace pmilc::core
