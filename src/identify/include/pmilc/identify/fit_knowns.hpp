// What the config knows of an experiment, for the one parameter estimator (core/model_fit.hpp): the
// tick, the known load, the sensor delay, the valve, the model's friction. Shared by pmilc-identify (a
// logged experiment, issue 15) and the trial-domain θ̂ (one trial, issue 14), so both fit the same way.
#pragma once

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/model_fit.hpp"

namespace pmilc::identify {

// ModelFitData without the data (x_m, command_Pa, valid) and the valve's state before tick 0, which the
// caller sets. The friction is the model's when it is dissipative (friction_sign < 0); the paper's literal
// anti-dissipative sign (> 0) has no KnownFriction form and is left out.
[[nodiscard]] inline core::ModelFitData fit_knowns(const config::Scenario& s) {
  const config::ModelSection m = s.controller_model();
  core::ModelFitData d;
  d.dt_s = s.controller.dt_s;
  d.mass_kg = m.params.mass_kg;  // the known load
  d.gravity_mps2 = m.params.gravity_mps2;
  d.measurement_delay_ticks = s.sensor.delay_ticks;
  d.valve = {s.valve.min_Pa, s.valve.max_Pa, s.valve.dead_time_ticks, s.valve.rate_limit_Pa_per_s};
  if (m.friction_sign < 0) d.friction = {m.friction_m_mps2, m.friction_n_per_s};
  return d;
}

}  // namespace pmilc::identify
