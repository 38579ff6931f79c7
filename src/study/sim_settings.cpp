#include "pmilc/study/sim_settings.hpp"

#include <algorithm>
#include <cmath>

namespace pmilc::study {

sim::SimSettings make_sim_settings(const config::Scenario& s) {
  sim::SimSettings o;
  o.tick_s = s.controller.dt_s;
  o.plant.model = s.plant.model == config::PlantModel::reduced ? sim::PlantModel::reduced : sim::PlantModel::physical;
  o.plant.params = s.plant.params;
  // [plant.model_error]: only the simulated plant is off; laws and estimators keep the model.
  for (core::AffineInPressure* a : {&o.plant.params.force}) { a->slope *= s.plant.force_scale; a->offset *= s.plant.force_scale; }
  for (core::AffineInPressure* a : {&o.plant.params.spring_low, &o.plant.params.spring_high}) {
    a->slope *= s.plant.spring_scale;
    a->offset *= s.plant.spring_scale;
  }
  for (core::AffineInPressure* a : {&o.plant.params.damping_inflation, &o.plant.params.damping_deflation}) {
    a->slope *= s.plant.damping_scale;
    a->offset *= s.plant.damping_scale;
  }
  o.drift.force_per_trial = s.plant.drift_force_per_trial;  // [plant.drift]: on top of the model error
  o.drift.spring_per_trial = s.plant.drift_spring_per_trial;
  o.drift.damping_per_trial = s.plant.drift_damping_per_trial;
  o.drift.until_trial = static_cast<std::uint64_t>(s.plant.drift_until_trial);
  o.drift.ticks_per_trial = static_cast<std::uint64_t>(s.ticks_per_trial());
  o.plant.load_weight_N = s.plant.params.load_weight_N();
  o.plant.mass_override_kg = s.plant.params.mass_kg;
  o.plant.nominal_pressure_Pa = s.plant.P0_Pa;
  o.plant.friction.enabled = s.plant.friction_m_mps2 > 0.0 || s.plant.friction_n_per_s > 0.0;
  o.plant.friction.coulomb_mps2 = s.plant.friction_m_mps2;
  o.plant.friction.viscous_per_s = s.plant.friction_n_per_s;
  o.plant.friction.sign = s.plant.friction_sign < 0 ? sim::FrictionSign::physical : sim::FrictionSign::paper;
  o.plant.substeps_per_tick = s.plant.substeps;
  o.plant.initial_x_m = s.plant.initial_x1_m;
  o.plant.initial_velocity_mps = s.plant.initial_x2_mps;
  o.valve.min_pressure_Pa = s.valve.min_Pa;
  o.valve.max_pressure_Pa = s.valve.max_Pa;
  o.valve.lag_time_constant_s = s.valve.lag_s;
  o.valve.rate_limit_Pa_per_s = s.valve.rate_limit_Pa_per_s;
  o.valve.dead_time_ticks = s.valve.dead_time_ticks;
  o.sensor.quantisation_m = s.sensor.quantisation_m;
  o.sensor.noise_std_m = s.sensor.noise_std_m;
  o.sensor.seed = s.sensor.seed;
  o.sensor.delay_ticks = s.sensor.delay_ticks;
  o.sensor.pressure_sensor = s.sensor.pressure_sensor;
  o.sensor.pressure_noise_std_Pa = s.sensor.pressure_noise_std_Pa;
  o.safe_pressure_Pa = s.plant.P0_Pa;
  const auto N = static_cast<std::uint64_t>(s.ticks_per_trial());
  for (const config::FaultSpec& f : s.faults) {
    sim::FaultEvent e;
    switch (f.kind) {
      case config::FaultKind::sensor_stuck: e.kind = sim::FaultKind::sensor_stuck; break;
      case config::FaultKind::sensor_dropout: e.kind = sim::FaultKind::dropout; break;
      case config::FaultKind::sensor_nan: e.kind = sim::FaultKind::sensor_nan; break;
      case config::FaultKind::sensor_spike: e.kind = sim::FaultKind::spike; break;
      case config::FaultKind::valve_stuck: e.kind = sim::FaultKind::valve_stuck; break;
      case config::FaultKind::added_delay: e.kind = sim::FaultKind::added_delay; break;
    }
    e.start_tick = static_cast<std::uint64_t>(f.trial - 1) * N +
                   static_cast<std::uint64_t>(std::llround(f.start_s / s.controller.dt_s));
    const auto len = static_cast<std::uint64_t>(std::max(1LL, std::llround(f.duration_s / s.controller.dt_s)));
    e.end_tick = e.start_tick + len;
    e.magnitude = f.magnitude;
    o.faults.push_back(e);
  }
  return o;
}

}  // namespace pmilc::study
