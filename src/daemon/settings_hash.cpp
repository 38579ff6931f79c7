#include "pmilc/daemon/settings_hash.hpp"

#include <array>
#include <bit>

#include "pmilc/persistence/state_file.hpp"

namespace pmilc::daemon {

namespace {

constexpr std::array<const char*, 7> kSections{"reference", "plant", "valve", "sensor", "controller", "constraints",
                                               "estimator"};

struct Hasher {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void bytes(const void* p, std::size_t n) { h = persistence::fnv1a64(static_cast<const unsigned char*>(p), n, h); }
  void d(double v) { const auto b = std::bit_cast<std::uint64_t>(v); bytes(&b, sizeof b); }
  void i(std::int64_t v) { bytes(&v, sizeof v); }
  void affine(const core::AffineInPressure& a) { d(a.slope); d(a.offset); }
};

std::array<std::uint64_t, kSections.size()> section_hashes(const config::Scenario& s) {
  std::array<Hasher, kSections.size()> h{};
  Hasher& ref = h[0];  // what the buffers are indexed by: T and the sampled reference
  ref.d(s.reference.T_s);
  const core::ReferenceTrajectory sampled = s.sampled_reference();  // kept alive: samples() is a view into it
  for (const core::RefSample& r : sampled.samples()) { ref.d(r.x1); ref.d(r.x2); }
  Hasher& plant = h[1];  // the model every law and estimator uses, and the simulated plant
  const config::PlantSection& p = s.plant;
  plant.i(static_cast<int>(p.model));
  for (const auto* a : {&p.params.damping_inflation, &p.params.damping_deflation, &p.params.force, &p.params.spring_low,
                        &p.params.spring_high})
    plant.affine(*a);
  for (double v : {p.params.spring_threshold_Pa, p.params.mass_kg, p.params.gravity_mps2, p.P0_Pa, p.friction_m_mps2,
                   p.friction_n_per_s, p.friction_sign, p.force_scale, p.spring_scale, p.damping_scale, p.initial_x1_m,
                   p.initial_x2_mps})
    plant.d(v);
  if (p.drift_force_per_trial != 0.0 || p.drift_spring_per_trial != 0.0 || p.drift_damping_per_trial != 0.0) {
    for (double v : {p.drift_force_per_trial, p.drift_spring_per_trial, p.drift_damping_per_trial}) plant.d(v);  // [plant.drift], when set
    plant.i(p.drift_until_trial);
  }
  plant.i(p.substeps);
  if (s.has_model) {  // [model] (issue 15): the controller's model apart; without it the hash is as before
    const config::ModelSection& m = s.model;
    for (const auto* a : {&m.params.damping_inflation, &m.params.damping_deflation, &m.params.force,
                          &m.params.spring_low, &m.params.spring_high})
      plant.affine(*a);
    for (double v : {m.params.spring_threshold_Pa, m.params.mass_kg, m.params.gravity_mps2, m.P0_Pa, m.valve_lag_s,
                     m.friction_m_mps2, m.friction_n_per_s, m.friction_sign})
      plant.d(v);
  }
  Hasher& valve = h[2];
  for (double v : {s.valve.min_Pa, s.valve.max_Pa, s.valve.lag_s, s.valve.rate_limit_Pa_per_s}) valve.d(v);
  valve.i(s.valve.dead_time_ticks);
  Hasher& sensor = h[3];  // not the noise seed: another realisation of the same noise
  for (double v : {s.sensor.quantisation_m, s.sensor.noise_std_m, s.sensor.pressure_noise_std_Pa}) sensor.d(v);
  sensor.i(s.sensor.delay_ticks);
  sensor.i(s.sensor.pressure_sensor ? 1 : 0);
  Hasher& ctl = h[4];  // kind, tick, and the active law's gains
  const config::ControllerSection& c = s.controller;
  ctl.i(persistence::kind_code(c.kind));
  ctl.d(c.dt_s);
  ctl.i(static_cast<std::int64_t>(s.ticks_per_trial()));
  const config::BarrierGains& bg = c.barrier;  // both RCILC laws read the barrier (15)
  const config::RcilcGains& g = c.rcilc;
  switch (c.kind) {
    case core::ControllerKind::rcilc_sampled: {
      const config::SampledRcilcGains& q = c.sampled;
      for (double v : {q.kappa2, q.position_ratio, q.beta, q.boundary_layer_mps, q.gain_margin, q.learning_gain,
                       q.q_sigma_s, q.model_valve_lag_s, q.learning_gain_window_s, q.switch_guard_s, bg.kb1_m,
                       bg.kb2_mps, bg.kappa1})
        ctl.d(v);
      ctl.i(q.lead_ticks);
      ctl.i(q.warm_start ? 1 : 0);
      ctl.i(q.q_grid_ticks);
      // Options added later enter only when set, so the shipped settings keep their hashes (state files resume).
      if (q.switch_side_margin_Pa >= 0.0) ctl.d(q.switch_side_margin_Pa);
      if (q.switch_guard_after_s >= 0.0) ctl.d(q.switch_guard_after_s);
      if (q.switch_command_hold_s > 0.0) ctl.d(q.switch_command_hold_s);
      break;
    }
    case core::ControllerKind::rcilc_paper:
      for (double v : {bg.kb1_m, bg.kb2_mps, bg.kappa1, g.kappa2, g.p, g.q, g.alpha, g.beta, g.g_min, g.u_ilc_bar_Pa,
                       g.theta_bar1, g.theta_bar2})
        ctl.d(v);
      break;
    case core::ControllerKind::pd_ilc: ctl.d(c.pd_ilc.gamma_Pa_per_m); ctl.d(c.pd_ilc.upsilon_Pa_per_mps); break;
    case core::ControllerKind::inverse_ilc: ctl.d(c.inverse_ilc.psi); break;
    case core::ControllerKind::noilc: ctl.d(c.noilc.rho); ctl.d(c.noilc.lambda); break;
  }
  Hasher& con = h[5];
  for (double v : {s.constraints.ks1_m, s.constraints.ks2_mps, s.constraints.kc1_m, s.constraints.kc2_mps}) con.d(v);
  Hasher& est = h[6];
  est.i(static_cast<int>(s.estimator.kind));
  for (double v : {s.estimator.fd_cutoff_Hz, s.estimator.kalman_accel_std_mps2, s.estimator.kalman_position_std_m})
    est.d(v);
  std::array<std::uint64_t, kSections.size()> out{};
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = h[k].h;
  return out;
}

}  // namespace

std::uint64_t settings_hash(const config::Scenario& s) {
  Hasher all;
  for (const std::uint64_t v : section_hashes(s)) all.bytes(&v, sizeof v);
  return all.h;
}

std::uint32_t section_fingerprint(const config::Scenario& s, bool hw_backend) {
  const auto hs = section_hashes(s);
  std::uint32_t f = 0;
  for (std::size_t k = 0; k < hs.size(); ++k) {
    const std::uint64_t x = hs[k] ^ (hs[k] >> 32);
    f |= static_cast<std::uint32_t>((x ^ (x >> 16) ^ (x >> 8) ^ (x >> 4)) & 0xF) << (4 * k);
  }
  return f | (0x8u | (hw_backend ? 2u : 1u)) << 28;
}

std::string changed_sections(std::uint32_t file, std::uint32_t now) {
  std::string out;
  for (std::size_t k = 0; k < kSections.size(); ++k)
    if (((file >> (4 * k)) & 0xF) != ((now >> (4 * k)) & 0xF)) out += (out.empty() ? "" : ", ") + std::string(kSections[k]);
  if ((file >> 28) != (now >> 28)) out += (out.empty() ? "" : ", ") + std::string("backend (sim/hw)");
  return out;
}

}  // namespace pmilc::daemon
