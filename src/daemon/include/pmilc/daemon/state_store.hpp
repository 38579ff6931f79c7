// Learning memory at start-up: load a matching state file and resume, refuse or
// ignore a mismatching one, reject a corrupted one (kept, never overwritten, until the
// operator starts with --fresh: then it is renamed *.corrupt-<time>), or start from
// zero / from the model inverse (warm start).
#pragma once

#include <cstdint>
#include <filesystem>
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
};

[[nodiscard]] persistence::StateExpectation expectation(const config::Scenario& s, const core::Controller& law);
// Per channel of the law, the largest |value| a learned trial can store under this config.
[[nodiscard]] std::vector<persistence::ChannelBound> channel_bounds(const config::Scenario& s,
                                                                    const core::Controller& law);

// Size of the state file of this law [bytes] (the start-up write probe writes as many).
[[nodiscard]] std::uint64_t state_file_bytes(const core::Controller& law);

// Prepares law.memory() before the loop starts. Throws StartupError on refusal.
[[nodiscard]] MemoryStart prepare_memory(const DaemonConfig& cfg, const std::filesystem::path& state_dir, bool fresh,
                                         core::Controller& law);

// u_ilc of the nominal model's exact inverse along the reference: P_k − P0 of (1)/(44)
// with the configured load, friction ignored, clamped to ±ū_ilc (18). Into the
// previous-trial channel "u_ilc". Throws StartupError if the law has no such channel.
void warm_start_model_inverse(const config::Scenario& s, core::Controller& law);

}  // namespace pmilc::daemon
