#include "pmilc/study/feasibility.hpp"

#include <algorithm>
#include <cmath>
#include <vector>
#include <cstdio>
#include <ostream>

#include "pmilc/sim/feedforward.hpp"
#include "pmilc/study/sim_settings.hpp"

namespace pmilc::study {

namespace {
// x_s the muscle settles at under constant P, (2), clamped at the end stop x_s ≥ 0.
double static_contraction(const core::PhysicalParams& p, double P_Pa) {
  return std::max(0.0, p.equilibrium_contraction(P_Pa));
}
}  // namespace

FeasibilityReport assess(const config::Scenario& s) {
  FeasibilityReport r;
  // Against the model the controller believes ([model]; without it [plant]'s, as before issue 15).
  const config::ModelSection m = s.controller_model();
  const core::PhysicalParams& p = m.params;
  r.x0_m = p.equilibrium_contraction(m.P0_Pa);
  // Finer than 1 ms is pointless for the pressure profile; use the controller tick up to 1 ms.
  const double dt = std::min(s.controller.dt_s, 1e-3);
  core::ReferenceTrajectory ref;
  try {
    ref = s.sampled_reference(dt);
  } catch (const std::invalid_argument&) {
    ref = s.sampled_reference();
  }
  sim::FrictionSettings friction;  // the model's d(x), as make_sim_settings maps [plant.friction]
  friction.enabled = m.friction_m_mps2 > 0.0 || m.friction_n_per_s > 0.0;
  friction.coulomb_mps2 = m.friction_m_mps2;
  friction.viscous_per_s = m.friction_n_per_s;
  friction.sign = m.friction_sign < 0 ? sim::FrictionSign::physical : sim::FrictionSign::paper;
  const sim::FeedforwardTrace tr = sim::exact_tracking_pressures(p, r.x0_m, ref.samples(), friction);
  r.P_needed_min_Pa = tr.min_Pa;
  r.P_needed_max_Pa = tr.max_Pa;
  r.t_at_min_s = static_cast<double>(tr.argmin) * ref.dt_s();
  r.t_at_max_s = static_cast<double>(tr.argmax) * ref.dt_s();
  r.valve_min_Pa = s.valve.min_Pa;
  r.valve_max_Pa = s.valve.max_Pa;
  r.pressure_ok = tr.min_Pa >= s.valve.min_Pa + s.valve.feasibility_margin_Pa &&
                  tr.max_Pa <= s.valve.max_Pa - s.valve.feasibility_margin_Pa;
  r.reach_lo_m = static_contraction(p, s.valve.min_Pa) - r.x0_m;
  r.reach_hi_m = static_contraction(p, s.valve.max_Pa) - r.x0_m;
  r.ref_lo_m = 1e300;
  r.ref_hi_m = -1e300;
  for (const core::RefSample& q : ref.samples()) {
    r.ref_lo_m = std::min(r.ref_lo_m, q.x1);
    r.ref_hi_m = std::max(r.ref_hi_m, q.x1);
  }
  r.reach_ok = r.ref_lo_m >= r.reach_lo_m && r.ref_hi_m <= r.reach_hi_m;
  // Slew rate of the exact input over 50 ms (periodic wrap): the model's exact input jumps by up to
  // ≈ 1e4 Pa in one tick where the damping branch switches (1.1e7 Pa/s at 1 ms on rig-realistic), a
  // step a rate-limited valve takes a few ms to follow at a small transient error; what a rate
  // limit cannot follow is the sustained slope.
  const std::vector<double>& P = tr.pressure_Pa;
  const std::size_t n = P.size() > 1 ? P.size() - 1 : 0;  // the last sample repeats the first
  const auto w = static_cast<std::size_t>(std::max(1.0, std::round(0.05 / ref.dt_s())));
  for (std::size_t k = 0; n > w && k < n; ++k) {
    const double rate = std::abs(P[(k + w) % n] - P[k]) / (static_cast<double>(w) * ref.dt_s());
    if (rate > r.rate_needed_Pa_per_s) {
      r.rate_needed_Pa_per_s = rate;
      r.t_at_rate_s = static_cast<double>(k) * ref.dt_s();
    }
  }
  if (s.valve.rate_limit_Pa_per_s > 0.0) {
    r.rate_allowed_Pa_per_s = s.valve.rate_headroom * s.valve.rate_limit_Pa_per_s;
    r.rate_ok = r.rate_needed_Pa_per_s <= r.rate_allowed_Pa_per_s;
    r.amplitude_at_rate_m =
        0.5 * (r.ref_hi_m - r.ref_lo_m) * std::min(1.0, r.rate_allowed_Pa_per_s / r.rate_needed_Pa_per_s);
  }
  r.c15 = config::check_condition_15(s.constraints, s.controller.barrier);
  return r;
}

std::string reach_line(const config::Scenario& s, const FeasibilityReport& r) {
  // What this muscle reaches, against what the reference asks.
  const double f = s.reference.kind == config::ReferenceKind::sine ? s.reference.sine.frequency_Hz : 1.0 / s.reference.T_s;
  const double amp = r.rate_ok ? 0.5 * (r.ref_hi_m - r.ref_lo_m) : r.amplitude_at_rate_m;
  char b[512];
  std::snprintf(b, sizeof b,
                "this muscle reaches %.1f to %.1f mm (static, within %.3g to %.3g bar)%s; at %.3g Hz within the valve's "
                "rate it follows about %.1f mm peak to peak; the reference asks %.1f to %.1f mm",
                1e3 * r.reach_lo_m, 1e3 * r.reach_hi_m, 1e-5 * r.valve_min_Pa, 1e-5 * r.valve_max_Pa,
                r.pressure_ok ? "" : " (its exact input leaves the valve range)", f, 2e3 * amp, 1e3 * r.ref_lo_m,
                1e3 * r.ref_hi_m);
  return b;
}

std::string refusal(const config::Scenario& s, const FeasibilityReport& r) {
  if (r.trackable()) return "";
  std::string why;
  auto add = [&](const char* w) { why += (why.empty() ? "" : ", ") + std::string(w); };
  if (!r.pressure_ok) {
    char b[200];
    std::snprintf(b, sizeof b, "exact input %.4g to %.4g Pa outside the valve's %.4g to %.4g Pa (margin %.4g Pa)",
                  r.P_needed_min_Pa, r.P_needed_max_Pa, s.valve.min_Pa, s.valve.max_Pa, s.valve.feasibility_margin_Pa);
    add(b);
  }
  if (!r.reach_ok) add("reference outside the static reach");
  if (!r.rate_ok) {
    char b[200];
    std::snprintf(b, sizeof b, "exact input needs %.3g Pa/s, the valve grants %.3g Pa/s", r.rate_needed_Pa_per_s,
                  r.rate_allowed_Pa_per_s);
    add(b);
  }
  return "the reference is infeasible for " + std::string(s.has_model ? "[model]" : "the model ([plant]; no [model])") +
         " (" + why + "): " + reach_line(s, r);
}

void print(std::ostream& os, const config::Scenario& s, const FeasibilityReport& r) {
  char b[512];
  os << "feasibility of " << s.name << " (" << s.source_file << "):\n";
  const config::ModelSection m = s.controller_model();
  std::snprintf(b, sizeof b, "  x0 = %.5f m at P0 = %.4g Pa (2); load M = %.4g kg\n", r.x0_m, m.P0_Pa, m.params.mass_kg);
  os << b;
  std::snprintf(b, sizeof b,
                "  exact tracking needs P in [%.4g, %.4g] Pa (min at t = %.3f s, max at t = %.3f s); valve [%.4g, "
                "%.4g] Pa: %s\n",
                r.P_needed_min_Pa, r.P_needed_max_Pa, r.t_at_min_s, r.t_at_max_s, r.valve_min_Pa, r.valve_max_Pa,
                r.pressure_ok ? "ok" : "OUT OF RANGE");
  os << b;
  std::snprintf(b, sizeof b, "  static reach of x: [%.5f, %.5f] m; reference x_r1 in [%.5f, %.5f] m: %s\n",
                r.reach_lo_m, r.reach_hi_m, r.ref_lo_m, r.ref_hi_m, r.reach_ok ? "ok" : "NOT REACHABLE");
  os << b;
  if (r.rate_allowed_Pa_per_s > 0.0) {  // only with a rate limit (configs without one print as before)
    std::snprintf(b, sizeof b,
                  "  exact tracking needs |dP/dt| up to %.4g Pa/s (t = %.3f s); valve rate limit %.4g Pa/s x headroom %.2g "
                  "= %.4g Pa/s: %s\n",
                  r.rate_needed_Pa_per_s, r.t_at_rate_s, s.valve.rate_limit_Pa_per_s, s.valve.rate_headroom,
                  r.rate_allowed_Pa_per_s, r.rate_ok ? "ok" : "TOO FAST");
    os << b;
  }
  if (!r.trackable()) os << "  " << reach_line(s, r) << "\n";
  std::snprintf(b, sizeof b,
                "  (15): kb1 = %.4g <= ks1 - kc1 = %.4g: %s; kb2 = %.4g <= ks2 - kc2 - kappa1*kb1 = %.4g: %s\n",
                s.controller.barrier.kb1_m, r.c15.kb1_max, r.c15.kb1_ok ? "yes" : "NO", s.controller.barrier.kb2_mps,
                r.c15.kb2_max, r.c15.kb2_ok ? "yes" : "NO");
  os << b;
  os << "  verdict: " << (r.feasible() ? "feasible" : "INFEASIBLE") << "\n";
}

}  // namespace pmilc::study
