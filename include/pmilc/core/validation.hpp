// Configure-time validation of the RCILC parameters. Returns ALL violations, each a
// key (as in the TOML config, e.g. "controller.rcilc.kb2") and one clear line naming
// the value and what is allowed. Not real-time (allocates strings).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "pmilc/core/rcilc_paper.hpp"

namespace pmilc::core {

struct Violation {
  std::string key;      // e.g. "controller.rcilc.kb2"
  std::string message;  // one line: "controller.rcilc.kb2 = 0.05: must be ≤ ks2 − kc2 − κ1·kb1 = 0.03 (paper (15))"
};

// What the gains are checked against. The "needed" bounds come from the model
// (e.g. sup|u_r| from the physical model along the reference, |θ|sup from
// reduced_model_bounds()); pass them in, this file does not compute them.
struct RcilcValidationInput {
  RcilcGains gains;
  RcilcOptions options;
  double ks1 = 0.05;    // state constraint on |x1| [m], (9)
  double ks2 = 0.18;    // state constraint on |x2| [m/s], (9)
  double kc1 = 0.04;    // reference bound on |x_r1| [m], (5)
  double kc2 = 0.126;   // reference bound on |x_r2| [m/s], (5)
  double needed_u_ilc_bound = 0.0;                              // sup|u_r| the model needs [Pa]
  Eigen::Vector2d needed_theta_bound = Eigen::Vector2d::Zero(); // |θ_j|sup the model gives
  std::optional<double> model_g_inf;  // inf g(x) over the state box, if known: Property 1 needs g_min ≤ it
  std::size_t N = 1000; // ticks per trial
  double dt_s = 1e-3;   // tick period [s]
  double T_s = 1.0;     // trial period [s]
};

namespace detail {
[[nodiscard]] inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
}  // namespace detail

[[nodiscard]] inline std::vector<Violation> validate_rcilc(const RcilcValidationInput& in) {
  std::vector<Violation> v;
  auto add = [&v](const std::string& key, double value, const std::string& allowed) {
    v.push_back({key, key + " = " + detail::num(value) + ": " + allowed});
  };
  const std::string g = "controller.rcilc.";
  const RcilcGains& k = in.gains;
  auto positive = [&](const std::string& key, double value, const char* what) {
    if (!(value > 0.0) || !std::isfinite(value)) add(key, value, std::string("must be a finite number > 0 (") + what + ")");
  };
  auto non_negative = [&](const std::string& key, double value, const char* what) {
    if (!(value >= 0.0) || !std::isfinite(value)) add(key, value, std::string("must be a finite number ≥ 0 (") + what + ")");
  };

  positive("constraints.ks1", in.ks1, "state constraint on |x1| [m], (9)");
  positive("constraints.ks2", in.ks2, "state constraint on |x2| [m/s], (9)");
  positive("constraints.kc1", in.kc1, "reference bound on |x_r1| [m], (5)");
  positive("constraints.kc2", in.kc2, "reference bound on |x_r2| [m/s], (5)");
  if (in.kc1 >= in.ks1) add("constraints.kc1", in.kc1, "must be < constraints.ks1 = " + detail::num(in.ks1) + " (II.B)");
  if (in.kc2 >= in.ks2) add("constraints.kc2", in.kc2, "must be < constraints.ks2 = " + detail::num(in.ks2) + " (II.B)");

  positive(g + "kb1", k.kb1, "barrier on |z1| [m], (14)");
  positive(g + "kb2", k.kb2, "barrier on |z2| [m/s], (14)");
  positive(g + "kappa1", k.kappa1, "σ gain [1/s], II.B");
  positive(g + "kappa2", k.kappa2, "robust gain, (16a)");
  positive(g + "p", k.p, "learning gain [Pa/(m/s)], (16b)");
  positive(g + "q", k.q, "learning gain, (16c)");
  positive(g + "g_min", k.g_min, "lower bound of g(x) [(m/s²)/Pa], Property 1");
  non_negative(g + "alpha", k.alpha, "LLC bound of g, (7)");
  non_negative(g + "beta", k.beta, "LLC bound of d, (8)");

  // (15)
  const double kb1_max = in.ks1 - in.kc1;
  if (k.kb1 > kb1_max)
    add(g + "kb1", k.kb1, "must be ≤ ks1 − kc1 = " + detail::num(kb1_max) + " (paper (15))");
  const double kb2_max = in.ks2 - in.kc2 - k.kappa1 * k.kb1;
  if (k.kb2 > kb2_max)
    add(g + "kb2", k.kb2, "must be ≤ ks2 − kc2 − kappa1·kb1 = " + detail::num(kb2_max) + " (paper (15))");

  // (18)/(19): ū_ilc ≥ sup|u_r|, θ̄_j ≥ |θ_j|sup.
  if (!(k.u_ilc_bound >= in.needed_u_ilc_bound) || !std::isfinite(k.u_ilc_bound))
    add(g + "u_ilc_bound", k.u_ilc_bound,
        "must be ≥ sup|u_r| = " + detail::num(in.needed_u_ilc_bound) + " Pa that the model needs ((18))");
  for (int j = 0; j < 2; ++j) {
    const std::string key = g + "theta_bound[" + std::to_string(j + 1) + "]";
    if (!(k.theta_bound(j) >= in.needed_theta_bound(j)) || !std::isfinite(k.theta_bound(j)))
      add(key, k.theta_bound(j), "must be ≥ |θ" + std::to_string(j + 1) + "|sup = " +
                                     detail::num(in.needed_theta_bound(j)) + " that the model gives ((19))");
  }
  if (in.model_g_inf && !(k.g_min <= *in.model_g_inf))
    add(g + "g_min", k.g_min, "must be ≤ inf g(x) = " + detail::num(*in.model_g_inf) +
                                  " the model gives over the state box (Property 1)");

  // Options.
  if (in.options.sign == SignFunction::boundary_layer) positive(g + "sign_width_z2", in.options.sign_width_z2, "boundary-layer width [m/s]");
  if (in.options.cap_gains) {
    positive(g + "max_ilc_gain", in.options.max_ilc_gain, "cap on p·cos⁻² [Pa/(m/s)]");
    positive(g + "max_robust_gain", in.options.max_robust_gain, "cap on kappa2/g_min [Pa/(m/s)]");
    positive(g + "max_theta_gain", in.options.max_theta_gain, "cap on q·cos⁻² in (16c)");
  }

  // N·dt = T.
  positive("trial.dt", in.dt_s, "tick period [s]");
  positive("trial.T", in.T_s, "trial period [s]");
  if (in.N < 2) add("trial.N", static_cast<double>(in.N), "must be ≥ 2 ticks per trial");
  const double NT = static_cast<double>(in.N) * in.dt_s;
  if (in.dt_s > 0.0 && in.T_s > 0.0 && !(std::abs(NT - in.T_s) <= 1e-9 * in.T_s))
    add("trial.N", static_cast<double>(in.N),
        "N·dt = " + detail::num(NT) + " s must equal T = " + detail::num(in.T_s) + " s");
  return v;
}

}  // namespace pmilc::core
