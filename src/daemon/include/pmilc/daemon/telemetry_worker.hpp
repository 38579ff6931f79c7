// Non-RT thread for everything slow the loop produces or consumes: per-trial summaries
// (PMILC_TRIAL + the live table row), trip events (PMILC_EVENT, with the history the RT
// thread copied), info events, and operator commands (PMILC_COMMAND, when enabled: authenticated
// by CommandVerifier, anything else ignored and counted; one summary event per second at most;
// RESET_TRIP outcomes in the RT thread: each applied reset logged, refusals summarised per second).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pmilc/daemon/command_auth.hpp"
#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/persistence_worker.hpp"

namespace lcm { class ReceiveBuffer; }
namespace pmilc::telemetry { class Publisher; }

namespace pmilc::daemon {

struct TelemetryWorkerOptions {
  bool table = true;              // live table on `out`
  std::FILE* out = stdout;
  bool commands_enabled = false;
  std::string token;              // the HMAC secret; required when commands are enabled
  std::int64_t max_age_us = 5'000'000;
  std::filesystem::path nonce_file;  // the last accepted nonce (state dir); empty: not kept
  std::string channel_prefix = "PMILC_";
};

class TelemetryWorker {
 public:
  TelemetryWorker(ControlLoop& loop, telemetry::Publisher* pub, PersistenceWorker& persist, TelemetryWorkerOptions o);
  ~TelemetryWorker();

  void start();
  void stop_and_flush();  // after the loop was joined: drains what is left
  // Any non-RT thread: an informational event (reason ≥ 100, pmilc_event_t::REASON_*).
  void info_event(std::int16_t reason, std::int8_t severity, const std::string& text);

  [[nodiscard]] std::uint64_t commands_accepted() const noexcept { return accepted_.load(); }
  [[nodiscard]] std::uint64_t commands_rejected() const noexcept { return rejected_.load(); }
  [[nodiscard]] std::uint64_t trials_reported() const noexcept { return trials_.load(); }
  [[nodiscard]] std::vector<TrialStats> history() const;

  // Table layout (also used by tests that parse it).
  static void print_header(std::FILE* out, bool theta = false);  // theta: the θ̂ columns ([controller.theta] on)
  static void print_row(std::FILE* out, const TrialStats& s);

 private:
  void run();
  void drain();
  void on_command(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  // Rejected commands since the last summary → one REASON_COMMAND_REJECTED event, ≤ 1 per second
  // (now: regardless of the second, at stop). Telemetry thread only.
  void report_rejections(bool now);
  // RESET_TRIP outcomes since the last call: an event and a stderr line per applied reset, one
  // summary of the refused ones per second at most (now: at stop). Telemetry thread only.
  void report_resets(bool now);

  ControlLoop& loop_;
  telemetry::Publisher* pub_;
  PersistenceWorker& persist_;
  TelemetryWorkerOptions o_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> accepted_{0}, rejected_{0}, trials_{0};
  mutable std::mutex history_mutex_;
  std::vector<TrialStats> history_;
  bool header_printed_ = false;
  std::uint64_t rejections_reported_ = 0;
  std::int64_t last_rejection_event_ns_ = 0;
  std::unique_ptr<CommandVerifier> verifier_;  // when commands are enabled
  std::uint64_t rejected_by_[9] = {};          // per CommandVerdict, since the last summary
  ControlLoop::ResetCounts resets_reported_;
  std::int64_t last_reset_event_ns_ = 0;
  std::thread thread_;
};

}  // namespace pmilc::daemon
