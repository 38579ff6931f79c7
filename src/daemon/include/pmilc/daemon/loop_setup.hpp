// The one loop set-up (issue 16): a daemon config and the built parts → the LoopSetup of the control
// loop, for pmilcd (daemon.cpp) and pmilc-latency, so both run the same loop (period, reference,
// estimator periods, metrics gains, realtime request). Each caller then sets what is its own
// (pmilcd: first/learned trial, trial count, probe; pmilc-latency: its realtime flags, probe).
#pragma once

#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/daemon_config.hpp"

namespace pmilc::daemon {

struct LoopParts {
  hal::Backend* backend = nullptr;               // configured and active
  core::Controller* law = nullptr;
  core::VelocityEstimator* estimator = nullptr;  // laws::make_estimator (plant-state: the sim's truth)
  supervisor::Supervisor* supervisor = nullptr;
  telemetry::Publisher* publisher = nullptr;     // nullptr: no per-tick telemetry
  bool simulated = true;                         // the sim backend (its plant steps once per tick)
};

[[nodiscard]] LoopSetup make_loop_setup(const DaemonConfig& c, const LoopParts& parts);

}  // namespace pmilc::daemon
