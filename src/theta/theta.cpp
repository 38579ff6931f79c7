#include "pmilc/theta/theta.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/identify/fit_knowns.hpp"
#include "pmilc/laws/factory.hpp"

namespace pmilc::theta {

Theta initial_theta(const config::Scenario& s) {
  Theta t;
  t.lag_s = s.controller_model().valve_lag_s;
  return t;
}

std::string outside_box(const Theta& t, const config::ThetaSection& b) {
  char m[200];
  auto out = [&](const char* what, double v, double lo, double hi) {
    if (v >= lo && v <= hi) return false;  // NaN is outside
    std::snprintf(m, sizeof m, "%s = %.9g outside the [controller.theta] box [%.9g, %.9g]", what, v, lo, hi);
    return true;
  };
  if (out("K scale", t.spring_scale, b.spring_scale_min, b.spring_scale_max) ||
      out("B scale", t.damping_scale, b.damping_scale_min, b.damping_scale_max) ||
      out("valve lag [s]", t.lag_s, b.lag_min_s, b.lag_max_s))
    return m;
  return {};
}

config::Scenario believed_scenario(const config::Scenario& s, const Theta& t) {
  config::Scenario b = s;
  b.model = s.controller_model();  // what the controller believes (issue 15): [model], or [plant]'s values
  b.has_model = true;
  core::PhysicalParams& p = b.model.params;
  for (core::AffineInPressure* a : {&p.spring_low, &p.spring_high}) {
    a->slope *= t.spring_scale;
    a->offset *= t.spring_scale;
  }
  for (core::AffineInPressure* a : {&p.damping_inflation, &p.damping_deflation}) {
    a->slope *= t.damping_scale;
    a->offset *= t.damping_scale;
  }
  b.model.valve_lag_s = t.lag_s;
  return b;
}

std::unique_ptr<core::Controller> make_theta_law(const config::Scenario& s, const Theta& t,
                                                 const core::Controller* configured_law) {
  std::unique_ptr<core::Controller> law = laws::make_controller(believed_scenario(s, t));
  const Theta configured = initial_theta(s);
  if (t.spring_scale == configured.spring_scale && t.damping_scale == configured.damping_scale && t.lag_s == configured.lag_s)
    return law;  // the configured model itself: the law laws::make_controller(s) builds, bit for bit
  // The learned feed-forward crosses P_th where the configured model's warm start does: keep that law's
  // switch guard (core::SampledRcilc::keep_switch_guard_of).
  std::unique_ptr<core::Controller> built_reference;
  if (!configured_law) {
    built_reference = laws::make_controller(believed_scenario(s, configured));
    configured_law = built_reference.get();
  }
  auto* l = dynamic_cast<core::SampledRcilc*>(law.get());
  const auto* r = dynamic_cast<const core::SampledRcilc*>(configured_law);
  if (l && r) l->keep_switch_guard_of(*r);
  return law;
}

namespace {
// One factor's step: toward the fit by at most max_step, inside [lo, hi].
double step_toward(double cur, double fit, double max_step, double lo, double hi) {
  return std::clamp(cur + std::clamp(fit - cur, -max_step, max_step), lo, hi);
}
}  // namespace

ThetaUpdate update_theta(const config::Scenario& s, const Theta& current, const TrialData& d, std::int64_t fitted_trial) {
  const config::ThetaSection& box = s.controller.theta;
  const config::ModelSection model = s.controller_model();  // θ̂ scales what the controller believes
  ThetaUpdate u;
  u.theta = current;
  core::ModelFitData fd = identify::fit_knowns(s);  // the same knowns as pmilc-identify's batch fit
  fd.x_m = d.x_m;
  fd.command_Pa = d.command_Pa;
  fd.valid = d.valid;
  fd.initial_pressure_Pa = d.initial_pressure_Pa;
  core::ModelFitOptions o;
  o.holdout_every = 0;  // one trial: all of it for the fit
  o.min_branch_windows = box.min_windows;
  o.prior_lag_s = current.lag_s;
  o.lag_min_s = 0.0;
  o.lag_max_s = 0.05;
  const double prior[3] = {1.0, current.spring_scale, current.damping_scale};  // F held at the model's
  u.fit = core::fit_scales(fd, model.params, model.P0_Pa, o, prior, core::kScaleK | core::kScaleB);
  if (u.fit.spring.identified) {
    u.theta.spring_scale = step_toward(current.spring_scale, u.fit.spring.value, box.max_step_scale,
                                       box.spring_scale_min, box.spring_scale_max);
    u.spring_moved = u.theta.spring_scale != current.spring_scale;
  }
  if (u.fit.damping.identified) {
    u.theta.damping_scale = step_toward(current.damping_scale, u.fit.damping.value, box.max_step_scale,
                                        box.damping_scale_min, box.damping_scale_max);
    u.damping_moved = u.theta.damping_scale != current.damping_scale;
  }
  if (u.fit.lag_s.identified) {
    u.theta.lag_s = step_toward(current.lag_s, u.fit.lag_s.value, box.max_step_lag_s, box.lag_min_s, box.lag_max_s);
    u.lag_moved = u.theta.lag_s != current.lag_s;
  }
  if (u.spring_moved || u.damping_moved || u.lag_moved) u.theta.fitted_trial = fitted_trial;
  return u;
}

}  // namespace pmilc::theta
