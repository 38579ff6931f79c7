// make_controller's "rcilc" (core/rcilc_sampled.hpp), in its own translation unit: its gain limits
// instantiate Eigen's eigenvalue solver, the slowest template code of the build (several minutes
// under ASan); apart, it compiles in parallel with the rest of the factory.
#include "factory_parts.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/rcilc_sampled.hpp"

namespace pmilc::laws::detail {

// The product's "rcilc" (core/rcilc_sampled.hpp): its gain limit is computed for the loop this
// scenario runs — tick, valve lag, sensor delay and the configured velocity estimator.
std::unique_ptr<core::Controller> make_sampled_rcilc(const config::Scenario& s) {
  const auto& c = s.controller;
  const auto& g = c.sampled;
  const bool measured = s.estimator.kind != config::EstimatorKind::plant_state;
  const config::ModelSection model = s.controller_model();  // what the controller believes ([model])
  core::SampledRcilcSettings o;
  o.kb1 = c.barrier.kb1_m;
  o.kb2 = c.barrier.kb2_mps;
  o.kappa1 = c.barrier.kappa1;
  o.kappa2 = g.kappa2;
  o.position_ratio = g.position_ratio;
  o.beta = g.beta;
  o.boundary_layer_mps = g.boundary_layer_mps;
  o.gain_margin = g.gain_margin;
  o.learning_gain = g.learning_gain;
  o.q_sigma_s = g.q_sigma_s;
  o.lead_ticks = g.lead_ticks;
  o.measurement_delay_ticks = measured ? s.sensor.delay_ticks : 0;
  o.model_valve_lag_s = model.valve_lag_s;
  o.warm_start = g.warm_start;
  o.learning_gain_window_s = g.learning_gain_window_s;
  o.switch_guard_s = g.switch_guard_s;
  o.switch_guard_after_s = g.switch_guard_after_s;
  o.switch_side_margin_Pa = g.switch_side_margin_Pa;
  o.switch_command_hold_s = g.switch_command_hold_s;
  o.q_grid_ticks = g.q_grid_ticks;
  o.P0_Pa = model.P0_Pa;
  o.valve_min_Pa = s.valve.min_Pa;
  o.valve_max_Pa = s.valve.max_Pa;
  const core::LoopTiming timing{c.dt_s, o.model_valve_lag_s, o.measurement_delay_ticks};
  core::LoopEstimator le;
  if (s.estimator.kind == config::EstimatorKind::finite_difference) {
    le.kind = core::LoopEstimatorKind::filtered_difference;
    le.fd_alpha = core::FilteredDifference(c.dt_s, s.estimator.fd_cutoff_Hz).alpha();
  } else if (s.estimator.kind == config::EstimatorKind::kalman) {
    const core::DiscreteStateSpace<2> m = nominal_model(s);
    core::KalmanNoise n;
    n.accel_var = s.estimator.kalman_accel_std_mps2 * s.estimator.kalman_accel_std_mps2;
    n.meas_var = s.estimator.kalman_position_std_m * s.estimator.kalman_position_std_m;
    le.kind = core::LoopEstimatorKind::kalman;
    le.A = m.A;
    le.B = m.B;
    le.K = core::SteadyStateKalman(m, n).gain();
  }
  return std::make_unique<core::SampledRcilc>(o, model.params, s.sampled_reference(), timing, le);
}

}  // namespace pmilc::laws::detail
