// Pass 1 over a pmilcd LCM log: what it holds, in bounded memory. Per-tick states are
// counted, not kept; buffers are remembered by file offset and loaded on demand.
// Reads with LCM's own reader (lcm::LogFile), keeps only channels <prefix>{STATE,TRIAL,
// EVENT,BUFFERS,CONFIG} (LCM_SELF_TEST and anything else is counted and skipped).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc_lcm/pmilc_buffers_t.hpp"
#include "pmilc_lcm/pmilc_config_t.hpp"
#include "pmilc_lcm/pmilc_event_t.hpp"
#include "pmilc_lcm/pmilc_state_t.hpp"
#include "pmilc_lcm/pmilc_trial_t.hpp"

namespace lcm { class LogFile; }

namespace pmilc::replay {

// A log that cannot be used at all: one line, for the main to print (exit 2).
class LogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TrialTicks {
  std::int64_t states = 0;        // STATE messages of this trial
  std::int32_t first_k = -1, last_k = -1;
  bool contiguous = true;          // k = first_k, first_k+1, … without a gap
  bool tripped = false;            // a tick with supervisor_state TRIPPED
};

struct EventInfo {
  std::int64_t log_us = 0;         // log timestamp [µs since epoch]
  pmilc_lcm::pmilc_event_t msg;    // with its history states (small: ≤ history_ticks)
};

struct LogIndex {
  std::string path;
  std::string prefix = "PMILC_";
  std::optional<pmilc_lcm::pmilc_config_t> config;
  std::map<std::int64_t, std::int64_t> buffers_offset;  // trial → file offset of its BUFFERS event
  std::map<std::int64_t, TrialTicks> ticks;             // trial → its STATE messages
  std::map<std::int64_t, pmilc_lcm::pmilc_trial_t> trials;  // trial → summary
  std::vector<EventInfo> events;
  std::int64_t states = 0;
  std::int64_t other_channels = 0;     // LCM_SELF_TEST, other programs' channels
  std::int64_t decode_errors = 0;      // our channels, undecodable (another format version?)
  std::string first_decode_error;      // channel + reason of the first one
  std::int64_t undecoded_states = 0;   // of those, on <prefix>STATE
  std::string first_undecoded_state;   // why the first one does not decode (its fingerprint)
  std::int64_t truncated_bytes = 0;    // a partial last event (logger killed mid-write)
  std::int64_t first_log_us = 0, last_log_us = 0;
};

// Scans the whole log. Throws LogError if it cannot be opened, holds no event of ours, or holds
// STATE messages of another pmilc_state_t version only (a log of an older pmilcd).
[[nodiscard]] LogIndex scan_log(const std::string& path, const std::string& prefix = "PMILC_");

// The buffers logged for `trial` (nullopt if none). Throws LogError on a read failure.
[[nodiscard]] std::optional<pmilc_lcm::pmilc_buffers_t> load_buffers(const LogIndex& ix, std::int64_t trial);

// Streams the STATE messages in log order; f returns false to stop early.
// Returns the number of messages handed to f.
template <typename F>
std::int64_t for_each_state(const LogIndex& ix, F&& f);

// Implementation detail of for_each_state (non-template part).
class StateStream {
 public:
  explicit StateStream(const LogIndex& ix);
  ~StateStream();
  StateStream(const StateStream&) = delete;
  StateStream& operator=(const StateStream&) = delete;
  // Next STATE message (skips everything else); false at the end of the log.
  bool next(pmilc_lcm::pmilc_state_t& out);

 private:
  lcm::LogFile* log_;
  std::string channel_;
};

template <typename F>
std::int64_t for_each_state(const LogIndex& ix, F&& f) {
  StateStream s(ix);
  pmilc_lcm::pmilc_state_t m;
  std::int64_t n = 0;
  while (s.next(m)) {
    ++n;
    if (!f(m)) break;
  }
  return n;
}

// Trials that can be replayed from their own logged buffers, e.g. "3-7, 9" ("none").
[[nodiscard]] std::string replayable_trials(const LogIndex& ix);
// The first trial with logged buffers whose ticks are logged from k = 0; 0 if there is none.
[[nodiscard]] std::int64_t first_replayable_trial(const LogIndex& ix);

}  // namespace pmilc::replay
