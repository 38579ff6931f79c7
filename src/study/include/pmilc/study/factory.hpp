// Builds the control law, the velocity estimator and the sim settings a scenario describes.
#pragma once

#include <memory>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/sim/sim_backend.hpp"

namespace pmilc::study {

// The law of scenario.controller.kind. "rcilc" is the product's sampled variant
// (core/rcilc_sampled.hpp, [controller.sampled], docs/control.md); "rcilc-paper" is (16)–(19) as printed.
// Throws config::ConfigError (one line) if the law refuses the settings.
[[nodiscard]] std::unique_ptr<core::Controller> make_controller(const config::Scenario& s);

// nullptr for "plant-state" (the law sees the true plant state, as the paper assumes).
[[nodiscard]] std::unique_ptr<core::VelocityEstimator> make_estimator(const config::Scenario& s);

// valve → plant → sensor (+ faults) at the controller tick.
[[nodiscard]] sim::SimSettings make_sim_settings(const config::Scenario& s);

}  // namespace pmilc::study
