// Bit-exact verification of a logged run: the law (and estimator) rebuilt from the
// recorded config and the first replayed trial's buffers, fed the logged sensor inputs
// tick by tick; every replayed command must equal the logged one bit for bit.
// It runs the daemon's own tick (pipeline::TickPipeline) without a supervisor: sense() from the
// run's first logged tick (update_sample with the logged x1_measured, sample_sequence, sample_periods
// and u_applied = the previous tick's logged valve_pressure − P0, 0 before the first tick; reset at
// the run's first sample), act() from the first replayed trial, end_trial() at each logged boundary.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>

#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/replay/log_index.hpp"
#include "pmilc/theta/theta.hpp"

namespace pmilc::replay {

// The config the run used, from the log's CONFIG record, else from a file beside the
// log (LOG.toml). Throws LogError naming both places if neither exists, or on a
// version mismatch (log_format_version, state_format_version, settings hash).
[[nodiscard]] daemon::DaemonConfig logged_config(const LogIndex& ix);

// [controller.theta]: the θ̂ a trial ran with, as the daemon logged it with the trial's buffers
// (meaningful when b.has_theta).
[[nodiscard]] theta::Theta logged_theta(const pmilc_lcm::pmilc_buffers_t& b);

struct VerifyOptions {
  std::int64_t from_trial = 0;   // 0: the first trial with logged buffers
  std::int64_t to_trial = 0;     // 0: the last trial in the log
  std::string csv_dir;           // "" = none; else replay-verify.csv (per tick, logged vs replayed)
};

enum class VerifyStatus { identical, differs, incomplete };

struct VerifyResult {
  VerifyStatus status = VerifyStatus::incomplete;
  std::int64_t ticks = 0;                  // ticks replayed and compared
  std::int64_t first_trial = 0, last_trial = 0;
  double seconds = 0.0;                    // wall time of the replay loop
  // First difference (status differs) or where the log stops being replayable (incomplete).
  std::int64_t trial = 0;
  std::int32_t k = 0;
  std::string what;                        // "u", "z1", "x1 (estimator)", "buffers", …
  double logged = 0.0, replayed = 0.0;
  std::string message;                     // one or a few lines, for the user
  std::int64_t theta_swaps = 0;            // [controller.theta]: law models rebuilt from a logged θ̂
};

// Throws LogError for a log that cannot be replayed at all (no config, no buffers, …).
[[nodiscard]] VerifyResult verify(const LogIndex& ix, const VerifyOptions& o);

}  // namespace pmilc::replay
