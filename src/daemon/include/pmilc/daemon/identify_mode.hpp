// pmilcd --identify (issue 15 item 2): the identification experiment through the normal loop, and the
// feasibility gate every learning run passes first (item 4). daemon.cpp keeps only the mode switch.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "pmilc/core/controller.hpp"
#include "pmilc/daemon/daemon_config.hpp"

namespace pmilc::daemon {

// The config an identification run uses, from the learning run's: the supervisor stays armed (ks1/ks2
// margins, valve range, sensor checks) but without its tracking-error check (there is no reference to
// track: the excitation moves x over the stroke); every tick published (decimation 1: the fit needs each
// sample); the trial count the experiment needs; no live table (a trial is only a stretch of the run).
void prepare_identification(DaemonConfig& c);

// The excitation law (pmilc::identify::IdentificationLaw) for this config.
[[nodiscard]] std::unique_ptr<core::Controller> make_identification_law(const DaemonConfig& c);

// True once the experiment has ended (the law must come from make_identification_law).
[[nodiscard]] bool identification_done(const core::Controller& law) noexcept;

// The summary line of an identification run (stdout), and its exit status: 0 when the experiment ran to its
// end without a trip, 1 otherwise (the log holds what ran; pmilc-identify says what it lacks).
int print_identification_summary(std::FILE* out, std::FILE* err, const core::Controller& law, std::uint64_t trips,
                                 std::uint64_t ticks);

// Item 4: "" if the reference is trackable by [model] (study/feasibility.hpp), else the refusal line.
[[nodiscard]] std::string feasibility_refusal(const config::Scenario& s);

}  // namespace pmilc::daemon
