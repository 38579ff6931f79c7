// Non-RT thread for everything slow the loop produces or consumes: per-trial summaries
// (PMILC_TRIAL + the live table row), trip events (PMILC_EVENT, with the history the RT
// thread copied), info events, and operator commands (PMILC_COMMAND, when enabled:
// token-checked, anything else ignored and counted; one summary event per second at most).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/persistence_worker.hpp"

namespace lcm { class ReceiveBuffer; }
namespace pmilc::telemetry { class Publisher; }

namespace pmilc::daemon {

struct TelemetryWorkerOptions {
  bool table = true;              // live table on `out`
  std::FILE* out = stdout;
  bool commands_enabled = false;
  std::string token;              // required when commands are enabled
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
  static void print_header(std::FILE* out);
  static void print_row(std::FILE* out, const TrialStats& s);

 private:
  void run();
  void drain();
  void on_command(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  // Rejected commands since the last summary → one REASON_COMMAND_REJECTED event, ≤ 1 per second
  // (now: regardless of the second, at stop). Telemetry thread only.
  void report_rejections(bool now);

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
  std::thread thread_;
};

}  // namespace pmilc::daemon
