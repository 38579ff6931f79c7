// pmilcd as a library call: configuration → backend, law, supervisor, telemetry,
// learning memory → RT loop + workers → clean stop. The main only parses the CLI.
//
// Exit codes: 0 clean stop (trial limit or SIGINT/SIGTERM: safe state, buffers
// persisted, summary line); 1 internal failure; 2 bad command line, config, secret file
// or state file, unusable or locked state directory (one line on stderr, nothing started,
// nothing on disk changed; also a reference the [model] cannot follow, before the first trial); 3 --realtime with policy enforce and something was refused;
// 4 the run ended but at least one state save failed (the file may hold an older trial);
// 5 the run ended but at least one trial ran tripped (safe pressure, not learned; issue 19 item 15).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "pmilc/daemon/control_loop.hpp"

namespace pmilc::daemon {

struct RunOptions {
  std::string config_path;
  std::optional<std::string> backend;   // "sim" | "hw"
  std::optional<std::int64_t> trials;   // 0 = until a signal
  std::optional<std::string> state_dir;
  std::optional<std::string> lcm_url;
  std::optional<std::string> link;      // hw link spec (hw::link_problem); selects the hw backend
  std::optional<std::string> can_log;   // hw: every frame sent/received → this candump .log
  bool fresh = false;
  bool carry_buffers = false;           // resume from buffers learned under other settings (same N, dt, kind)
  bool realtime = false;
  std::optional<int> cpu;
  std::optional<int> priority;
  bool quiet = false;
  bool identify = false;                // --identify: the identification experiment instead of the law (identify_mode.hpp)
  bool allow_infeasible = false;        // run a reference the [model] cannot follow (else exit 2 before the first trial)
  std::FILE* out = stdout;              // the live table and the summary line
  std::FILE* err = stderr;              // one-line diagnostics
  const std::atomic<bool>* stop = nullptr;  // set by the signal handler (or a test)
  TickProbe probe = nullptr;            // test hook, called by the RT thread every tick
  void* probe_ctx = nullptr;
};

[[nodiscard]] int run(const RunOptions& o);

}  // namespace pmilc::daemon
