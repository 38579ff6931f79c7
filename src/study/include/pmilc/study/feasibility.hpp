// Can this muscle follow this reference at all? Checked against the model the controller believes
// (Scenario::controller_model(): [model], or [plant] without it). Printed before every study run;
// pmilcd refuses (exit 2) a reference that is not trackable() before the first trial.
//  - the pressure exact tracking needs along x_r (inverse of (1) with (44), friction
//    included), against the valve range;
//  - the static reach of x: equilibrium (2) at the valve's min and max pressure, minus x0;
//  - the slew rate of that pressure trace against valve.rate_limit_Pa_per_s (the applied
//    pressure must follow it; only valve.rate_headroom of the limit is granted to the exact
//    input, the rest is the feedback's), when a limit is set;
//  - condition (15) on kb.
// Branch choice of the inverse: K's branch is the one consistent with the solved P (sim's
// exact_tracking_pressure); B's inflation/deflation branch follows the sign of P_k − P_{k−1}
// along the periodic trace, iterated to a fixed point (two passes after the first guess
// "inflation"), so the branch used at k is the one the plant would be on.
#pragma once

#include <iosfwd>
#include <string>

#include "pmilc/config/scenario.hpp"

namespace pmilc::study {

struct FeasibilityReport {
  double x0_m = 0.0;                 // (2) at P0
  double P_needed_min_Pa = 0.0, P_needed_max_Pa = 0.0;
  double t_at_min_s = 0.0, t_at_max_s = 0.0;
  double valve_min_Pa = 0.0, valve_max_Pa = 0.0;
  double reach_lo_m = 0.0, reach_hi_m = 0.0;  // static reach of x = x_s − x0
  double ref_lo_m = 0.0, ref_hi_m = 0.0;      // range of x_r1
  double rate_needed_Pa_per_s = 0.0;  // max |ΔP|/50 ms of the exact-tracking pressure
  double t_at_rate_s = 0.0;
  double rate_allowed_Pa_per_s = 0.0;  // rate_headroom · rate limit; 0 = no limit
  double amplitude_at_rate_m = 0.0;    // about the reference amplitude the allowed rate follows (scaled linearly)
  config::Condition15 c15{};
  bool pressure_ok = false;
  bool reach_ok = false;
  bool rate_ok = true;
  [[nodiscard]] bool feasible() const noexcept { return trackable() && c15.holds(); }
  // The muscle can follow the reference (valve range with valve.feasibility_margin_Pa, static reach, valve rate):
  // what pmilcd checks before the first trial ((15) has its own switch, controller.rcilc.allow_violating_15).
  [[nodiscard]] bool trackable() const noexcept { return pressure_ok && reach_ok && rate_ok; }
};

[[nodiscard]] FeasibilityReport assess(const config::Scenario& s);
void print(std::ostream& os, const config::Scenario& s, const FeasibilityReport& r);
// "this muscle reaches a to b mm (static, within … bar); at f Hz within the valve's rate it follows about
// c mm peak to peak; the reference asks d to e mm" (no newline).
[[nodiscard]] std::string reach_line(const config::Scenario& s, const FeasibilityReport& r);
// One line for a refusal (pmilcd exits 2 with it), "" if trackable(): which check failed, then reach_line.
[[nodiscard]] std::string refusal(const config::Scenario& s, const FeasibilityReport& r);

}  // namespace pmilc::study
