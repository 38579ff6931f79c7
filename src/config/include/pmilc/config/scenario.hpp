// A study/daemon scenario: the sections the study owns ([plant] [valve] [sensor]
// [reference] [constraints] [controller] [estimator] [[faults]]), read strictly
// from TOML. Plain data in SI units; the sim and the laws get their own settings
// from it (see src/study/).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pmilc/config/reader.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reference.hpp"

namespace pmilc::config {

// Upper bound on N = T/dt (issue 19 item 9): 10 minutes of 1 kHz trial, 14.4 MB of buffers at
// 3 channels; the rcilc set-up (kv*, γ*, Q rows) is linear in N.
inline constexpr std::size_t kMaxTicksPerTrial = 600'000;

enum class PlantModel { physical, reduced };

struct PlantSection {
  PlantModel model = PlantModel::physical;
  core::PhysicalParams params{};  // (44) with the load mass applied
  double P0_Pa = 1.8e5;           // nominal pressure of (2)
  // d(x) = sign·(m·sgn(x2) + n·x2) added to ẋ2 of (4). sign = −1: friction opposes motion
  // (dissipative); +1: the paper's formula taken literally.
  double friction_m_mps2 = 0.02;
  double friction_n_per_s = 2.0;
  double friction_sign = -1.0;
  int substeps = 0;               // RK4 substeps per controller tick; 0 = automatic (sim picks a converged count)
  // [plant.model_error]: the SIMULATED plant's F, K, B of (44) scaled (slope and offset) against
  // the model every law and estimator uses (issue 9's robustness case). 1 = no error.
  double force_scale = 1.0;
  double spring_scale = 1.0;
  double damping_scale = 1.0;
  // [plant.drift]: the SIMULATED plant's F, K, B drift on top of that, × (1 + rate·n) from trial n + 1
  // on (n capped at until_trial; 0 = not capped): a warming muscle. 0 = none.
  double drift_force_per_trial = 0.0;
  double drift_spring_per_trial = 0.0;
  double drift_damping_per_trial = 0.0;
  int drift_until_trial = 0;
  double initial_x1_m = 0.0;      // x(0) = x_s(0) − x0 of the first trial
  double initial_x2_mps = 0.0;
};

// [model]: what the controller believes (issue 15) — the three-element model (1) every law, the gain
// limits, the estimators' models, the warm start and the feasibility check use; [plant] is only the
// sim's truth. Read it with Scenario::controller_model(): without a [model] section the model is
// [plant]'s (params, P0, friction) with τ̂ = controller.sampled.model_valve_lag_s or valve.lag_s, as
// before issue 15. pmilc-identify writes this section.
struct ModelSection {
  core::PhysicalParams params{};  // F(P), K(P) per branch + switch pressure, B(P) per branch, load mass
  double P0_Pa = 1.8e5;           // nominal pressure of (2), the operating point u = P − P0 [Pa]
  double valve_lag_s = 0.0;       // τ̂: the valve's first-order lag the inverse and the gain limits compensate [s]
  double friction_m_mps2 = 0.0;   // the model's friction d(x) (feasibility's exact input), physical sign
  double friction_n_per_s = 0.0;
  double friction_sign = -1.0;
};

// [identify]: the identification experiment of pmilcd --identify (core/excitation.hpp); the defaults are
// the ≤ 90 s experiment the fit's accuracy was measured with (docs/results-identify.md).
struct IdentifySection {
  double max_total_s = 88.0;             // the run ends by then (issue 15: ≤ 90 s) [s]
  double segment_s = 15.0;               // each of the 3 dynamic segments (steps + multisine) [s]
  int low_ramps = 3;                     // slow ramps on the low spring branch
  double ramp_rate_Pa_per_s = 5e4;
  double low_ramp_rate_Pa_per_s = 1e4;
  double amplitude_Pa = 4e4;             // peak of the steps + multisine [Pa]
};

struct ValveSection {
  double min_Pa = 0.0;            // VPPM-6L range 0–6 bar
  double max_Pa = 6e5;
  double lag_s = 0.0;             // first-order lag time constant; 0 = none
  double rate_limit_Pa_per_s = 0.0;  // 0 = none
  int dead_time_ticks = 0;
  double rate_headroom = 0.5;     // feasibility: the share of the rate limit the exact input may use
  double feasibility_margin_Pa = 0.0;  // feasibility: the exact input must stay this far inside [min_Pa, max_Pa]
};

struct SensorSection {
  double quantisation_m = 0.0;    // 0 = none
  double noise_std_m = 0.0;
  int delay_ticks = 0;
  std::uint64_t seed = 1;
  bool pressure_sensor = false;
  double pressure_noise_std_Pa = 0.0;
};

enum class ReferenceKind { sine, samples };

struct ReferenceSection {
  ReferenceKind kind = ReferenceKind::sine;
  core::SineReference sine{};     // (45) by default
  std::vector<double> positions_m;  // kind = samples: x_r1 at t = 0, T/n, …, T (last = first)
  std::string samples_file;       // where positions came from ("" = inline array)
  double T_s = 1.0;               // trial period
};

struct ConstraintsSection {
  double ks1_m = 0.05;            // (9)
  double ks2_mps = 0.18;
  double kc1_m = 0.0;             // (5); default: max|x_r1| of the reference
  double kc2_mps = 0.0;           // default: max|x_r2|
};

// [controller.barrier]: the errors of II.B and the barriers (14), shared by both RCILC laws (and the
// per-trial metrics). Read from [controller.rcilc] too, with a notice (the old place, before issue 16).
struct BarrierGains {
  double kb1_m = 0.01;            // barrier on |z1| [m]
  double kb2_mps = 0.024;         // barrier on |z2| [m/s]
  double kappa1 = 3.0;            // σ gain [1/s]
};

struct RcilcGains {               // [controller.rcilc]: the paper's (16)–(19), Section V.B values by default
  double kappa2 = 10.0;           // [1/s]
  double p = 1e6;                 // (16b) learning gain [Pa/(m/s)]
  double q = 5e4;                 // (16c) adaptation gain [1/(m·s)·…], see configs
  double alpha = 0.00039;         // (7) LLC bound of g
  double beta = 2.02;             // (8) LLC bound of d
  double g_min = 5.87e-4;         // Property 1 [(m/s²)/Pa]
  double u_ilc_bar_Pa = 4.2e5;    // (18) projection bound ū_ilc
  double theta_bar1 = 7000.0;     // (19) projection bounds θ̄ ≥ sup|θ|: K̄ < 6320 [1/s²]
  double theta_bar2 = 1200.0;     //                          B̄ < 1084 [1/s]
  bool allow_violating_15 = false;  // run although (15) fails (then only with --allow-infeasible)
};

struct PdIlcGains {               // (46)
  double gamma_Pa_per_m = 6e6;
  double upsilon_Pa_per_mps = 2e6;
};

struct InverseIlcGains {          // (47)
  double psi = 1.0;
};

struct NoilcGains {               // norm-optimal ILC: min ‖e‖² + ρ‖u‖² + λ‖Δu‖² (core/noilc.hpp)
  double rho = 0.0;               // input-size weight [m²/Pa²]
  double lambda = 1e-12;          // input-change weight [m²/Pa²]
};

struct SampledRcilcGains {        // [controller.sampled]: the product's "rcilc" (core/rcilc_sampled.hpp) besides the barrier
  double kappa2 = 8.0;            // nominal velocity loop gain c_k·kv [1/s]
  double position_ratio = 0.0;    // extra position feedback r [1/s]
  double beta = 0.0;              // β‖z̄‖·sat(z2/w) term [1/s²]
  double boundary_layer_mps = 5e-3;  // w [m/s]
  double gain_margin = 0.5;       // η: kv ≤ η·(sampled-loop limit) every tick
  double learning_gain = 0.3;     // γ
  double q_sigma_s = 0.05;        // Gaussian Q-filter σ [s]
  int lead_ticks = 0;
  bool warm_start = true;         // start from the model inverse
  double model_valve_lag_s = -1.0;  // τ̂ [s] of a config without [model] (its old place); < 0 = valve.lag_s
  double learning_gain_window_s = 0.0;  // c̃_k = max c over ±window [s]; 0 = local c_k, < 0 = whole trial
  double switch_guard_s = 0.05;     // no learning within ±guard of a spring-branch switch [s]
  double switch_guard_after_s = -1.0;  // the guard's width after a switch [s]; < 0 = switch_guard_s
  double switch_command_hold_s = 0.0;  // with the side clamp: the whole command kept on the side for this long after a crossing [s]
  double switch_side_margin_Pa = -1.0;  // ≥ 0: learn by the switches, P_ff kept on the warm start's side of P_th [Pa]
  int q_grid_ticks = 0;             // learning row exact every M ticks, cubic between; 0 = auto (σ/10), 1 = every row
};

// [controller.theta]: the trial-domain θ̂ of "rcilc" (src/theta, docs/control.md "θ̂ in the trial domain").
// θ̂ = (K scale, B scale, valve lag τ̂) of the controller's model, fitted from one trial's measured
// samples and valve commands (core::fit_scales), F held (one trial pins F:K:B's ratios, not their scale).
struct ThetaSection {
  bool enabled = false;
  double spring_scale_min = 0.85, spring_scale_max = 1.15;    // the box of K's factor [1]
  double damping_scale_min = 0.75, damping_scale_max = 1.25;  // the box of B's factor [1]
  double lag_min_s = 0.005, lag_max_s = 0.02;                 // the box of τ̂ [s]
  double max_step_scale = 0.05;   // largest change of a factor per update [1] (rate limit, (19) in spirit)
  double max_step_lag_s = 0.002;  // largest change of τ̂ per update [s]
  int apply_delay_trials = 2;     // θ̂ fitted from trial k is applied from trial k + this (≥ 2: the worker's trial)
  int min_windows = 5;            // fewer usable 100 ms windows in a trial: no update
};

struct ControllerSection {
  core::ControllerKind kind = core::ControllerKind::rcilc_sampled;
  double dt_s = 1e-3;             // controller tick period
  BarrierGains barrier{};
  RcilcGains rcilc{};
  SampledRcilcGains sampled{};
  ThetaSection theta{};
  PdIlcGains pd_ilc{};
  InverseIlcGains inverse_ilc{};
  NoilcGains noilc{};
};

enum class EstimatorKind { plant_state, finite_difference, kalman };

struct EstimatorSection {
  EstimatorKind kind = EstimatorKind::plant_state;
  double fd_cutoff_Hz = 100.0;    // finite-difference: first-order low-pass cutoff on ẋ [Hz]
  double kalman_accel_std_mps2 = 1.0;
  double kalman_position_std_m = 1e-5;
};

enum class FaultKind { sensor_stuck, sensor_dropout, sensor_nan, sensor_spike, valve_stuck, added_delay };

struct FaultSpec {
  FaultKind kind = FaultKind::sensor_stuck;
  int trial = 1;                  // 1-based trial it starts in
  double start_s = 0.0;           // time into that trial
  double duration_s = 0.0;
  double magnitude = 0.0;         // spike: m; added-delay: ticks; others unused
};

struct Scenario {
  std::string name;
  std::string source_file;
  PlantSection plant;
  ModelSection model;             // valid only when has_model; use controller_model()
  bool has_model = false;         // the file has a [model] section
  ValveSection valve;
  SensorSection sensor;
  ReferenceSection reference;
  ConstraintsSection constraints;
  ControllerSection controller;
  EstimatorSection estimator;
  IdentifySection identify;
  std::vector<FaultSpec> faults;
  // One line each, for the user (stderr): old keys read from their former place (e.g.
  // "config notice: f.toml: controller.rcilc.kb1 has moved to controller.barrier.kb1 (read from the old place)").
  std::vector<std::string> notices;
  // "config notice: f.toml: no [model] section: …" when the file has none (printed by the mains beside
  // notices; kept apart so that notices stays the list of moved keys).
  std::string model_notice;

  [[nodiscard]] std::size_t ticks_per_trial() const { return core::ticks_per_trial(reference.T_s, controller.dt_s); }
  // The controller tick in whole ns: one rounding for the daemon, the study runner, pmilc-latency and
  // pmilc-replay (whose gap limit must equal the daemon's).
  [[nodiscard]] std::int64_t period_ns() const { return static_cast<std::int64_t>(std::llround(controller.dt_s * 1e9)); }
  // The reference sampled at the controller tick.
  [[nodiscard]] core::ReferenceTrajectory sampled_reference() const;
  [[nodiscard]] core::ReferenceTrajectory sampled_reference(double dt_s) const;
  // THE model the controller believes (issue 15): [model] if given, else [plant]'s values with τ̂ =
  // controller.sampled.model_valve_lag_s (≥ 0) or valve.lag_s. Computed on each call, so a caller that
  // edits plant/valve/sampled fields of a scenario without [model] (pmilc-sweep, replay's what-if) moves it.
  [[nodiscard]] ModelSection controller_model() const;
};

// Reads the study's sections from a document (does not call finish(): the caller
// may read further sections, e.g. the daemon's, and then calls doc.finish()).
[[nodiscard]] Scenario read_scenario(const Document& doc);

// load_file + read_scenario + ignore the daemon's sections + finish.
[[nodiscard]] Scenario load_scenario(const std::string& path);

[[nodiscard]] core::ControllerKind parse_controller_kind(std::string_view s);  // throws ConfigError
[[nodiscard]] std::string_view to_string(EstimatorKind k) noexcept;
[[nodiscard]] std::string_view to_string(FaultKind k) noexcept;

// (15): kb1 ≤ ks1 − kc1 and kb2 ≤ ks2 − kc2 − κ1·kb1.
struct Condition15 {
  bool kb1_ok = false;
  bool kb2_ok = false;
  double kb1_max = 0.0;
  double kb2_max = 0.0;
  [[nodiscard]] bool holds() const noexcept { return kb1_ok && kb2_ok; }
};
[[nodiscard]] Condition15 check_condition_15(const ConstraintsSection& c, const BarrierGains& g) noexcept;

}  // namespace pmilc::config
