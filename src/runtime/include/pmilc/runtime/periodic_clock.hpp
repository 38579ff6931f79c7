// Periodic wake-ups on absolute CLOCK_MONOTONIC deadlines (clock_nanosleep with
// TIMER_ABSTIME: no drift from sleep-time arithmetic), with per-tick wake-up
// lateness, compute time and overrun accounting.
#pragma once

#include <cstdint>

namespace pmilc::runtime {

[[nodiscard]] std::int64_t monotonic_now_ns() noexcept;

// Timing of one tick, all CLOCK_MONOTONIC [ns].
struct TickTiming {
  std::int64_t deadline_ns = 0;  // when this tick was due
  std::int64_t wake_ns = 0;      // when the thread actually woke
  std::int64_t end_ns = 0;       // when the tick's work finished (set by finish())
  std::int64_t lateness_ns = 0;  // wake − deadline (≥ 0 normally)
  std::int64_t compute_ns = 0;   // end − wake
  bool overrun = false;          // the work ended after the next deadline
};

// Pure overrun bookkeeping, separate from the sleeping so it can be tested exactly.
class OverrunCounter {
 public:
  // A tick overruns when it ends after the next tick's deadline.
  void account(TickTiming& t, std::int64_t period_ns) noexcept;
  [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_; }
  [[nodiscard]] std::uint32_t consecutive() const noexcept { return consecutive_; }
  [[nodiscard]] std::uint32_t longest_run() const noexcept { return longest_; }
  void reset() noexcept { *this = OverrunCounter{}; }

 private:
  std::uint64_t overruns_ = 0;
  std::uint32_t consecutive_ = 0;
  std::uint32_t longest_ = 0;
};

class PeriodicClock {
 public:
  explicit PeriodicClock(std::int64_t period_ns);  // throws std::invalid_argument if ≤ 0

  // First deadline = start_ns + period.
  void start(std::int64_t start_ns) noexcept;
  void start() noexcept { start(monotonic_now_ns()); }
  // Sleeps until the current deadline (returns at once if it has passed).
  TickTiming wait() noexcept;
  // Closes the tick: compute time, overrun; advances the deadline. After an
  // overrun the deadlines that already passed are skipped (counted in missed()),
  // so the loop does not fire a burst of back-to-back ticks to catch up.
  void finish(TickTiming& t) noexcept;

  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_; }
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return deadline_; }
  [[nodiscard]] const OverrunCounter& overruns() const noexcept { return counter_; }
  [[nodiscard]] std::uint64_t missed() const noexcept { return missed_; }

 private:
  std::int64_t period_;
  std::int64_t deadline_ = 0;
  OverrunCounter counter_;
  std::uint64_t missed_ = 0;
};

}  // namespace pmilc::runtime
