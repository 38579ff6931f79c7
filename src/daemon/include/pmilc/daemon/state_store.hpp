// Learning memory at start-up: load a matching state file and resume, refuse or
// ignore a mismatching one, reject a corrupted one (kept, never overwritten, until the
// operator starts with --fresh: then it is renamed *.corrupt-<time>), or start from
// zero / from the model inverse (warm start).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/persistence/state_file.hpp"

namespace pmilc::daemon {

// A refusal that stops the daemon before anything starts (exit 2, one line).
class StartupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MemoryStart {
  std::int64_t learned_trial = 0;     // trial whose buffers are now in memory().previous (0: none)
  std::vector<std::string> notes;     // one line each (info or warning) for the log
  bool loaded = false;
  bool warm_started = false;
  std::optional<persistence::ThetaState> theta;  // [controller.theta]: the θ̂ of the loaded file (in its box)
};

[[nodiscard]] persistence::StateExpectation expectation(const config::Scenario& s, const core::Controller& law,
                                                       bool hw_backend);
// Per channel of the law, the largest |value| a learned trial can store under this config.
[[nodiscard]] std::vector<persistence::ChannelBound> channel_bounds(const config::Scenario& s,
                                                                    const core::Controller& law);

// Size of the state file of this law [bytes] (the start-up write probe writes as many): the version 2
// header with its θ̂ section when [controller.theta] is on, else version 1's.
[[nodiscard]] std::uint64_t state_file_bytes(const core::Controller& law, bool theta_on);

// Prepares law.memory() before the loop starts. Throws StartupError on refusal.
// carry_buffers (--carry-buffers): a file written under other settings of the same N, C, dt
// and kind is loaded anyway (the operator's deliberate change), with a note naming what changed.
[[nodiscard]] MemoryStart prepare_memory(const DaemonConfig& cfg, const std::filesystem::path& state_dir, bool fresh,
                                         core::Controller& law, bool carry_buffers = false);

// u_ilc of the nominal model's exact inverse along the reference: P_k − P0 of (1)/(44)
// with the configured load, friction ignored, clamped to ±ū_ilc (18). Into the
// previous-trial channel "u_ilc". Throws StartupError if the law has no such channel.
void warm_start_model_inverse(const config::Scenario& s, core::Controller& law);

}  // namespace pmilc::daemon
