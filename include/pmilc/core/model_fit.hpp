// THE parameter estimator of model (1) (issue 15; issue 14's trial-domain θ̂ is its small case).
// Batch least squares from sampled data: position x = x_s − x0 (x0 = the rest position under P0,
// as the sensor is calibrated), the valve command, the tick, the known load and friction.
//
//   fit_model():  the whole three-element model (1): F(P) = F1 P + F0, K(P) per spring branch with
//                 the switch pressure found in the data, B(P) per inflation/deflation branch, the
//                 valve lag τ̂, and x0. Equation error of (1) integrated over windows
//                 (model_fit_regression.hpp), linear in the coefficients of B, K and
//                 G_s(P) = F(P) − M g − K_s(P) x0 per spring branch s; F and x0 then follow from
//                 the four G/K equations (both branches needed: with one, F and x0 are not
//                 separable — x_s is not measured, only x). τ̂ and the switch pressure are
//                 separable: a 1-D search each with the least squares inside.
//   fit_scales(): θ = (F, K, B scale factors against a nominal model, τ̂): the same regression
//                 with three columns — one trial of data is enough (issue 14).
//
// Every parameter comes with a standard error and a 95 % interval (coefficients: from the
// residual covariance, conditional on τ̂ and the switch; τ̂ and the switch: profile likelihood)
// and an `identified` flag: a parameter the data do not excite is NaN and not identified, never
// guessed. The residual on held-back blocks (every `holdout_every`-th block of the log, so that
// every phase of an excitation is represented) is both the equation error and the output error
// of the fitted model simulated open loop over each held-back block.
// Configure-time / between-trials code: allocates, never on the RT thread.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "pmilc/core/model_fit_regression.hpp"
#include "pmilc/core/model_fit_sim.hpp"
#include "pmilc/core/model_fit_valve.hpp"
#include "pmilc/core/physical_model.hpp"

namespace pmilc::core {

struct ModelFitData {
  std::span<const double> x_m;            // measured x = x_s − x0 [m] read at tick k
  std::span<const double> command_Pa;     // valve command written at tick k [Pa]
  std::span<const std::uint8_t> valid;    // optional: 0 = sample k not usable (stale, gap); empty = all
  double dt_s = 1e-3;
  double mass_kg = 49.0 / kStandardGravity;  // known load M
  double gravity_mps2 = kStandardGravity;
  int measurement_delay_ticks = 0;        // x_m[k] is the state of tick k − d
  double initial_pressure_Pa = model_fit_detail::kNaN;  // valve state before tick 0; NaN = command_Pa[0]
  FitValve valve{};                       // known valve properties (τ is fitted)
  KnownFriction friction{};               // known friction d(x), physical sign
};

struct ModelFitOptions {
  double lag_min_s = 0.0, lag_max_s = 0.05;
  double lag_grid_s = 1e-3;               // coarse grid before the golden-section refinement
  double window_s = 0.1;                  // integration window of (1)
  double derivative_half_width_s = 0.015; // ±h of the local slope for the window-end velocities
  double smooth_half_width_s = 0.02;      // ±m of the position's Savitzky–Golay smoothing (0 = raw)
  double holdout_block_s = 2.0;           // blocks of this length; every holdout_every-th is held back
  int holdout_every = 5;                  // < 2: nothing held back
  int min_branch_windows = 40;            // a branch seen in fewer windows is not excited
  double min_branch_span_Pa = 2e4;        // an affine branch seen over a narrower pressure span: unidentified
  double max_rel_stderr = 0.01;           // identified: 1σ of the function ≤ this fraction at both ends of its span
  double max_lag_halfwidth_s = 1e-3;      // identified: 95 % interval of τ̂ within ±this
  bool fit_switch_pressure = true;
  double switch_pressure_Pa = 1.75528e5;  // start of the search; the value used when not fitted
  // F's zero-force pressure P_zero = −F0/F1 [Pa], taken from the prior model ((44): 61 167 Pa). With one
  // load and a heavily damped muscle, (F − M g, K, B) scaled by a common factor (F0 moving to keep M g)
  // fit the data alike up to the inertia term, which is too small to fix the scale (measured: 17 %
  // off on noise-free data); fixing P_zero removes exactly that direction. Scaled muscles keep it.
  double force_zero_pressure_Pa = 146.8 / 0.0024;
  double x0_min_m = 0.005, x0_max_m = 0.1;  // search range of the rest position x0 under P0 [m]
  // fit_scales only: the box of plausible factors (outside it: not identified, held at the prior),
  // and the lag used when the data do not identify it (NaN: the unidentified estimate is used).
  double scale_min = 0.5, scale_max = 1.5;
  double prior_lag_s = model_fit_detail::kNaN;
};

struct FitParameter {
  double value = model_fit_detail::kNaN;
  double stderr_ = model_fit_detail::kNaN;  // 1σ
  double lo = model_fit_detail::kNaN, hi = model_fit_detail::kNaN;  // 95 % interval
  bool identified = false;
};

// One affine function of pressure of (1), on one branch.
struct AffineFit {
  FitParameter slope, offset;
  double P_lo_Pa = model_fit_detail::kNaN, P_hi_Pa = model_fit_detail::kNaN;  // excited span
  std::size_t windows = 0;
  double rel_stderr = model_fit_detail::kNaN;  // max 1σ/|value| at the span's ends
  bool identified = false;
};

struct FitResidual {
  double fit_rms_Ns = model_fit_detail::kNaN;        // equation error per window on the fit data [N·s]
  double heldback_rms_Ns = model_fit_detail::kNaN;   // the same on held-back windows
  double heldback_rms_m = model_fit_detail::kNaN;    // output error: fitted model open loop vs measured x
  double heldback_max_m = model_fit_detail::kNaN;
  std::size_t fit_windows = 0, heldback_windows = 0;
};

struct ModelFitResult {
  std::vector<std::string> missing;  // what the data lack, one phrase each ("the deflation branch was never excited")
  PhysicalParams params{};           // the fitted model (NaN where not identified); mass = the known load
  AffineFit force, spring_low, spring_high, damping_inflation, damping_deflation;
  FitParameter switch_pressure_Pa, lag_s, x0_m;
  FitResidual residual;
  [[nodiscard]] bool complete() const noexcept { return missing.empty(); }
  [[nodiscard]] std::string error() const {
    std::string s;
    for (const std::string& m : missing) s += (s.empty() ? "" : "; ") + m;
    return s;
  }
};

struct ScaleFitResult {
  std::vector<std::string> missing;
  FitParameter force, spring, damping, lag_s;  // scale factors of F, K, B (slope and offset alike); τ̂ [s]
  FitResidual residual;
};

namespace model_fit_detail {

inline constexpr double kPs = 1e5;
enum FreeCol : int { fKl1, fKl0, fKh1, fKh0, fGl1, fGl0, fGh1, fGh0, fBi1, fBi0, fBd1, fBd0, kFreeCols };
enum Col : int { F1, Kl1, Kl0, Kh1, Kh0, Bi1, Bi0, Bd1, Bd0, kCols };
enum Branch : int { kLow, kHigh, kInfl, kDefl };

// Every window's free row and known side M Δv + friction, for one (τ̂, switch); the branches it touches.
struct FreeRows {
  double lag = kNaN, thr = kNaN;
  Eigen::MatrixXd A;                // windows × kFreeCols
  Eigen::VectorXd known;
  std::vector<std::uint8_t> touch;  // bit b: the window's ticks touch branch b
  double span[4][2];                // per branch: min/max applied P over the fit windows
  std::size_t n[4] = {};            // fit windows touching each branch
  bool on[4] = {};                  // seen in ≥ min_branch_windows fit windows
  std::uint8_t allowed = 0;         // bits of the branches that are on
};

struct Problem {
  const ModelFitData& d;
  const ModelFitOptions& o;
  Aligned a;
  std::vector<Window> windows;
  std::size_t W = 0;
  std::vector<double> P;
  std::vector<DampingBranch> branch;
  double cached_lag = kNaN;
  FreeRows rows;  // cache of free_rows()

  Problem(const ModelFitData& data, const ModelFitOptions& opt) : d(data), o(opt) {
    W = static_cast<std::size_t>(std::max(2.0, std::round(o.window_s / d.dt_s)));
    const int h = static_cast<int>(std::max(1.0, std::round(o.derivative_half_width_s / d.dt_s)));
    a = align(d.x_m, d.valid, d.measurement_delay_ticks, d.dt_s, h,
              static_cast<int>(std::round(o.smooth_half_width_s / d.dt_s)));
    const auto block = static_cast<std::size_t>(std::max(1.0, std::round(o.holdout_block_s / (static_cast<double>(W) * d.dt_s))));
    windows = make_windows(a, W, block, o.holdout_every);
  }
  void pressures(double lag_s) {
    if (lag_s == cached_lag) return;
    const double p0 = std::isfinite(d.initial_pressure_Pa) ? d.initial_pressure_Pa
                                                           : (d.command_Pa.empty() ? 0.0 : d.command_Pa[0]);
    applied_pressures(d.command_Pa, d.dt_s, d.valve, lag_s, p0, P, branch);
    cached_lag = lag_s;
  }
  // The known left side of a window: M (v_b − v_a) + friction.
  [[nodiscard]] double known_lhs(std::size_t s) const {
    const double M = d.mass_kg;
    double lhs = M * (a.v[s + W] - a.v[s]);
    if (d.friction.viscous_per_s > 0.0) lhs += M * d.friction.viscous_per_s * (a.x[s + W] - a.x[s]);
    if (d.friction.coulomb_mps2 > 0.0) {
      double sg = 0.0;
      for (std::size_t k = s; k < s + W; ++k) {
        const double v = 0.5 * (a.x[k + 1] - a.x[k]);  // direction of motion over the tick
        const double vs = std::isfinite(a.v[k]) ? a.v[k] : v;
        sg += vs > 0.0 ? 1.0 : (vs < 0.0 ? -1.0 : 0.0);
      }
      lhs += M * d.friction.coulomb_mps2 * sg * d.dt_s;
    }
    return lhs;
  }
};

// The regression of (1) over the windows, in two forms built from the same window sums
// (pressure in units of kPs inside the regression, for its conditioning):
//  free:  K_s on x per spring branch, G_s(P) = F(P) − M g − K_s(P)·x0 per spring branch, B per
//         damping branch — linear, without x0 and P_zero. The searches for τ̂ and the switch run on it:
//         x0 is no search variable there, so no x0 basin can trap them (on the full form, a search
//         started at a τ̂ 8 ms off preferred x0 at its bound to the narrow true basin: light loads).
//  full:  F1 (F0 = −F1·P_zero), K_s on x_s = x + x0, B per damping branch, for a given x0 — the free
//         row mapped: K_s (x + x0) = K_s x + x0 K_s, F − M g = F1 (P − P_zero) − M g.
inline const FreeRows& free_rows(Problem& pr, double lag_s, double thr_Pa) {
  FreeRows& R = pr.rows;
  if (R.lag == lag_s && R.thr == thr_Pa) return R;
  pr.pressures(lag_s);
  const double dt = pr.d.dt_s;
  const auto nw = static_cast<Eigen::Index>(pr.windows.size());
  R.A.setZero(nw, kFreeCols);
  R.known.resize(nw);
  R.touch.assign(pr.windows.size(), 0);
  for (auto& s : R.span) { s[0] = 1e300; s[1] = -1e300; }
  for (std::size_t& c : R.n) c = 0;
  for (std::size_t i = 0; i < pr.windows.size(); ++i) {
    const Window& w = pr.windows[i];
    double acc[kFreeCols] = {};
    std::uint8_t t = 0;
    for (std::size_t k = w.first; k < w.first + pr.W; ++k) {
      const double P = pr.P[k], p = P / kPs, xm = 0.5 * (pr.a.x[k] + pr.a.x[k + 1]), dx = pr.a.x[k + 1] - pr.a.x[k];
      const int sb = P <= thr_Pa ? kLow : kHigh, db = pr.branch[k] == DampingBranch::inflation ? kInfl : kDefl;
      const int g = 2 * sb, bb = 2 * (db - kInfl);
      acc[fKl1 + g] -= dt * p * xm;
      acc[fKl0 + g] -= dt * xm;
      acc[fGl1 + g] += dt * p;
      acc[fGl0 + g] += dt;
      acc[fBi1 + bb] -= p * dx;
      acc[fBi0 + bb] -= dx;
      t |= static_cast<std::uint8_t>((1u << sb) | (1u << db));
      if (!w.held_back)
        for (int b : {sb, db}) { R.span[b][0] = std::min(R.span[b][0], P); R.span[b][1] = std::max(R.span[b][1], P); }
    }
    const auto r = static_cast<Eigen::Index>(i);
    for (int c = 0; c < kFreeCols; ++c) R.A(r, c) = acc[c];
    R.known(r) = pr.known_lhs(w.first);
    R.touch[i] = t;
    if (!w.held_back)
      for (int b = 0; b < 4; ++b) R.n[b] += (t >> b) & 1u;
  }
  R.allowed = 0;
  for (int b = 0; b < 4; ++b) {
    R.on[b] = R.n[b] >= static_cast<std::size_t>(pr.o.min_branch_windows);
    R.allowed |= static_cast<std::uint8_t>(R.on[b] ? (1u << b) : 0u);
  }
  R.lag = lag_s;
  R.thr = thr_Pa;
  return R;
}

// Windows (fit or held back) whose ticks touch only branches that are on.
inline std::vector<std::size_t> usable_windows(const Problem& pr, const FreeRows& R, bool held_back) {
  std::vector<std::size_t> u;
  for (std::size_t i = 0; i < pr.windows.size(); ++i)
    if (pr.windows[i].held_back == held_back && (R.touch[i] & ~R.allowed) == 0) u.push_back(i);
  return u;
}

// The full form's rows (and known sides, + M g T_w) of windows `which`, for x0 and P_zero.
inline void full_rows(const Problem& pr, const FreeRows& R, const std::vector<std::size_t>& which, double x0_m,
                      double P_zero_Pa, Eigen::MatrixXd& A, Eigen::VectorXd& b) {
  const auto n = static_cast<Eigen::Index>(which.size());
  A.resize(n, kCols);
  b.resize(n);
  const double Mg = pr.d.mass_kg * pr.d.gravity_mps2, pz = P_zero_Pa / kPs;
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto f = R.A.row(static_cast<Eigen::Index>(which[static_cast<std::size_t>(r)]));
    A(r, F1) = f(fGl1) + f(fGh1) - pz * (f(fGl0) + f(fGh0));
    A(r, Kl1) = f(fKl1) - x0_m * f(fGl1);
    A(r, Kl0) = f(fKl0) - x0_m * f(fGl0);
    A(r, Kh1) = f(fKh1) - x0_m * f(fGh1);
    A(r, Kh0) = f(fKh0) - x0_m * f(fGh0);
    for (int c = 0; c < 4; ++c) A(r, Bi1 + c) = f(fBi1 + c);
    b(r) = R.known(static_cast<Eigen::Index>(which[static_cast<std::size_t>(r)])) + Mg * (f(fGl0) + f(fGh0));
  }
}

struct FullEval {
  LsSolution ls;
  std::vector<bool> active;
  std::size_t n_low = 0, n_high = 0, n_infl = 0, n_defl = 0;  // fit windows touching each branch
  double span[4][2];  // per branch (low, high, infl, defl): min/max P of the fit windows
};

inline FullEval counts(const FreeRows& R, int cols) {
  FullEval e;
  std::copy(&R.span[0][0], &R.span[0][0] + 8, &e.span[0][0]);
  e.n_low = R.n[kLow]; e.n_high = R.n[kHigh]; e.n_infl = R.n[kInfl]; e.n_defl = R.n[kDefl];
  e.active.assign(static_cast<std::size_t>(cols), false);
  return e;
}

// (1) integrated over each window, full form: M Δv + M g T_w + friction = F1 Σ(P − P_zero)dt − Σ K(P)(x̄ + x0)dt − Σ B(P)Δx.
// Windows touching a branch seen in fewer than min_branch_windows fit windows are left out.
inline FullEval eval_full(Problem& pr, double lag_s, double thr_Pa, double x0_m, double P_zero_Pa,
                          bool counts_only = false) {
  const FreeRows& R = free_rows(pr, lag_s, thr_Pa);
  FullEval e = counts(R, kCols);
  e.active[F1] = R.on[kLow] || R.on[kHigh];
  for (int c : {Kl1, Kl0}) e.active[c] = R.on[kLow];
  for (int c : {Kh1, Kh0}) e.active[c] = R.on[kHigh];
  for (int c : {Bi1, Bi0}) e.active[c] = R.on[kInfl];
  for (int c : {Bd1, Bd0}) e.active[c] = R.on[kDefl];
  if (counts_only) return e;
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  full_rows(pr, R, usable_windows(pr, R, false), x0_m, P_zero_Pa, A, b);
  e.ls = solve_ls(A, b, e.active);
  return e;
}

// The free form's least squares for (τ̂, switch).
inline FullEval eval_free(Problem& pr, double lag_s, double thr_Pa) {
  const FreeRows& R = free_rows(pr, lag_s, thr_Pa);
  FullEval e = counts(R, kFreeCols);
  for (int c : {fKl1, fKl0, fGl1, fGl0}) e.active[c] = R.on[kLow];
  for (int c : {fKh1, fKh0, fGh1, fGh0}) e.active[c] = R.on[kHigh];
  for (int c : {fBi1, fBi0}) e.active[c] = R.on[kInfl];
  for (int c : {fBd1, fBd0}) e.active[c] = R.on[kDefl];
  const std::vector<std::size_t> u = usable_windows(pr, R, false);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(u.size()), kFreeCols);
  Eigen::VectorXd b(static_cast<Eigen::Index>(u.size()));
  for (std::size_t r = 0; r < u.size(); ++r) {
    A.row(static_cast<Eigen::Index>(r)) = R.A.row(static_cast<Eigen::Index>(u[r]));
    b(static_cast<Eigen::Index>(r)) = R.known(static_cast<Eigen::Index>(u[r]));
  }
  e.ls = solve_ls(A, b, e.active);
  return e;
}

// x0 from a free solution: F − M g = G_s + x0 K_s on both spring branches, so G_l − G_h = −x0 (K_l − K_h)
// (the common scale of K, G, B, which one load hardly fixes, cancels). Least squares over the excited span.
// With one spring branch: its G_s(P) + M g = F1 (P − P_zero) − x0 K_s(P), given P_zero.
inline double x0_from_free(const FullEval& e, double Mg, double P_zero_Pa) {
  const Eigen::VectorXd& t = e.ls.theta;
  auto K = [&](int s, double P) { return t(fKl1 + 2 * s) * P / kPs + t(fKl0 + 2 * s); };
  auto G = [&](int s, double P) { return t(fGl1 + 2 * s) * P / kPs + t(fGl0 + 2 * s); };
  const bool both = e.active[fKl0] && e.active[fKh0];
  const int s = e.active[fKl0] ? kLow : kHigh;
  const double lo = both ? std::min(e.span[kLow][0], e.span[kHigh][0]) : e.span[s][0];
  const double hi = both ? std::max(e.span[kLow][1], e.span[kHigh][1]) : e.span[s][1];
  double n00 = 0, n01 = 0, n11 = 0, r0 = 0, r1 = 0;
  for (int i = 0; i <= 20; ++i) {
    const double P = lo + (hi - lo) * i / 20.0;
    if (both) {  // one unknown: x0
      const double dK = K(kLow, P) - K(kHigh, P), dG = G(kLow, P) - G(kHigh, P);
      n11 += dK * dK;
      r1 -= dK * dG;
    } else {  // (F1, x0): F1 (P − P_zero) − x0 K_s(P) = G_s(P) + M g
      const double a0 = P - P_zero_Pa, a1 = -K(s, P), y = G(s, P) + Mg;
      n00 += a0 * a0; n01 += a0 * a1; n11 += a1 * a1; r0 += a0 * y; r1 += a1 * y;
    }
  }
  if (both) return r1 / n11;
  return (n00 * r1 - n01 * r0) / (n00 * n11 - n01 * n01);
}

// Equation-error RMS of θ on the held-back windows (full form) [N·s].
inline double heldback_eq_rms_full(Problem& pr, const Eigen::VectorXd& th, double lag_s, double thr_Pa, double x0_m,
                                   double P_zero_Pa, std::size_t& count) {
  const FreeRows& R = free_rows(pr, lag_s, thr_Pa);
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  full_rows(pr, R, usable_windows(pr, R, true), x0_m, P_zero_Pa, A, b);
  count = static_cast<std::size_t>(A.rows());
  return count ? std::sqrt((A * th - b).squaredNorm() / static_cast<double>(count)) : kNaN;
}

// Output error of a parameter set on the held-back blocks: each run of consecutive held-back
// windows simulated open loop from its first (smoothed) sample [m].
inline void heldback_output_error(Problem& pr, const PhysicalParams& p, double x0_m, double lag_s, FitResidual& r) {
  pr.pressures(lag_s);
  double ss = 0.0, mx = 0.0;
  std::size_t n = 0;
  std::vector<double> xs;
  std::size_t i = 0;
  while (i < pr.windows.size()) {
    if (!pr.windows[i].held_back) { ++i; continue; }
    std::size_t j = i;
    while (j + 1 < pr.windows.size() && pr.windows[j + 1].held_back &&
           pr.windows[j + 1].first == pr.windows[j].first + pr.W)
      ++j;
    const std::size_t first = pr.windows[i].first, count = pr.windows[j].first + pr.W - first;
    xs.assign(count + 1, 0.0);
    simulate_model(p, x0_m, pr.d.friction, pr.P, pr.branch, first, count, pr.d.dt_s, pr.a.x[first], pr.a.v[first], xs);
    for (std::size_t k = 1; k <= count; ++k) {
      const double e = xs[k] - pr.a.x[first + k];
      ss += e * e;
      mx = std::max(mx, std::abs(e));
      ++n;
    }
    i = j + 1;
  }
  r.heldback_rms_m = n ? std::sqrt(ss / static_cast<double>(n)) : kNaN;
  r.heldback_max_m = n ? mx : kNaN;
}

inline FitParameter parameter(double v, double var, bool identified) {
  // The estimate is kept even when not identified (diagnostics: its interval shows why);
  // ModelFitResult::params holds NaN for it.
  FitParameter f;
  f.identified = identified && std::isfinite(v) && std::isfinite(var);
  f.value = v;
  f.stderr_ = std::sqrt(std::max(0.0, var));
  f.lo = v - 1.96 * f.stderr_;
  f.hi = v + 1.96 * f.stderr_;
  return f;
}

// One affine branch from its columns (slope in 1/kPs units), over its excited span.
inline AffineFit affine(const LsSolution& ls, int c1, int c0, bool active, const double span[2], std::size_t windows,
                        const ModelFitOptions& o) {
  AffineFit a;
  a.windows = windows;
  if (!active || !ls.ok) return a;
  a.P_lo_Pa = span[0];
  a.P_hi_Pa = span[1];
  const double s = ls.theta(c1) / kPs, off = ls.theta(c0);
  const double vs = ls.cov(c1, c1) / (kPs * kPs), vo = ls.cov(c0, c0), cso = ls.cov(c1, c0) / kPs;
  double rel = 0.0;
  for (double P : {span[0], span[1]}) {
    const double val = s * P + off, var = P * P * vs + 2 * P * cso + vo;
    rel = std::max(rel, std::sqrt(std::max(0.0, var)) / std::abs(val));
  }
  a.rel_stderr = rel;
  a.identified = (span[1] - span[0]) >= o.min_branch_span_Pa && rel <= o.max_rel_stderr;
  a.slope = parameter(s, vs, a.identified);
  a.offset = parameter(off, vo, a.identified);
  return a;
}

inline FitParameter profiled(double value, double lo, double hi, bool identified) {
  FitParameter f;
  f.value = value;
  f.lo = lo;
  f.hi = hi;
  f.stderr_ = (hi - lo) / (2 * 1.96);
  f.identified = identified;
  return f;
}

}  // namespace model_fit_detail

inline ModelFitResult fit_model(const ModelFitData& data, const ModelFitOptions& opt = {}) {
  namespace D = model_fit_detail;
  ModelFitResult R;
  R.params.mass_kg = data.mass_kg;
  R.params.gravity_mps2 = data.gravity_mps2;
  if (data.command_Pa.size() != data.x_m.size() || !(data.dt_s > 0.0) || !(data.mass_kg > 0.0)) {
    R.missing.push_back("positions and commands of equal length, dt > 0 and a load mass > 0");
    return R;
  }
  D::Problem pr(data, opt);
  std::size_t n_fit = 0;
  for (const D::Window& w : pr.windows) n_fit += !w.held_back;
  const auto min_total = static_cast<std::size_t>(2 * opt.min_branch_windows);
  if (n_fit < min_total) {
    R.missing.push_back("enough usable samples: " + std::to_string(n_fit * pr.W) + " ticks in fit windows, at least " +
                        std::to_string(min_total * pr.W) + " needed");
    return R;
  }
  const double Pz = opt.force_zero_pressure_Pa;
  const double lag_start = std::clamp(0.01, opt.lag_min_s, opt.lag_max_s);
  double thr = opt.switch_pressure_Pa, x0 = std::clamp(0.035, opt.x0_min_m, opt.x0_max_m);
  const D::FullEval probe = D::eval_full(pr, lag_start, thr, x0, Pz, true);
  const bool both_springs = probe.active[D::Kl0] && probe.active[D::Kh0];
  const bool fit_switch = opt.fit_switch_pressure && both_springs;
  auto rss = [&](double lag, double t, double x) {
    const D::FullEval e = D::eval_full(pr, lag, t, x, Pz);
    return e.ls.ok ? e.ls.rss : 1e300;
  };
  // Switch search range: where both sides keep min_branch_windows fit windows.
  double thr_lo = thr, thr_hi = thr;
  if (fit_switch) {
    pr.pressures(lag_start);
    std::vector<double> Ps;
    for (const D::Window& w : pr.windows)
      if (!w.held_back) Ps.push_back(pr.P[w.first + pr.W / 2]);
    std::sort(Ps.begin(), Ps.end());
    const auto m = static_cast<std::size_t>(opt.min_branch_windows);
    thr_lo = Ps[m];
    thr_hi = Ps[Ps.size() - 1 - m];
  }
  const int lag_points =
      std::max(2, static_cast<int>(std::round((opt.lag_max_s - opt.lag_min_s) / opt.lag_grid_s)) + 1);
  const double lag_tol = 2e-6, x0_tol = 1e-6, thr_tol = 20.0;
  // x0 profiled out: for each (τ̂, switch), the full form's best x0 within ±kX0Window of the free form's
  // estimate (scale-free; within 0.6 mm of the truth at every τ̂ of 0–50 ms on a 36 N muscle). Never a
  // search over x0's whole range: the free form is the full form's limit x0 → ∞ (K_s x0 → −G_s) with
  // the common scale of K, G, B free again, so the full form's RSS falls towards the free form's, below
  // the truth's, as x0 grows (the light-load muscles of session 6 ended at x0 = 100 mm). Near the truth
  // the RSS in x0 is narrow (×11 at 1.8 mm off on that muscle): a coordinate descent in (τ̂, switch, x0)
  // stalled in its valley's side, hence the profile.
  constexpr double kX0Window = 2e-3;
  auto x0_at = [&](double lag_s, double t) {
    const D::FullEval fe = D::eval_free(pr, lag_s, t);
    const double xf = fe.ls.ok ? D::x0_from_free(fe, data.mass_kg * data.gravity_mps2, Pz) : D::kNaN;
    if (!(xf > opt.x0_min_m && xf < opt.x0_max_m)) return D::kNaN;
    return D::grid_golden_min([&](double y) { return rss(lag_s, t, y); }, std::max(opt.x0_min_m, xf - kX0Window),
                              std::min(opt.x0_max_m, xf + kX0Window), 11, x0_tol);
  };
  auto rss_p = [&](double lag_s, double t) {
    const double x = x0_at(lag_s, t);
    return std::isfinite(x) ? rss(lag_s, t, x) : 1e300;
  };
  // A grid + golden-section step that never leaves a better current value (coordinate descent).
  auto descend = [](auto&& f, double current, double lo, double hi, int points, double tol) {
    const double t = D::grid_golden_min(f, lo, hi, points, tol);
    return f(t) <= f(current) ? t : current;
  };
  // The switch's basin is ≈ ±1 kPa wide (a tick on the wrong branch costs ΔK·x_s ≈ 100 N; measured: RSS
  // ×7 at 1 kPa off on a 47 N muscle, ×30 at 3 kPa): a 0.5 kPa grid within ±kSwitchBand of the prior's
  // switch, then an 80-point grid over the whole range (a switch far from the prior's; kept only if better).
  constexpr double kSwitchBand = 3e4, kSwitchGrid = 500.0;
  double lag = lag_start;
  auto lag_search = [&](double lo, double hi, int points) {
    return descend([&](double t) { return rss_p(t, thr); }, lag, std::max(opt.lag_min_s, lo), std::min(opt.lag_max_s, hi),
                   points, lag_tol);
  };
  lag = lag_search(opt.lag_min_s, opt.lag_max_s, lag_points);
  if (fit_switch) {
    const double blo = std::max(thr_lo, thr - kSwitchBand), bhi = std::min(thr_hi, thr + kSwitchBand);
    thr = descend([&](double t) { return rss_p(lag, t); }, thr, blo, bhi,
                  static_cast<int>(std::ceil((bhi - blo) / kSwitchGrid)) + 1, thr_tol);
    thr = descend([&](double t) { return rss_p(lag, t); }, thr, thr_lo, thr_hi, 80, thr_tol);
    lag = lag_search(lag - 5 * opt.lag_grid_s, lag + 5 * opt.lag_grid_s, 11);
  }
  for (int pass = 0; pass < 2; ++pass) {
    if (fit_switch)
      thr = descend([&](double t) { return rss_p(lag, t); }, thr, std::max(thr_lo, thr - 2e3), std::min(thr_hi, thr + 2e3), 9,
                    thr_tol);
    lag = lag_search(lag - 2 * opt.lag_grid_s, lag + 2 * opt.lag_grid_s, 9);
  }
  const double x0_placed = x0_at(lag, thr);  // NaN: the data do not place it (x0 then not identified)
  if (std::isfinite(x0_placed)) x0 = x0_placed;
  const D::FullEval e = D::eval_full(pr, lag, thr, x0, Pz);
  if (!e.ls.ok) {
    R.missing.push_back("data that determine the model: the least squares is singular (too little excitation)");
    return R;
  }
  // τ̂, the switch and x0: profile-likelihood intervals.
  double lo = 0, hi = 0;
  D::profile_interval([&](double t) { return rss_p(t, thr); }, lag, e.ls.rss, e.ls.dof, opt.lag_min_s, opt.lag_max_s,
                      2e-5, lo, hi);
  R.lag_s = D::profiled(lag, lo, hi, std::max(hi - lag, lag - lo) <= opt.max_lag_halfwidth_s && hi < opt.lag_max_s);
  D::profile_interval([&](double x) { return rss(lag, thr, x); }, x0, e.ls.rss, e.ls.dof, opt.x0_min_m, opt.x0_max_m,
                      1e-6, lo, hi);
  R.x0_m = D::profiled(x0, lo, hi, std::isfinite(x0_placed) && lo > opt.x0_min_m && hi < opt.x0_max_m);
  if (fit_switch) {
    D::profile_interval([&](double t) { return rss_p(lag, t); }, thr, e.ls.rss, e.ls.dof, thr_lo, thr_hi, 50.0, lo, hi);
    R.switch_pressure_Pa = D::profiled(thr, lo, hi, lo > thr_lo && hi < thr_hi);
  }
  R.spring_low = D::affine(e.ls, D::Kl1, D::Kl0, e.active[D::Kl0], e.span[0], e.n_low, opt);
  R.spring_high = D::affine(e.ls, D::Kh1, D::Kh0, e.active[D::Kh0], e.span[1], e.n_high, opt);
  R.damping_inflation = D::affine(e.ls, D::Bi1, D::Bi0, e.active[D::Bi0], e.span[2], e.n_infl, opt);
  R.damping_deflation = D::affine(e.ls, D::Bd1, D::Bd0, e.active[D::Bd0], e.span[3], e.n_defl, opt);
  {  // F(P) = F1 (P − P_zero)
    AffineFit& f = R.force;
    f.windows = e.ls.rows;
    f.P_lo_Pa = std::min(e.span[0][0], e.span[1][0]);
    f.P_hi_Pa = std::max(e.span[0][1], e.span[1][1]);
    const double s1 = e.ls.theta(D::F1) / D::kPs, v1 = e.ls.cov(D::F1, D::F1) / (D::kPs * D::kPs);
    f.rel_stderr = std::sqrt(v1) / std::abs(s1);
    f.identified = e.active[D::F1] && f.rel_stderr <= opt.max_rel_stderr && R.x0_m.identified;
    f.slope = D::parameter(s1, v1, f.identified);
    f.offset = D::parameter(-s1 * Pz, v1 * Pz * Pz, f.identified);
  }
  if (!e.active[D::Kl0]) R.missing.push_back("the low spring branch (P below the switch pressure) was never excited");
  else if (!R.spring_low.identified) R.missing.push_back("the low spring branch was excited too little to identify K (span or scatter)");
  if (!e.active[D::Kh0]) R.missing.push_back("the high spring branch (P above the switch pressure) was never excited");
  else if (!R.spring_high.identified) R.missing.push_back("the high spring branch was excited too little to identify K (span or scatter)");
  if (!e.active[D::Bi0]) R.missing.push_back("the inflation branch was never excited");
  else if (!R.damping_inflation.identified) R.missing.push_back("the inflation branch was excited too little to identify B");
  if (!e.active[D::Bd0]) R.missing.push_back("the deflation branch was never excited");
  else if (!R.damping_deflation.identified) R.missing.push_back("the deflation branch was excited too little to identify B");
  if (!R.force.identified) R.missing.push_back("enough static range to identify F and the rest position x0");
  if (!R.lag_s.identified) R.missing.push_back("fast pressure changes to identify the valve lag (steps or a multisine)");
  if (fit_switch && !R.switch_pressure_Pa.identified) R.missing.push_back("pressures on both sides of the spring switch to locate it");

  auto put = [](AffineInPressure& dst, const AffineFit& f) {
    dst.slope = f.identified ? f.slope.value : D::kNaN;
    dst.offset = f.identified ? f.offset.value : D::kNaN;
  };
  put(R.params.spring_low, R.spring_low);
  put(R.params.spring_high, R.spring_high);
  put(R.params.damping_inflation, R.damping_inflation);
  put(R.params.damping_deflation, R.damping_deflation);
  put(R.params.force, R.force);
  R.params.spring_threshold_Pa = fit_switch ? thr : opt.switch_pressure_Pa;

  R.residual.fit_windows = e.ls.rows;
  R.residual.fit_rms_Ns = std::sqrt(e.ls.rss / static_cast<double>(e.ls.rows));
  R.residual.heldback_rms_Ns = D::heldback_eq_rms_full(pr, e.ls.theta, lag, thr, x0, Pz, R.residual.heldback_windows);
  if (R.complete()) D::heldback_output_error(pr, R.params, x0, lag, R.residual);
  return R;
}

inline constexpr unsigned kScaleF = 1u, kScaleK = 2u, kScaleB = 4u;  // fit_scales' free factors

// θ = (F, K, B scale factors, τ̂) against `nominal` (each scales slope and offset, as
// [plant.model_error] does), x calibrated to the rest position under P0_Pa. With x0 of the
// scaled model, (1) in x is linear in θ:
//   M ẍ + s_B B_n(P) ẋ + s_K K_n(P) x = s_F [F_n(P) − K_n(P) F_n(P0)/K_n(P0)] − M g [1 − K_n(P)/K_n(P0)].
// A factor whose relative 1σ exceeds 4·opt.max_rel_stderr, or that leaves [scale_min, scale_max],
// is not identified: it is held at `prior` (the caller's current θ̂: F, K, B) and the others are
// refitted with it fixed. An unidentified τ̂ is replaced by opt.prior_lag_s when given. A smooth
// trial (one slow cycle, no fast content) typically identifies few factors: the flags say which.
// One trial of a 0.5 Hz cycle pins the RATIOS of F, K, B but hardly their common scale (it shows only
// through M g·(1 − K(P)/K(P0)) over the trial's pressure span and the tiny inertia): measured on the
// sim, all three come out ×0.3–0.85 together. Hold one factor (free_factors without kScaleF, F from the
// identified [model]) for a trial-domain θ̂; the full experiment's wide pressure span pins all three.
inline ScaleFitResult fit_scales(const ModelFitData& data, const PhysicalParams& nominal, double P0_Pa,
                                 const ModelFitOptions& opt = {}, const double prior[3] = nullptr,
                                 unsigned free_factors = kScaleF | kScaleK | kScaleB) {
  namespace D = model_fit_detail;
  ScaleFitResult R;
  if (data.command_Pa.size() != data.x_m.size() || !(data.dt_s > 0.0) || !(data.mass_kg > 0.0)) {
    R.missing.push_back("positions and commands of equal length, dt > 0 and a load mass > 0");
    return R;
  }
  D::Problem pr(data, opt);
  std::vector<std::size_t> fit;
  for (std::size_t i = 0; i < pr.windows.size(); ++i)
    if (!pr.windows[i].held_back) fit.push_back(i);
  if (fit.size() < static_cast<std::size_t>(opt.min_branch_windows)) {
    R.missing.push_back("enough usable samples: " + std::to_string(fit.size() * pr.W) + " ticks");
    return R;
  }
  const double Mg = data.mass_kg * data.gravity_mps2, K0n = nominal.spring(P0_Pa), F0n = nominal.contraction_force(P0_Pa);
  const double one[3] = {1.0, 1.0, 1.0};
  const double* pri = prior ? prior : one;
  auto rows = [&](double lag, const std::vector<std::size_t>& which, Eigen::MatrixXd& A, Eigen::VectorXd& b) {
    pr.pressures(lag);
    A.setZero(static_cast<Eigen::Index>(which.size()), 3);
    b.resize(static_cast<Eigen::Index>(which.size()));
    const double dt = data.dt_s;
    for (std::size_t r = 0; r < which.size(); ++r) {
      const std::size_t s0 = pr.windows[which[r]].first;
      double cF = 0, cK = 0, cB = 0, known = 0;
      for (std::size_t k = s0; k < s0 + pr.W; ++k) {
        const double P = pr.P[k], Kn = nominal.spring(P);
        const double xm = 0.5 * (pr.a.x[k] + pr.a.x[k + 1]), dx = pr.a.x[k + 1] - pr.a.x[k];
        cF += dt * (nominal.contraction_force(P) - Kn * F0n / K0n);
        cK -= dt * Kn * xm;
        cB -= nominal.damping(P, pr.branch[k]) * dx;
        known += dt * Mg * (1.0 - Kn / K0n);
      }
      const auto ri = static_cast<Eigen::Index>(r);
      A(ri, 0) = cF; A(ri, 1) = cK; A(ri, 2) = cB;
      b(ri) = pr.known_lhs(s0) + known;
    }
  };
  std::vector<bool> active(3, true);
  for (int j = 0; j < 3; ++j) active[static_cast<std::size_t>(j)] = (free_factors >> j) & 1u;
  auto solve = [&](double lag) {
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    rows(lag, fit, A, b);
    for (int j = 0; j < 3; ++j)
      if (!active[static_cast<std::size_t>(j)]) b -= A.col(j) * pri[j];
    return D::solve_ls(A, b, active);
  };
  auto rss = [&](double lag) { const D::LsSolution s = solve(lag); return s.ok ? s.rss : 1e300; };
  const int lag_points = std::max(2, static_cast<int>(std::round((opt.lag_max_s - opt.lag_min_s) / opt.lag_grid_s)) + 1);
  // τ̂ with every factor free; its profile interval decides whether the data identify it.
  double lag = D::grid_golden_min(rss, opt.lag_min_s, opt.lag_max_s, lag_points, 2e-6);
  D::LsSolution s = solve(lag);
  if (!s.ok) { R.missing.push_back("data that determine the scale factors (singular least squares)"); return R; }
  double lo = 0, hi = 0;
  D::profile_interval(rss, lag, s.rss, s.dof, opt.lag_min_s, opt.lag_max_s, 2e-5, lo, hi);
  R.lag_s = D::profiled(lag, lo, hi, std::max(hi - lag, lag - lo) <= opt.max_lag_halfwidth_s && hi < opt.lag_max_s);
  if (!R.lag_s.identified) R.missing.push_back("fast pressure changes to identify the valve lag");
  const double lag_used = R.lag_s.identified || !std::isfinite(opt.prior_lag_s) ? lag : opt.prior_lag_s;
  // Factors the data do not pin (relative 1σ above 4·max_rel_stderr) or that leave the box are held
  // at the prior; the others are refitted with them fixed, until the set is stable.
  for (int pass = 0; pass < 3; ++pass) {
    s = solve(lag_used);
    if (!s.ok) break;
    bool changed = false;
    for (int j = 0; j < 3; ++j) {
      if (!active[static_cast<std::size_t>(j)]) continue;
      const double v = s.theta(j), rel = std::sqrt(s.cov(j, j)) / std::abs(v);
      if (!(rel <= 4 * opt.max_rel_stderr) || !(v >= opt.scale_min && v <= opt.scale_max)) {
        active[static_cast<std::size_t>(j)] = false;
        changed = true;
      }
    }
    if (!changed) break;
  }
  FitParameter* out[3] = {&R.force, &R.spring, &R.damping};
  static const char* names[3] = {"F", "K", "B"};
  for (int j = 0; j < 3; ++j) {
    const bool id = active[static_cast<std::size_t>(j)] && s.ok;
    *out[j] = D::parameter(id ? s.theta(j) : D::kNaN, id ? s.cov(j, j) : D::kNaN, id);
    if (!id) R.missing.push_back(std::string("excitation that identifies the ") + names[j] + " scale factor");
  }
  if (s.ok) {
    R.residual.fit_windows = s.rows;
    R.residual.fit_rms_Ns = std::sqrt(s.rss / static_cast<double>(s.rows));
    std::vector<std::size_t> held;
    for (std::size_t i = 0; i < pr.windows.size(); ++i)
      if (pr.windows[i].held_back) held.push_back(i);
    if (!held.empty()) {
      Eigen::MatrixXd A;
      Eigen::VectorXd b;
      rows(lag_used, held, A, b);
      Eigen::Vector3d th;
      for (int j = 0; j < 3; ++j) th(j) = active[static_cast<std::size_t>(j)] ? s.theta(j) : pri[j];
      R.residual.heldback_windows = held.size();
      const Eigen::VectorXd e = A * th - b;  // named: GCC 12's -Wuse-after-free misfires on the inline temporary
      R.residual.heldback_rms_Ns = std::sqrt(e.squaredNorm() / static_cast<double>(held.size()));
      PhysicalParams p = nominal;
      p.mass_kg = data.mass_kg;
      p.gravity_mps2 = data.gravity_mps2;
      for (AffineInPressure* a : {&p.force}) { a->slope *= th(0); a->offset *= th(0); }
      for (AffineInPressure* a : {&p.spring_low, &p.spring_high}) { a->slope *= th(1); a->offset *= th(1); }
      for (AffineInPressure* a : {&p.damping_inflation, &p.damping_deflation}) { a->slope *= th(2); a->offset *= th(2); }
      D::heldback_output_error(pr, p, p.equilibrium_contraction(P0_Pa), lag_used, R.residual);
    }
  }
  return R;
}

}  // namespace pmilc::core
