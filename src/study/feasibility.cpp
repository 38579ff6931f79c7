#include "pmilc/study/feasibility.hpp"

#include <algorithm>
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
  const core::PhysicalParams& p = s.plant.params;
  r.x0_m = p.equilibrium_contraction(s.plant.P0_Pa);
  // Finer than 1 ms is pointless for the pressure profile; use the controller tick up to 1 ms.
  const double dt = std::min(s.controller.dt_s, 1e-3);
  core::ReferenceTrajectory ref;
  try {
    ref = s.sampled_reference(dt);
  } catch (const std::invalid_argument&) {
    ref = s.sampled_reference();
  }
  const sim::SimSettings ss = make_sim_settings(s);
  const sim::FeedforwardTrace tr = sim::exact_tracking_pressures(p, r.x0_m, ref.samples(), ss.plant.friction);
  r.P_needed_min_Pa = tr.min_Pa;
  r.P_needed_max_Pa = tr.max_Pa;
  r.t_at_min_s = static_cast<double>(tr.argmin) * ref.dt_s();
  r.t_at_max_s = static_cast<double>(tr.argmax) * ref.dt_s();
  r.valve_min_Pa = s.valve.min_Pa;
  r.valve_max_Pa = s.valve.max_Pa;
  r.pressure_ok = tr.min_Pa >= s.valve.min_Pa && tr.max_Pa <= s.valve.max_Pa;
  r.reach_lo_m = static_contraction(p, s.valve.min_Pa) - r.x0_m;
  r.reach_hi_m = static_contraction(p, s.valve.max_Pa) - r.x0_m;
  r.ref_lo_m = 1e300;
  r.ref_hi_m = -1e300;
  for (const core::RefSample& q : ref.samples()) {
    r.ref_lo_m = std::min(r.ref_lo_m, q.x1);
    r.ref_hi_m = std::max(r.ref_hi_m, q.x1);
  }
  r.reach_ok = r.ref_lo_m >= r.reach_lo_m && r.ref_hi_m <= r.reach_hi_m;
  r.c15 = config::check_condition_15(s.constraints, s.controller.barrier);
  return r;
}

void print(std::ostream& os, const config::Scenario& s, const FeasibilityReport& r) {
  char b[512];
  os << "feasibility of " << s.name << " (" << s.source_file << "):\n";
  std::snprintf(b, sizeof b, "  x0 = %.5f m at P0 = %.4g Pa (2); load M = %.4g kg\n", r.x0_m, s.plant.P0_Pa,
                s.plant.params.mass_kg);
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
  std::snprintf(b, sizeof b,
                "  (15): kb1 = %.4g <= ks1 - kc1 = %.4g: %s; kb2 = %.4g <= ks2 - kc2 - kappa1*kb1 = %.4g: %s\n",
                s.controller.barrier.kb1_m, r.c15.kb1_max, r.c15.kb1_ok ? "yes" : "NO", s.controller.barrier.kb2_mps,
                r.c15.kb2_max, r.c15.kb2_ok ? "yes" : "NO");
  os << b;
  os << "  verdict: " << (r.feasible() ? "feasible" : "INFEASIBLE") << "\n";
}

}  // namespace pmilc::study
