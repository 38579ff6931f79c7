// The real-time control loop: one thread at the configured period,
//   read → TickPipeline (sanity → estimate → law → supervisor → command → record) → write → publish,
// trials back to back (Assumption 3: k wraps at N, no reset between trials).
// After start-up the thread allocates nothing, takes no lock and makes no syscall
// but the backend's I/O and the clock: everything it hands out goes through
// preallocated SPSC rings (ticks, trial summaries, trip events) or atomics
// (the trial-boundary snapshot hand-over to the persistence thread).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pmilc/core/controller.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/reference.hpp"
#include "pmilc/daemon/trial_stats.hpp"
#include "pmilc/hal/backend.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/pipeline/trial_metrics.hpp"
#include "pmilc/runtime/latency_histogram.hpp"
#include "pmilc/runtime/periodic_clock.hpp"
#include "pmilc/runtime/realtime.hpp"
#include "pmilc/runtime/spsc_ring.hpp"
#include "pmilc/runtime/tick_record.hpp"
#include "pmilc/supervisor/supervisor.hpp"

namespace pmilc::telemetry { class Publisher; }

namespace pmilc::daemon {

// Operator commands the RT thread executes (codes of pmilc_command_t).
enum class LoopCommand : std::int8_t { reset_trip = 1, pause_learning = 2, resume_learning = 3 };

// A trip event: header plus a copy of the supervisor's history, made in the RT thread
// into this preallocated slot (so no other thread ever reads the supervisor).
struct EventSlot {
  std::int64_t utime_us = 0;
  std::int64_t trial = 0;
  std::int32_t k = 0;
  std::int16_t reason = 0;
  std::size_t size = 0;                    // valid records in states
  std::vector<runtime::TickRecord> states; // sized at construction (history capacity)
};

// Called by the RT thread once per tick (after the tick's work) when set: test hook,
// must itself be RT-safe. tick counts from 0 at the first tick of this run.
using TickProbe = void (*)(std::uint64_t tick, void* ctx) noexcept;

struct LoopSetup {
  hal::Backend* backend = nullptr;             // configured and active
  core::Controller* law = nullptr;
  core::VelocityEstimator* estimator = nullptr;  // required ("plant-state": the factory's TruthEstimator)
  supervisor::Supervisor* supervisor = nullptr;
  telemetry::Publisher* publisher = nullptr;     // nullptr: no per-tick telemetry
  core::ReferenceTrajectory reference;
  double p0_Pa = 1.8e5;                          // u = P − P0 (3)
  std::int64_t period_ns = 1'000'000;
  std::int64_t first_trial = 1;                  // trial index of the first trial of this run
  std::int64_t learned_trial = 0;                // trial whose buffers are in memory().previous (0: none)
  std::int64_t max_trials = 0;                   // stop after this many trials of this run (0: never)
  // The estimator's periods per tick: true counts the period-grid slots a late wake-up skipped (the
  // rig's plant moved on meanwhile); false, 1 per tick (the sim's plant steps once per tick).
  bool count_skipped_periods = true;
  // Per-trial metrics (pipeline::TrialAccumulator): constraints (9), barriers (14), κ1, CEF gains, valve range.
  pipeline::MetricGains metrics;
  runtime::RealtimeRequest realtime;             // applied in the RT thread before the first tick
  bool realtime_requested = false;
  std::size_t event_slots = 4;
  // RESET_TRIP is applied only when the trip's cause has cleared (Supervisor::reset_blocker) and at
  // most once per this interval (issue 19 item 1: a reset storm cannot make a trip storm).
  std::int64_t reset_min_interval_ns = 2'000'000'000;
  TickProbe probe = nullptr;
  void* probe_ctx = nullptr;
  // Called at every trial boundary in the RT thread (TickPipeline::end_trial): O(1), noexcept, no
  // allocation — the place for trial-domain work (robust θ̂ update, identification). nullptr: none.
  pipeline::TrialObserver* trial_observer = nullptr;
};

// The learned buffers of one trial boundary, handed to the persistence thread.
// Race-free hand-over (no seqlock): early in the next trial the RT thread copies the
// previous-trial buffers (read-only during that trial) into `data` a few hundred values
// per tick, then publishes the snapshot with a release store; the worker reads it after
// an acquire load and hands it back with a release store. While the worker holds it, a
// boundary's snapshot is skipped (and counted); the next one, or the final read after
// join(), carries the newer buffers.
struct BoundarySnapshot {
  std::uint64_t seq = 0;            // trial boundaries passed in this run when this was taken
  const double* data = nullptr;     // N×C column-major (memory().previous_trial() layout)
  std::size_t size = 0;             // N·C
  std::int64_t learned_trial = 0;   // whose buffers those are (0: none)
  std::int64_t next_trial = 0;      // the trial that reads them
};

class ControlLoop {
 public:
  explicit ControlLoop(LoopSetup setup);  // allocates everything the thread will use
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  // Spawns the RT thread, which applies the realtime request and reports before ticking.
  // Returns the report; if !report.ok the thread has already stopped (nothing was written).
  runtime::RealtimeReport start();
  void request_stop() noexcept { stop_.store(true, std::memory_order_relaxed); }
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }
  void join();

  // --- non-RT consumers (one thread each) --------------------------------------
  bool pop_trial(TrialStats& out) noexcept { return trials_.try_pop(out); }
  bool pop_event(EventSlot*& out) noexcept { return events_.try_pop(out); }
  void release_event(EventSlot* s) noexcept { (void)free_events_.try_push(s); }
  bool push_command(LoopCommand c) noexcept { return commands_.try_push(static_cast<std::int8_t>(c)); }
  // Snapshot hand-over: true and `out` filled if a snapshot is published; the caller
  // owns out.data until release_snapshot(). One consumer thread.
  bool acquire_snapshot(BoundarySnapshot& out) const noexcept;
  void release_snapshot() noexcept { snap_state_.store(kSnapFree, std::memory_order_release); }
  // The law's current buffers; only before start() or after join() (nothing runs then).
  [[nodiscard]] BoundarySnapshot quiescent_snapshot() const noexcept;
  // Next trial as of the last boundary (for event headers; approximate while running).
  [[nodiscard]] std::int64_t next_trial() const noexcept { return next_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t skipped_snapshots() const noexcept { return skipped_snaps_.load(std::memory_order_relaxed); }

  // --- after join() (or approximate while running) -----------------------------
  [[nodiscard]] std::uint64_t ticks() const noexcept { return ticks_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t trip_count() const noexcept { return trips_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t dropped_events() const noexcept { return dropped_events_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t dropped_trials() const noexcept { return dropped_trials_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::int64_t trials_done() const noexcept { return trials_done_.load(std::memory_order_relaxed); }
  // Trials of this run in which the supervisor was tripped at some tick (not learned; exit 5).
  [[nodiscard]] std::int64_t tripped_trials() const noexcept { return tripped_trials_.load(std::memory_order_relaxed); }
  [[nodiscard]] bool learning_paused() const noexcept { return paused_.load(std::memory_order_relaxed); }
  // RESET_TRIP outcomes in the RT thread (the telemetry worker reports them; issue 19 item 1).
  struct ResetCounts {
    std::uint64_t applied = 0, cause_not_cleared = 0, too_soon = 0, not_tripped = 0;
    std::int16_t last_blocker = 0;  // supervisor::TripReason of the last cause_not_cleared
  };
  [[nodiscard]] ResetCounts reset_counts() const noexcept;
  // Whole-run lateness histogram: read only after join().
  [[nodiscard]] const runtime::LatencyHistogram& run_lateness() const noexcept { return run_lateness_; }
  [[nodiscard]] const LoopSetup& setup() const noexcept { return s_; }

 private:
  void thread_main() noexcept;
  void run_ticks() noexcept;
  void after_tick(const pipeline::TickResult& res, const runtime::TickTiming& t, std::int64_t prev_compute) noexcept;
  void trial_boundary(std::int64_t wake_ns) noexcept;
  void handle_commands(const hal::SensorSample& last) noexcept;
  void reset_trip(const hal::SensorSample& last) noexcept;
  void on_trip(const runtime::TickRecord& r) noexcept;
  void begin_snapshot(std::int64_t learned, std::int64_t next) noexcept;
  void copy_snapshot_chunk() noexcept;

  LoopSetup s_;
  std::size_t N_;
  runtime::PeriodicClock clock_;
  pipeline::TickPipeline pipe_;     // the tick (RT thread only)
  pipeline::TrialAccumulator acc_;  // this trial's metrics (RT thread only)
  // RT thread only: the current trial's bookkeeping.
  bool trial_tripped_ = false;      // the supervisor was tripped at some tick of this trial
  std::int64_t learned_trial_ = 0;  // whose buffers memory().previous holds
  std::uint64_t trial_overruns_ = 0;
  std::int64_t trial_compute_max_ = 0;
  runtime::LatencyHistogram trial_lateness_;
  runtime::LatencyHistogram run_lateness_;
  runtime::SpscRing<TrialStats> trials_;
  runtime::SpscRing<EventSlot*> events_;
  runtime::SpscRing<EventSlot*> free_events_;
  runtime::SpscRing<std::int8_t> commands_;
  std::vector<EventSlot> slots_;

  std::atomic<bool> stop_{false};
  std::atomic<bool> finished_{false};
  std::atomic<bool> paused_{false};
  // Snapshot hand-over (BoundarySnapshot). snap_ and its fields are written only by the
  // RT thread while snap_state_ is kSnapFree, read only by the worker while kSnapPublished.
  static constexpr int kSnapFree = 0, kSnapPublished = 1;
  std::atomic<int> snap_state_{kSnapFree};
  std::vector<double> snap_;
  BoundarySnapshot snap_meta_;
  std::size_t snap_pos_ = 0;        // RT: values copied so far (copying while < snap_.size())
  bool snap_copying_ = false;       // RT only
  std::size_t snap_chunk_ = 0;      // values per tick: the copy ends within the first N/4 ticks
  std::uint64_t boundaries_ = 0;    // RT only
  std::atomic<std::int64_t> learned_{0}, next_{0};
  std::atomic<std::uint64_t> seq_{0};
  std::atomic<std::uint64_t> skipped_snaps_{0};
  std::atomic<std::uint64_t> ticks_{0}, overruns_{0}, trips_{0}, dropped_events_{0}, dropped_trials_{0};
  std::atomic<std::int64_t> trials_done_{0}, tripped_trials_{0};
  std::atomic<std::uint64_t> resets_applied_{0}, resets_blocked_{0}, resets_too_soon_{0}, resets_not_tripped_{0};
  std::atomic<std::int16_t> last_blocker_{0};
  std::int64_t last_reset_ns_ = 0;  // RT only: when a reset was last applied (0: never)
  std::int64_t now_ns_ = 0;         // RT only: this tick's wake-up

  // RT-setup handshake (before the first tick; the only place the thread may block).
  std::atomic<int> rt_state_{0};  // 0 pending, 1 ok (ticking), 2 refused (stopped)
  runtime::RealtimeReport rt_report_;
  std::thread thread_;
};

}  // namespace pmilc::daemon
