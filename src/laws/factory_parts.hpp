// The pieces of make_controller (factory.cpp) that live in their own translation units, so the
// heavy template code of each law compiles in parallel. Private to pmilc_laws.
#pragma once

#include <cstddef>
#include <memory>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/state_space.hpp"

namespace pmilc::laws::detail {

// (3) at P0 on the inflation branch, ZOH at the tick: the nominal model the model-based laws invert.
core::DiscreteStateSpace<2> nominal_model(const config::Scenario& s);
std::unique_ptr<core::Controller> make_sampled_rcilc(const config::Scenario& s);  // factory_sampled_rcilc.cpp
std::unique_ptr<core::Controller> make_inverse_ilc(const config::Scenario& s, std::size_t N);  // factory_lifted.cpp
std::unique_ptr<core::Controller> make_noilc(const config::Scenario& s, std::size_t N);        // factory_lifted.cpp

}  // namespace pmilc::laws::detail
