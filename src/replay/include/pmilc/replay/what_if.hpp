// What-if replay: another law or other gains (a config file) in closed loop against
// the sim plant, starting from the logged state at the first replayed trial and from
// the logged buffers (when their layout fits the new law), measured like the study
// runner; printed beside the logged run's own per-trial summaries.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "pmilc/replay/log_index.hpp"
#include "pmilc/study/runner.hpp"

namespace pmilc::replay {

struct WhatIfOptions {
  std::string config_path;       // the what-if config (study or daemon TOML)
  std::int64_t from_trial = 0;   // 0: the first trial with buffers (else the first in the log)
  std::int64_t to_trial = 0;     // 0: the last trial in the log
  std::string csv_dir;           // "" = none; else whatif-trial<i>.csv per tick
};

struct WhatIfResult {
  std::int64_t first_trial = 0;
  std::vector<study::TrialMetrics> logged;   // from <prefix>TRIAL (metrics on the state the law saw)
  std::vector<study::TrialMetrics> what_if;  // on the sim's true state (study runner's metrics)
  std::vector<std::string> notes;            // what was assumed (memory from zero, other reference, …)
  std::string law;                           // the what-if law's kind
  std::int64_t ticks = 0;
  double seconds = 0.0;
};

// Throws LogError / config::ConfigError (one line).
[[nodiscard]] WhatIfResult what_if(const LogIndex& ix, const WhatIfOptions& o);

// Both tables (study::print_table) and a side-by-side summary of max|z1| and max|u|.
void print_what_if(std::ostream& os, const WhatIfResult& r);

}  // namespace pmilc::replay
