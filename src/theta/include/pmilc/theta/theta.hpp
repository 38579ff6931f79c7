// θ̂ in the trial domain (issue 14 item 2; docs/control.md "θ̂ in the trial domain"): the
// controller's model (1)/(44) scaled by θ̂ = (K factor, B factor, valve lag τ̂), F held.
// Why F is held: one trial of the 0.5 Hz reference pins the RATIOS F:K:B but hardly their common
// scale (core/model_fit.hpp, measured ×0.3–0.85 together when all three are free), so the F of the
// identified model is kept and K, B, τ̂ are fitted with it fixed. A factor the trial does not identify
// (its interval too wide, or outside the estimator's box) is held at its current value.
// The update is bounded (the [controller.theta] box) and rate-limited (a max step per trial): proj
// (19) of the paper in spirit, applied between trials rather than per tick.
// Configure/between-trials code: allocates, never on the RT thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/model_fit.hpp"

namespace pmilc::theta {

struct Theta {
  double spring_scale = 1.0;   // K(P) of the model × this [1]
  double damping_scale = 1.0;  // B(P) × this [1]
  double lag_s = 0.01;         // τ̂ the law compensates [s]
  std::int64_t fitted_trial = 0;   // the trial whose data gave this θ̂ (0: the configured model)
  std::int64_t applied_trial = 0;  // the first trial that ran with it (0: from the start)
  friend bool operator==(const Theta&, const Theta&) = default;
};

// θ̂ at start-up: factors 1, τ̂ = the model's lag (Scenario::controller_model().valve_lag_s).
[[nodiscard]] Theta initial_theta(const config::Scenario& s);
// "" if θ̂ lies in the configured box, else one phrase saying which value is outside (state-file load).
[[nodiscard]] std::string outside_box(const Theta& t, const config::ThetaSection& box);

// THE one place θ̂ enters the model: the scenario the laws factory builds the law from, with a [model]
// (issue 15: Scenario::controller_model()) scaled by θ̂ (K, B slope and offset alike, as
// [plant.model_error] scales the sim's plant) and its lag τ̂. The sim plant ([plant]) is untouched.
[[nodiscard]] config::Scenario believed_scenario(const config::Scenario& s, const Theta& t);
// The law of believed_scenario (laws::make_controller), with the configured model's switch guard (no
// learning where the law of the configured model does not learn: the learned feed-forward crosses P_th
// there). configured_law: that law when the caller has it (else built here). Throws config::ConfigError.
[[nodiscard]] std::unique_ptr<core::Controller> make_theta_law(const config::Scenario& s, const Theta& t,
                                                             const core::Controller* configured_law = nullptr);

// One trial as the RT thread recorded it (x as the sensor reports it, the valve command written).
struct TrialData {
  std::span<const double> x_m;
  std::span<const double> command_Pa;
  std::span<const std::uint8_t> valid;
  double initial_pressure_Pa = std::numeric_limits<double>::quiet_NaN();  // the command before tick 0
};

struct ThetaUpdate {
  Theta theta;                    // the new θ̂ (bounded, rate-limited); = current if nothing identified
  core::ScaleFitResult fit;       // what the estimator said (intervals, identified flags)
  bool spring_moved = false, damping_moved = false, lag_moved = false;
};

// core::fit_scales on one trial against the model of `s` (unscaled), prior = current θ̂, F held; then
// θ̂_new = clamp_box(θ̂ + clamp(θ̂_fit − θ̂, ±max_step)) for each identified factor (the others held).
[[nodiscard]] ThetaUpdate update_theta(const config::Scenario& s, const Theta& current, const TrialData& d,
                                       std::int64_t fitted_trial);

}  // namespace pmilc::theta
