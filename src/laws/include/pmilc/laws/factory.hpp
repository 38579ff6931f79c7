// pmilc::laws — builds the control law and the velocity estimator a scenario describes (one factory
// for pmilc-sim, pmilcd, pmilc-replay and pmilc-latency). The simulated plant is study/sim_settings.hpp.
#pragma once

#include <memory>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/truth_estimator.hpp"

namespace pmilc::laws {

// The law of scenario.controller.kind. "rcilc" is the product's sampled variant
// (core/rcilc_sampled.hpp, [controller.barrier] + [controller.sampled], docs/control.md); "rcilc-paper" is (16)–(19) as printed.
// Throws config::ConfigError (one line) if the law refuses the settings.
[[nodiscard]] std::unique_ptr<core::Controller> make_controller(const config::Scenario& s);

// The estimator of [estimator]; never nullptr. "plant-state" is a core::TruthEstimator reading
// `truth` (the sim backend; pmilc-replay: the logged state), so the loop sees only the estimator
// interface. Throws config::ConfigError (one line) if the settings are refused, or for "plant-state"
// without a truth (the hardware has none).
[[nodiscard]] std::unique_ptr<core::VelocityEstimator> make_estimator(const config::Scenario& s,
                                                                      const core::TrueStateSource* truth);


}  // namespace pmilc::laws
