// A simulated muscle off from (44) and the identification experiment (core/excitation.hpp) run on
// it through the sim backend, as pmilcd --identify does: position read, velocity from a filtered
// difference, the excitation's command written. Shared by the estimator's tests.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pmilc/core/estimator.hpp"
#include "pmilc/core/excitation.hpp"
#include "pmilc/core/model_fit.hpp"
#include "pmilc/sim/sim_backend.hpp"

namespace pmilc::test {

struct Muscle {
  double F = 1.0, K = 1.0, B = 1.0;  // scale factors of (44) (slope and offset)
  double lag_s = 0.01;
  double load_N = 49.0;
};

inline core::PhysicalParams muscle_params(const Muscle& m) {
  core::PhysicalParams p = core::with_load_weight(core::PhysicalParams{}, m.load_N);
  for (core::AffineInPressure* a : {&p.force}) { a->slope *= m.F; a->offset *= m.F; }
  for (core::AffineInPressure* a : {&p.spring_low, &p.spring_high}) { a->slope *= m.K; a->offset *= m.K; }
  for (core::AffineInPressure* a : {&p.damping_inflation, &p.damping_deflation}) { a->slope *= m.B; a->offset *= m.B; }
  return p;
}

inline sim::SimSettings muscle_settings(const Muscle& m, std::uint64_t seed, double P0 = 1.8e5) {
  sim::SimSettings ss;
  ss.tick_s = 1e-3;
  ss.plant.params = muscle_params(m);
  ss.plant.load_weight_N = m.load_N;
  ss.plant.mass_override_kg = ss.plant.params.mass_kg;
  ss.plant.nominal_pressure_Pa = P0;
  ss.plant.friction = {true, 0.02, 2.0, sim::FrictionSign::physical};
  ss.valve.lag_time_constant_s = m.lag_s;
  ss.sensor.quantisation_m = 1e-5;
  ss.sensor.noise_std_m = 2e-5;
  ss.sensor.delay_ticks = 1;
  ss.sensor.seed = seed;
  ss.safe_pressure_Pa = P0;
  return ss;
}

struct Recording {
  std::vector<double> x_m, cmd_Pa, true_x_m, true_v_mps, applied_Pa;
  double max_abs_x1 = 0.0, max_abs_x2 = 0.0;  // of the true state
};

// Runs `command(tick, x1, x2)` on the muscle until it returns NaN or max_ticks.
template <class Command>
Recording run_on_sim(const sim::SimSettings& ss, Command&& command, std::size_t max_ticks) {
  Recording r;
  sim::SimBackend b(ss);
  std::string err;
  if (!b.configure(&err) || !b.activate(&err)) throw std::runtime_error(err);
  core::FilteredDifference fd(ss.tick_s, 20.0);
  hal::SensorSample s;
  double u = ss.plant.nominal_pressure_Pa;
  for (std::size_t k = 0; k < max_ticks; ++k) {
    const std::int64_t now = static_cast<std::int64_t>(k) * 1000000;
    (void)b.read(now, s);
    const core::StateEstimate e = fd.update(s.position_m, u - ss.plant.nominal_pressure_Pa);
    u = command(k, s.position_m, e.x2_hat);
    if (!std::isfinite(u)) break;
    r.x_m.push_back(s.position_m);
    r.cmd_Pa.push_back(u);
    (void)b.write(now, hal::ValveCommand{u, true});
    const sim::TrueState t = b.true_state();
    r.true_x_m.push_back(t.x_m);
    r.true_v_mps.push_back(t.v_mps);
    r.applied_Pa.push_back(t.applied_pressure_Pa);
    r.max_abs_x1 = std::max(r.max_abs_x1, std::abs(t.x_m));
    r.max_abs_x2 = std::max(r.max_abs_x2, std::abs(t.v_mps));
  }
  return r;
}

inline core::ExcitationSettings excitation_for(double ks1, double ks2) {
  core::ExcitationSettings e;
  e.x_guard_hi_m = 0.8 * ks1;
  e.x_guard_lo_m = -0.7 * core::PhysicalParams{}.equilibrium_contraction(e.P0_Pa);
  e.v_guard_mps = 0.5 * ks2;
  return e;
}

inline Recording run_excitation(const sim::SimSettings& ss, const core::ExcitationSettings& es) {
  core::Excitation ex(es);
  return run_on_sim(
      ss,
      [&](std::size_t, double x1, double x2) {
        if (ex.done()) return std::numeric_limits<double>::quiet_NaN();
        return ex.command(x1, x2);
      },
      static_cast<std::size_t>(120.0 / ss.tick_s));
}

inline core::ModelFitData fit_data(const Recording& r, const sim::SimSettings& ss) {
  core::ModelFitData d;
  d.x_m = r.x_m;
  d.command_Pa = r.cmd_Pa;
  d.dt_s = ss.tick_s;
  d.mass_kg = ss.plant.params.mass_kg;
  d.measurement_delay_ticks = ss.sensor.delay_ticks;
  d.initial_pressure_Pa = ss.plant.nominal_pressure_Pa;
  d.valve = {ss.valve.min_pressure_Pa, ss.valve.max_pressure_Pa, ss.valve.dead_time_ticks, ss.valve.rate_limit_Pa_per_s};
  d.friction = {ss.plant.friction.coulomb_mps2, ss.plant.friction.viscous_per_s};
  return d;
}

// Largest relative error of a fitted affine function against the truth over [P_lo, P_hi].
inline double affine_rel_error(const core::AffineFit& f, const core::AffineInPressure& truth) {
  double e = 0.0;
  for (int i = 0; i <= 10; ++i) {
    const double P = f.P_lo_Pa + 0.1 * i * (f.P_hi_Pa - f.P_lo_Pa);
    const double fit = f.slope.value * P + f.offset.value, tru = truth.at(P);
    e = std::max(e, std::abs(fit - tru) / std::abs(tru));
  }
  return e;
}

}  // namespace pmilc::test
