// The simulated plant a scenario describes: valve → plant → sensor (+ faults) at the controller tick.
#pragma once

#include "pmilc/config/scenario.hpp"
#include "pmilc/sim/sim_backend.hpp"

namespace pmilc::study {

// [plant], [valve], [sensor], [[faults]] (with [plant.model_error] applied to the plant only).
[[nodiscard]] sim::SimSettings make_sim_settings(const config::Scenario& s);

}  // namespace pmilc::study
