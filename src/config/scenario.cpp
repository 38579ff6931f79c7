// Reads the study's scenario sections; cross-key checks (N·dt = T, closure, (15), kc < ks).
#include "pmilc/config/scenario.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace pmilc::config {

namespace {

const Range kPressure = Range::closed(0.0, 1e7);  // Pa; far above any PM valve, catches unit slips (bar)

PlantSection read_plant(const TableReader& t) {
  PlantSection p;
  p.model = t.choice("model", "physical", {"physical", "reduced"}) == "reduced" ? PlantModel::reduced
                                                                                : PlantModel::physical;
  if (t.has("load_weight_N") && t.has("load_mass_kg"))
    t.fail("load_mass_kg", "give either load_weight_N or load_mass_kg, not both");
  if (t.has("load_mass_kg"))
    p.params = core::with_load_mass(p.params, t.number("load_mass_kg", Range::positive(), "kg"));
  else
    p.params = core::with_load_weight(p.params, t.number("load_weight_N", 49.0, Range::positive(), "N"));
  p.P0_Pa = t.number("P0_Pa", p.P0_Pa, Range::open_closed(0.0, 6e5), "Pa");
  if (!(p.params.spring(p.P0_Pa) > 0.0)) t.fail("P0_Pa", "a pressure at which K(P0) > 0 (44)");
  const TableReader f = t.table("friction");
  p.friction_m_mps2 = f.number("m", p.friction_m_mps2, Range::non_negative(), "m/s^2");
  p.friction_n_per_s = f.number("n", p.friction_n_per_s, Range::non_negative(), "1/s");
  const double sign = f.number("sign", p.friction_sign, Range::closed(-1.0, 1.0), "");
  if (sign != -1.0 && sign != 1.0) f.fail("sign", "-1 (opposes motion) or 1 (the paper's formula literally)");
  p.friction_sign = sign;
  p.substeps = static_cast<int>(t.integer("substeps", p.substeps, 0, 100000));
  const TableReader me = t.table("model_error");
  p.force_scale = me.number("force_scale", 1.0, Range::closed(0.5, 1.5), "");
  p.spring_scale = me.number("spring_scale", 1.0, Range::closed(0.5, 1.5), "");
  p.damping_scale = me.number("damping_scale", 1.0, Range::closed(0.5, 1.5), "");
  const TableReader dr = t.table("drift");
  p.drift_force_per_trial = dr.number("force_per_trial", 0.0, Range::closed(-0.01, 0.01), "");
  p.drift_spring_per_trial = dr.number("spring_per_trial", 0.0, Range::closed(-0.01, 0.01), "");
  p.drift_damping_per_trial = dr.number("damping_per_trial", 0.0, Range::closed(-0.01, 0.01), "");
  p.drift_until_trial = static_cast<int>(dr.integer("until_trial", 0, 0, 1000000));
  p.initial_x1_m = t.number("initial_x1_m", 0.0, Range::closed(-0.5, 0.5), "m");
  p.initial_x2_mps = t.number("initial_x2_mps", 0.0, Range::closed(-10.0, 10.0), "m/s");
  return p;
}

// One affine function of (1) as [slope, offset].
core::AffineInPressure read_affine(const TableReader& t, std::string_view key, std::string_view unit) {
  const std::vector<double> v = t.numbers(key, Range::any(), unit, 2);
  if (v.size() != 2) t.fail(key, "exactly 2 numbers [slope per Pa, offset] (" + std::string(unit) + ")");
  return {v[0], v[1]};
}

// [model] (issue 15): every coefficient of (1) required — a partly given model would silently mix two
// muscles. Checked over the valve range: F rises with P, K > 0 and B > 0 on both branches.
ModelSection read_model(const TableReader& t, const ValveSection& v, double plant_P0_Pa) {
  ModelSection m;
  core::PhysicalParams& p = m.params;
  p.force = read_affine(t, "force", "F(P) = F1*P + F0: N/Pa, N");
  p.spring_low = read_affine(t, "spring_low", "K(P) for P <= spring_switch_Pa: N/(m*Pa), N/m");
  p.spring_high = read_affine(t, "spring_high", "K(P) for P > spring_switch_Pa: N/(m*Pa), N/m");
  p.spring_threshold_Pa = t.number("spring_switch_Pa", Range::closed(v.min_Pa, v.max_Pa), "Pa");
  p.damping_inflation = read_affine(t, "damping_inflation", "B(P) while P rises: N*s/(m*Pa), N*s/m");
  p.damping_deflation = read_affine(t, "damping_deflation", "B(P) while P falls: N*s/(m*Pa), N*s/m");
  if (t.has("load_weight_N") && t.has("load_mass_kg"))
    t.fail("load_mass_kg", "give either load_weight_N or load_mass_kg, not both");
  if (!t.has("load_weight_N") && !t.has("load_mass_kg"))
    t.fail("load_mass_kg", "required: load_mass_kg [kg] or load_weight_N [N], the load the model was identified with");
  if (t.has("load_weight_N"))
    p = core::with_load_weight(p, t.number("load_weight_N", Range::positive(), "N"));
  else
    p = core::with_load_mass(p, t.number("load_mass_kg", Range::positive(), "kg"));
  m.valve_lag_s = t.number("valve_lag_s", Range::closed(0.0, 10.0), "s");
  m.P0_Pa = t.number("P0_Pa", plant_P0_Pa, Range::closed(v.min_Pa, v.max_Pa), "Pa");
  const TableReader f = t.table("friction");
  m.friction_m_mps2 = f.number("m", 0.0, Range::non_negative(), "m/s^2");
  m.friction_n_per_s = f.number("n", 0.0, Range::non_negative(), "1/s");
  if (!(p.force.slope > 0.0)) t.fail("force", "F1 > 0: the muscle's force rises with pressure (1)");
  for (const double P : {v.min_Pa, p.spring_threshold_Pa, v.max_Pa}) {
    if (P <= p.spring_threshold_Pa && !(p.spring_low.at(P) > 0.0))
      t.fail("spring_low", "K(P) > 0 on [valve.min_Pa, spring_switch_Pa]; K(" + format_number(P) + " Pa) = " +
                               format_number(p.spring_low.at(P)) + " N/m");
    if (P >= p.spring_threshold_Pa && !(p.spring_high.at(P) > 0.0))
      t.fail("spring_high", "K(P) > 0 on [spring_switch_Pa, valve.max_Pa]; K(" + format_number(P) + " Pa) = " +
                                format_number(p.spring_high.at(P)) + " N/m");
    if (P == p.spring_threshold_Pa) continue;
    if (!(p.damping_inflation.at(P) > 0.0))
      t.fail("damping_inflation", "B(P) > 0 over the valve range; B(" + format_number(P) + " Pa) = " +
                                      format_number(p.damping_inflation.at(P)) + " N*s/m");
    if (!(p.damping_deflation.at(P) > 0.0))
      t.fail("damping_deflation", "B(P) > 0 over the valve range; B(" + format_number(P) + " Pa) = " +
                                      format_number(p.damping_deflation.at(P)) + " N*s/m");
  }
  return m;
}

ValveSection read_valve(const TableReader& t) {
  ValveSection v;
  v.min_Pa = t.number("min_Pa", v.min_Pa, kPressure, "Pa");
  v.max_Pa = t.number("max_Pa", v.max_Pa, kPressure, "Pa");
  if (!(v.max_Pa > v.min_Pa)) t.fail("max_Pa", "a pressure > valve.min_Pa = " + format_number(v.min_Pa) + " Pa");
  v.lag_s = t.number("lag_s", v.lag_s, Range::closed(0.0, 10.0), "s");
  v.rate_limit_Pa_per_s = t.number("rate_limit_Pa_per_s", v.rate_limit_Pa_per_s, Range::non_negative(), "Pa/s");
  v.dead_time_ticks = static_cast<int>(t.integer("dead_time_ticks", 0, 0, 10000));
  v.rate_headroom = t.number("rate_headroom", v.rate_headroom, Range::open_closed(0.0, 1.0), "");
  v.feasibility_margin_Pa =
      t.number("feasibility_margin_Pa", v.feasibility_margin_Pa, Range::closed(0.0, 0.25 * (v.max_Pa - v.min_Pa)), "Pa");
  return v;
}

SensorSection read_sensor(const TableReader& t) {
  SensorSection s;
  s.quantisation_m = t.number("quantisation_m", 0.0, Range::closed(0.0, 0.01), "m");
  s.noise_std_m = t.number("noise_std_m", 0.0, Range::closed(0.0, 0.01), "m");
  s.delay_ticks = static_cast<int>(t.integer("delay_ticks", 0, 0, 10000));
  s.seed = static_cast<std::uint64_t>(t.integer("seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
  s.pressure_sensor = t.boolean("pressure_sensor", false);
  s.pressure_noise_std_Pa = t.number("pressure_noise_std_Pa", 0.0, Range::closed(0.0, 1e5), "Pa");
  return s;
}

std::vector<double> read_samples_file(const TableReader& t, const std::string& path) {
  std::ifstream in(path);
  if (!in) t.fail("file", "a readable text file of positions in m (one per line or comma-separated)");
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    for (char& c : tok)
      if (c == ',') c = ' ';
    std::istringstream ss(tok);
    double x = 0.0;
    while (ss >> x) {
      if (!std::isfinite(x)) t.fail("file", "finite positions in m");
      v.push_back(x);
    }
    if (!ss.eof()) t.fail("file", "numbers only (positions in m), found \"" + tok + "\"");
    if (v.size() > 10'000'000) t.fail("file", "at most 1e7 samples");
  }
  return v;
}

ReferenceSection read_reference(const TableReader& t, const std::string& base_dir) {
  ReferenceSection r;
  r.kind = t.choice("kind", "sine", {"sine", "samples"}) == "samples" ? ReferenceKind::samples : ReferenceKind::sine;
  if (r.kind == ReferenceKind::sine) {
    r.sine.amplitude_m = t.number("amplitude_m", r.sine.amplitude_m, Range::closed(0.0, 0.5), "m");
    r.sine.offset_m = t.number("offset_m", r.sine.offset_m, Range::closed(-0.5, 0.5), "m");
    r.sine.frequency_Hz = t.number("frequency_Hz", r.sine.frequency_Hz, Range::open_closed(0.0, 1000.0), "Hz");
    r.sine.phase_rad = t.number("phase_rad", r.sine.phase_rad, Range::closed(-10.0, 10.0), "rad");
    r.T_s = t.number("T_s", 1.0 / r.sine.frequency_Hz, Range::open_closed(0.0, 3600.0), "s");
    const double cycles = r.T_s * r.sine.frequency_Hz;
    if (std::abs(cycles - std::round(cycles)) > 1e-9 || std::round(cycles) < 1.0)
      t.fail("T_s", "a whole number of reference periods (Assumption 3: closed reference), T·f = " +
                        format_number(cycles));
  } else {
    r.T_s = t.number("T_s", Range::open_closed(0.0, 3600.0), "s");
    const bool has_file = t.has("file"), has_arr = t.has("positions_m");
    if (has_file == has_arr) t.fail(has_file ? "positions_m" : "file", "exactly one of file or positions_m");
    if (has_file) {
      r.samples_file = t.string("file", "");
      namespace fs = std::filesystem;
      fs::path p(r.samples_file);
      if (p.is_relative() && !base_dir.empty()) p = fs::path(base_dir) / p;
      r.positions_m = read_samples_file(t, p.string());
      if (r.positions_m.size() < 4) t.fail("file", "at least 4 positions (including t = T)");
    } else {
      r.positions_m = t.numbers("positions_m", Range::closed(-0.5, 0.5), "m", 4);
    }
    const double gap = r.positions_m.back() - r.positions_m.front();
    if (std::abs(gap) > 1e-9)
      t.fail(has_file ? "file" : "positions_m",
             "a closed reference (Assumption 3): last sample = first, gap " + format_number(gap) + " m");
  }
  return r;
}

// [controller.barrier]; a key still in [controller.rcilc] (its place before issue 16) is read there,
// with a one-line notice naming the new place; in both places it is refused.
BarrierGains read_barrier(const TableReader& ctl, const std::string& source, std::vector<std::string>& notices) {
  BarrierGains g;
  const TableReader now = ctl.table("barrier"), old = ctl.table("rcilc");
  auto read = [&](std::string_view key, double def, std::string_view unit) {
    if (!old.has(key)) return now.number(key, def, Range::positive(), unit);
    if (now.has(key)) old.fail(key, "given in [controller.barrier] too: keep only controller.barrier." + std::string(key));
    notices.push_back("config notice: " + source + ": controller.rcilc." + std::string(key) +
                      " has moved to controller.barrier." + std::string(key) + " (read from the old place)");
    return old.number(key, def, Range::positive(), unit);
  };
  g.kb1_m = read("kb1", g.kb1_m, "m");
  g.kb2_mps = read("kb2", g.kb2_mps, "m/s");
  g.kappa1 = read("kappa1", g.kappa1, "1/s");
  return g;
}

// The table of the file that holds a barrier key (for a (15) refusal that names where it was set).
TableReader barrier_table(const TableReader& ctl, std::string_view key) {
  const TableReader old = ctl.table("rcilc");
  return old.has(key) ? old : ctl.table("barrier");
}

RcilcGains read_rcilc(const TableReader& t) {
  RcilcGains g;
  g.kappa2 = t.number("kappa2", g.kappa2, Range::positive(), "1/s");
  g.p = t.number("p", g.p, Range::non_negative(), "Pa/(m/s)");
  g.q = t.number("q", g.q, Range::non_negative(), "1/(m^2)");
  g.alpha = t.number("alpha", g.alpha, Range::non_negative(), "(m/s^2)/(Pa*m)");
  g.beta = t.number("beta", g.beta, Range::non_negative(), "1/s^2");
  g.g_min = t.number("g_min", g.g_min, Range::positive(), "(m/s^2)/Pa");
  g.u_ilc_bar_Pa = t.number("u_ilc_bar_Pa", g.u_ilc_bar_Pa, Range::positive(), "Pa");
  const std::vector<double> tb = t.numbers("theta_bar", Range::positive(), "", 2);
  if (!tb.empty()) {
    if (tb.size() != 2) t.fail("theta_bar", "exactly 2 positive numbers [bound on K̄ in 1/s^2, bound on B̄ in 1/s]");
    g.theta_bar1 = tb[0];
    g.theta_bar2 = tb[1];
  }
  g.allow_violating_15 = t.boolean("allow_violating_15", false);
  return g;
}

ThetaSection read_theta(const TableReader& t) {
  ThetaSection h;
  h.enabled = t.boolean("enabled", h.enabled);
  auto range = [&](const char* lo_key, const char* hi_key, double& lo, double& hi, Range r, const char* unit) {
    lo = t.number(lo_key, lo, r, unit);
    hi = t.number(hi_key, hi, r, unit);
    if (!(hi > lo)) t.fail(hi_key, std::string("a value > ") + lo_key + " = " + format_number(lo));
  };
  range("spring_scale_min", "spring_scale_max", h.spring_scale_min, h.spring_scale_max, Range::closed(0.5, 1.5), "");
  range("damping_scale_min", "damping_scale_max", h.damping_scale_min, h.damping_scale_max, Range::closed(0.5, 1.5), "");
  range("lag_min_s", "lag_max_s", h.lag_min_s, h.lag_max_s, Range::closed(0.0, 0.05), "s");
  h.max_step_scale = t.number("max_step_scale", h.max_step_scale, Range::open_closed(0.0, 0.5), "");
  h.max_step_lag_s = t.number("max_step_lag_s", h.max_step_lag_s, Range::open_closed(0.0, 0.05), "s");
  h.apply_delay_trials = static_cast<int>(t.integer("apply_delay_trials", h.apply_delay_trials, 2, 100));
  h.min_windows = static_cast<int>(t.integer("min_windows", h.min_windows, 2, 10000));
  return h;
}

ControllerSection read_controller(const TableReader& t, const std::string& source, std::vector<std::string>& notices) {
  ControllerSection c;
  c.kind = parse_controller_kind(t.choice("kind", "rcilc", {"rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"}));
  c.dt_s = t.number("dt_s", c.dt_s, Range::closed(1e-7, 1.0), "s");
  c.barrier = read_barrier(t, source, notices);
  c.rcilc = read_rcilc(t.table("rcilc"));
  const TableReader sm = t.table("sampled");
  SampledRcilcGains& g = c.sampled;
  g.kappa2 = sm.number("kappa2", g.kappa2, Range::non_negative(), "1/s");
  g.position_ratio = sm.number("position_ratio", g.position_ratio, Range::non_negative(), "1/s");
  g.beta = sm.number("beta", g.beta, Range::non_negative(), "1/s^2");
  g.boundary_layer_mps = sm.number("boundary_layer_mps", g.boundary_layer_mps, Range::positive(), "m/s");
  g.gain_margin = sm.number("gain_margin", g.gain_margin, Range::open_closed(0.0, 0.99), "");
  g.learning_gain = sm.number("learning_gain", g.learning_gain, Range::closed(0.0, 1.99), "");
  // σ < dt/10 is the identity filter to within e^-50, and its 1/σ² overflows below ~1e-154 s,
  // which made u NaN at k = 0 (issue 19 item 13): refuse what cannot run.
  g.q_sigma_s = sm.number("q_sigma_s", g.q_sigma_s, Range::closed(0.1 * c.dt_s, 1.0), "s");
  g.lead_ticks = static_cast<int>(sm.integer("lead_ticks", g.lead_ticks, -1000, 1000));
  g.warm_start = sm.boolean("warm_start", g.warm_start);
  g.model_valve_lag_s = sm.number("model_valve_lag_s", g.model_valve_lag_s, Range::closed(-1.0, 10.0), "s");
  g.learning_gain_window_s =
      sm.number("learning_gain_window_s", g.learning_gain_window_s, Range::closed(-1.0, 1e4), "s");
  g.switch_guard_s = sm.number("switch_guard_s", g.switch_guard_s, Range::closed(0.0, 1e4), "s");
  g.switch_guard_after_s = sm.number("switch_guard_after_s", g.switch_guard_after_s, Range::closed(-1.0, 1e4), "s");
  g.switch_side_margin_Pa = sm.number("switch_side_margin_Pa", g.switch_side_margin_Pa, Range::closed(-1.0, 1e5), "Pa");
  g.switch_command_hold_s = sm.number("switch_command_hold_s", g.switch_command_hold_s, Range::closed(0.0, 1e4), "s");
  g.q_grid_ticks = static_cast<int>(sm.integer("q_grid_ticks", g.q_grid_ticks, 0, 1000));
  const TableReader th = t.table("theta");
  c.theta = read_theta(th);
  if (c.theta.enabled && c.kind != core::ControllerKind::rcilc_sampled)
    th.fail("enabled", "true only with controller.kind = \"rcilc\" (θ̂ rescales that law's model)");
  const TableReader pd = t.table("pd_ilc");
  c.pd_ilc.gamma_Pa_per_m = pd.number("gamma", c.pd_ilc.gamma_Pa_per_m, Range::non_negative(), "Pa/m");
  c.pd_ilc.upsilon_Pa_per_mps = pd.number("upsilon", c.pd_ilc.upsilon_Pa_per_mps, Range::non_negative(), "Pa/(m/s)");
  const TableReader inv = t.table("inverse_ilc");
  c.inverse_ilc.psi = inv.number("psi", c.inverse_ilc.psi, Range::closed(0.0, 2.0), "");
  const TableReader no = t.table("noilc");
  c.noilc.rho = no.number("rho", c.noilc.rho, Range::non_negative(), "m^2/Pa^2");
  c.noilc.lambda = no.number("lambda", c.noilc.lambda, Range::non_negative(), "m^2/Pa^2");
  if (!(c.noilc.rho + c.noilc.lambda > 0.0)) no.fail("lambda", "rho + lambda > 0 (the NOILC step must be bounded)");
  return c;
}

IdentifySection read_identify(const TableReader& t) {
  IdentifySection i;
  i.max_total_s = t.number("max_total_s", i.max_total_s, Range::closed(5.0, 90.0), "s");
  i.segment_s = t.number("segment_s", i.segment_s, Range::closed(1.0, 30.0), "s");
  i.low_ramps = static_cast<int>(t.integer("low_ramps", i.low_ramps, 1, 10));
  i.ramp_rate_Pa_per_s = t.number("ramp_rate_Pa_per_s", i.ramp_rate_Pa_per_s, Range::closed(1e3, 1e6), "Pa/s");
  i.low_ramp_rate_Pa_per_s = t.number("low_ramp_rate_Pa_per_s", i.low_ramp_rate_Pa_per_s, Range::closed(1e3, 1e6), "Pa/s");
  i.amplitude_Pa = t.number("amplitude_Pa", i.amplitude_Pa, Range::closed(1e3, 2e5), "Pa");
  return i;
}

EstimatorSection read_estimator(const TableReader& t) {
  EstimatorSection e;
  const std::string k = t.choice("kind", "plant-state", {"plant-state", "finite-difference", "kalman"});
  e.kind = k == "kalman" ? EstimatorKind::kalman
           : k == "finite-difference" ? EstimatorKind::finite_difference
                                      : EstimatorKind::plant_state;
  const TableReader fd = t.table("finite_difference");
  e.fd_cutoff_Hz = fd.number("cutoff_Hz", e.fd_cutoff_Hz, Range::positive(), "Hz");
  const TableReader kf = t.table("kalman");
  e.kalman_accel_std_mps2 = kf.number("accel_std_mps2", e.kalman_accel_std_mps2, Range::positive(), "m/s^2");
  e.kalman_position_std_m = kf.number("position_std_m", e.kalman_position_std_m, Range::positive(), "m");
  return e;
}

std::vector<FaultSpec> read_faults(const TableReader& root) {
  std::vector<FaultSpec> out;
  for (const TableReader& t : root.tables("faults")) {
    FaultSpec f;
    const std::string k = t.choice(
        "kind", "", {"sensor-stuck", "sensor-dropout", "sensor-nan", "sensor-spike", "valve-stuck", "added-delay"});
    if (k.empty()) t.fail("kind", "required: the fault kind");
    static constexpr FaultKind kinds[] = {FaultKind::sensor_stuck, FaultKind::sensor_dropout, FaultKind::sensor_nan,
                                          FaultKind::sensor_spike, FaultKind::valve_stuck,    FaultKind::added_delay};
    for (FaultKind fk : kinds)
      if (to_string(fk) == k) f.kind = fk;
    f.trial = static_cast<int>(t.integer("trial", 1, 1, 1'000'000));
    f.start_s = t.number("start_s", 0.0, Range::non_negative(), "s");
    f.duration_s = t.number("duration_s", Range::non_negative(), "s");
    f.magnitude = t.number("magnitude", 0.0, Range::any(), f.kind == FaultKind::added_delay ? "ticks" : "m");
    out.push_back(f);
  }
  return out;
}

}  // namespace

core::ControllerKind parse_controller_kind(std::string_view s) {
  using K = core::ControllerKind;
  for (K k : {K::rcilc_sampled, K::rcilc_paper, K::pd_ilc, K::inverse_ilc, K::noilc})
    if (core::to_string(k) == s) return k;
  throw ConfigError("config error: (command line): controller = " + std::string(s) +
                    ": one of rcilc, rcilc-paper, pd-ilc, inverse-ilc, noilc");
}

std::string_view to_string(EstimatorKind k) noexcept {
  switch (k) {
    case EstimatorKind::plant_state: return "plant-state";
    case EstimatorKind::finite_difference: return "finite-difference";
    case EstimatorKind::kalman: return "kalman";
  }
  return "unknown";
}

std::string_view to_string(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::sensor_stuck: return "sensor-stuck";
    case FaultKind::sensor_dropout: return "sensor-dropout";
    case FaultKind::sensor_nan: return "sensor-nan";
    case FaultKind::sensor_spike: return "sensor-spike";
    case FaultKind::valve_stuck: return "valve-stuck";
    case FaultKind::added_delay: return "added-delay";
  }
  return "unknown";
}

Condition15 check_condition_15(const ConstraintsSection& c, const BarrierGains& g) noexcept {
  Condition15 r;
  r.kb1_max = c.ks1_m - c.kc1_m;
  r.kb2_max = c.ks2_mps - c.kc2_mps - g.kappa1 * g.kb1_m;
  // A relative slack of 1e-12 so that kb chosen as exactly the bound (as the paper does) passes.
  r.kb1_ok = g.kb1_m <= r.kb1_max + 1e-12 * c.ks1_m;
  r.kb2_ok = g.kb2_mps <= r.kb2_max + 1e-12 * c.ks2_mps;
  return r;
}

core::ReferenceTrajectory Scenario::sampled_reference() const { return sampled_reference(controller.dt_s); }

core::ReferenceTrajectory Scenario::sampled_reference(double dt_s) const {
  if (reference.kind == ReferenceKind::sine) return core::sample_sine(reference.sine, reference.T_s, dt_s);
  return core::sampled_reference(reference.positions_m, reference.T_s, dt_s);
}

ModelSection Scenario::controller_model() const {
  if (has_model) return model;
  ModelSection m;
  m.params = plant.params;
  m.P0_Pa = plant.P0_Pa;
  m.valve_lag_s = controller.sampled.model_valve_lag_s >= 0.0 ? controller.sampled.model_valve_lag_s : valve.lag_s;
  m.friction_m_mps2 = plant.friction_m_mps2;
  m.friction_n_per_s = plant.friction_n_per_s;
  m.friction_sign = plant.friction_sign;
  return m;
}

Scenario read_scenario(const Document& doc) {
  const TableReader root = doc.root();
  Scenario s;
  s.source_file = doc.source_name();
  s.name = root.string("name", std::filesystem::path(doc.source_name()).stem().string());
  (void)root.string("description", "");
  s.plant = read_plant(root.table("plant"));
  s.valve = read_valve(root.table("valve"));
  if (!(s.plant.P0_Pa >= s.valve.min_Pa && s.plant.P0_Pa <= s.valve.max_Pa))
    root.table("plant").fail("P0_Pa", "a pressure inside the valve range [" + format_number(s.valve.min_Pa) + ", " +
                                          format_number(s.valve.max_Pa) + "] Pa");
  s.sensor = read_sensor(root.table("sensor"));
  const TableReader ref_t = root.table("reference");
  s.reference = read_reference(ref_t, doc.base_dir());
  const TableReader ctl_t = root.table("controller");
  s.controller = read_controller(ctl_t, s.source_file, s.notices);

  // [model]: the controller's model apart from the sim's truth (issue 15). τ̂ has one home: model.valve_lag_s;
  // controller.sampled.model_valve_lag_s (its old place) is read only without [model], with a notice.
  const TableReader sampled_t = ctl_t.table("sampled");
  s.has_model = root.has("model");
  if (s.has_model) {
    const TableReader mt = root.table("model");
    s.model = read_model(mt, s.valve, s.plant.P0_Pa);
    if (mt.has("P0_Pa") && root.table("plant").has("P0_Pa") && s.model.P0_Pa != s.plant.P0_Pa)
      mt.fail("P0_Pa", "equal to plant.P0_Pa = " + format_number(s.plant.P0_Pa) +
                           " Pa (one operating point (2) for the sim and the controller), or give it in one place");
    s.plant.P0_Pa = s.model.P0_Pa;  // the sim runs at the controller's operating point
    if (sampled_t.has("model_valve_lag_s"))
      sampled_t.fail("model_valve_lag_s", "left out: with a [model] section, τ̂ is model.valve_lag_s");
  } else {
    s.model_notice = "config notice: " + s.source_file +
                     ": no [model] section: the controller's model is [plant]'s (sim truth before [plant.model_error]; "
                     "pmilc-identify writes a [model] for a real muscle)";
    if (sampled_t.has("model_valve_lag_s"))
      s.notices.push_back("config notice: " + s.source_file +
                          ": controller.sampled.model_valve_lag_s has moved to model.valve_lag_s (read from the old place; "
                          "< 0 there: valve.lag_s)");
  }

  // N·dt = T (the loop wraps the phase at N).
  try {
    (void)s.ticks_per_trial();
  } catch (const std::invalid_argument&) {
    ctl_t.fail("dt_s", "a tick period that divides reference.T_s = " + format_number(s.reference.T_s) +
                           " s exactly (N·dt = T)");
  }
  // Issue 19 item 9: every buffer, the state file, the learning schedule and replay scale with N;
  // T = 3600 s at dt = 1e-4 s meant an 864 MB state file and minutes of set-up. Bound it up front.
  if (const std::size_t n = s.ticks_per_trial(); n > kMaxTicksPerTrial)
    ctl_t.fail("dt_s", "N = T/dt = " + std::to_string(n) + " ticks per trial is above the limit of " +
                           std::to_string(kMaxTicksPerTrial) + " (≈ " +
                           std::to_string(kMaxTicksPerTrial * 3 * 8 / 1000000) +
                           " MB per state file at 3 channels): shorten reference.T_s or raise dt_s");
  core::ReferenceTrajectory ref;
  try {
    ref = s.sampled_reference();
  } catch (const std::invalid_argument& e) {
    ref_t.fail(s.reference.kind == ReferenceKind::sine ? "T_s" : (ref_t.has("file") ? "file" : "positions_m"), e.what());
  }

  // [constraints]: kc defaults from the reference; kc < ks ((9) needs room for the error).
  const TableReader con = root.table("constraints");
  // Upper ends: a muscle's stroke is centimetres; 1e300 passed and made every margin meaningless.
  s.constraints.ks1_m = con.number("ks1", s.constraints.ks1_m, Range::open_closed(0.0, 1.0), "m");
  s.constraints.ks2_mps = con.number("ks2", s.constraints.ks2_mps, Range::open_closed(0.0, 10.0), "m/s");
  const double need1 = ref.max_abs_x1(), need2 = ref.max_abs_x2();
  s.constraints.kc1_m = con.number("kc1", need1, Range::positive(), "m");
  s.constraints.kc2_mps = con.number("kc2", need2, Range::positive(), "m/s");
  // Assumption 1 (5): the reference must lie inside kc (a relative 1e-9 for sampling round-off).
  if (s.constraints.kc1_m < need1 * (1 - 1e-9))
    con.fail("kc1", "a bound >= max|x_r1| = " + format_number(need1) + " m (Assumption 1, (5))");
  if (s.constraints.kc2_mps < need2 * (1 - 1e-9))
    con.fail("kc2", "a bound >= max|x_r2| = " + format_number(need2) + " m/s (Assumption 1, (5))");
  if (!(s.constraints.kc1_m < s.constraints.ks1_m))
    con.fail("kc1", "a bound < ks1 = " + format_number(s.constraints.ks1_m) + " m (Section II.B)");
  if (!(s.constraints.kc2_mps < s.constraints.ks2_mps))
    con.fail("kc2", "a bound < ks2 = " + format_number(s.constraints.ks2_mps) + " m/s (Section II.B)");

  // (15), unless the file explicitly allows running outside it.
  const Condition15 c15 = check_condition_15(s.constraints, s.controller.barrier);
  if (!s.controller.rcilc.allow_violating_15) {
    if (!c15.kb1_ok)
      barrier_table(ctl_t, "kb1").fail("kb1", "kb1 <= ks1 - kc1 = " + format_number(c15.kb1_max) + " m (15)");
    if (!c15.kb2_ok)
      barrier_table(ctl_t, "kb2").fail("kb2", "kb2 <= ks2 - kc2 - kappa1*kb1 = " + format_number(c15.kb2_max) + " m/s (15)");
  }
  s.estimator = read_estimator(root.table("estimator"));
  s.identify = read_identify(root.table("identify"));
  s.faults = read_faults(root);
  return s;
}

Scenario load_scenario(const std::string& path) {
  const Document doc = Document::load_file(path);
  Scenario s = read_scenario(doc);
  doc.ignore_sections({"supervisor", "telemetry", "persistence", "realtime", "backend", "daemon", "commands"});
  doc.finish();
  return s;
}

}  // namespace pmilc::config
