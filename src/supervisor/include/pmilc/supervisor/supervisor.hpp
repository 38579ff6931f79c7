// Safety supervisor between the control law and the valve (DESIGN "Safety"; issue 4).
// The barrier guarantee (14)/(15) is a continuous-time proof; a 1 kHz loop with noise,
// lag and saturation can still break it, so every tick is checked here. A trip drives
// the valve to the safe pressure and latches until reset(). Pure and allocation-free
// per tick: all storage (the history ring) is sized in the constructor.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "pmilc/core/controller.hpp"
#include "pmilc/hal/backend.hpp"
#include "pmilc/runtime/tick_record.hpp"

namespace pmilc::supervisor {

// Stable codes (published in LCM; append only).
enum class TripReason : std::int16_t {
  none = 0,
  position_limit = 1,       // |x1| ≥ ks1 − margin1
  velocity_limit = 2,       // |x2| ≥ ks2 − margin2
  barrier_breach = 3,       // |z1| ≥ kb1 or |z2| ≥ kb2 (policy trip)
  sensor_non_finite = 4,    // NaN/inf position or state
  sensor_out_of_range = 5,  // position outside [position_min, position_max] or backend out-of-range flag
  sensor_stale = 6,         // no new sample for longer than stale_after, or sample too old
  sensor_fault = 7,         // backend status: heartbeat lost, node fault, valve rejected
  command_out_of_range = 8, // P outside [valve_min, valve_max] (policy trip)
  command_non_finite = 9,   // the law produced NaN/inf
  overrun_run = 10,         // consecutive overruns ≥ overrun_run_limit
  external = 11,            // trip() called by the daemon (e.g. operator stop)
  sensor_stuck = 12,        // new samples, bit-identical position for > stuck_after while command or reference moves
  tracking_error = 13,      // |x1 − x_r1| > tracking_error_max for longer than tracking_window (e.g. stuck valve)
  valve_not_following = 14, // measured pressure ≠ last command by > valve_follow_error for longer than valve_follow_window
  // The I/O node's own word (hw backend status bits; issue 19 item 2):
  valve_disabled = 15,      // the node reports VALVE_ENABLED = 0 while commanded (it holds its safe setpoint)
  setpoint_not_applied = 16,// SETPOINT_SEQ_ECHO lags the setpoints sent, or echoes one never sent
  node_not_running = 17,    // NODE_STATE INIT, or not ACTIVE while commanded
  sequence_implausible = 18,// a SENSOR SEQ stride the node's rate cannot produce
  node_restart = 19,        // the node rebooted (its SEQ restarted)
};
[[nodiscard]] std::string_view to_string(TripReason r) noexcept;

enum class BreachPolicy { trip, count };
enum class RangePolicy { clamp, trip };

struct SupervisorConfig {
  double ks1_m = 0.05;             // (9) position constraint [m]
  double ks2_mps = 0.18;           // (9) velocity constraint [m/s]
  double margin1_m = 0.002;        // trip this close to ks1 [m]
  double margin2_mps = 0.01;       // trip this close to ks2 [m/s]
  BreachPolicy barrier_policy = BreachPolicy::count;
  double position_min_m = -0.1;    // plausible sensor range [m]
  double position_max_m = 0.1;
  std::int64_t stale_after_ns = 5'000'000;  // 5 ms without a new sample
  double valve_min_Pa = 0.0;       // valve range (VPPM 0–6 bar)
  double valve_max_Pa = 6.0e5;
  RangePolicy command_policy = RangePolicy::clamp;
  std::uint32_t overrun_run_limit = 5;
  // Stuck sensor: the raw position is bit-identical over ≥ 2 new samples for longer than
  // stuck_after_ns while, over that time, the command P (or, if enabled, the reference
  // x_r1) has moved by more than the given span (a real sensor flickers by noise/quantisation; a still
  // muscle under a constant command must not trip). A span of 0 disables that criterion.
  std::int64_t stuck_after_ns = 50'000'000;       // 50 ms
  double stuck_command_span_Pa = 2.0e4;           // 0.2 bar ≈ 2 mm of static stroke at K̄/g_min
  // Off by default: a law without feedback in the trial (PD-ILC's first trial) holds the
  // muscle still under a constant command while the reference moves (measured: a false
  // trip at k = 52 of trial 1 with 1 mm).
  double stuck_reference_span_m = 0.0;
  // Tracking error (stuck valve, lost air): |x1 − x_r1| > tracking_error_max_m for longer
  // than tracking_window_ns. 0 disables.
  double tracking_error_max_m = 0.02;             // 2·kb1 of Section V.B
  std::int64_t tracking_window_ns = 50'000'000;   // 50 ms
  // Valve not following (stuck valve, air supply lost), only where the sample carries a
  // pressure (has_pressure): |P_measured − P_commanded one tick earlier| > valve_follow_error_Pa
  // for longer than valve_follow_window_ns. 0 disables. Valve lag τ costs ≈ τ·|dP/dt|.
  double valve_follow_error_Pa = 1.0e5;           // 1 bar
  std::int64_t valve_follow_window_ns = 50'000'000;  // 50 ms
  double safe_pressure_Pa = 1.8e5;  // P0: holds the load at its equilibrium x0 (2)
  std::size_t history_capacity = 512;
};

struct SupervisorInput {
  std::int64_t now_ns = 0;                // this tick [ns]
  hal::SensorSample sample;               // as read from the backend
  core::MeasuredState x;                  // estimated state the law used
  core::TickOutput law;                   // what the law asked for
  double p0_Pa = 1.8e5;                   // nominal pressure: P = P0 + u
  core::RefSample ref;                    // reference of this tick (tracking and stuck checks)
  std::uint32_t consecutive_overruns = 0; // from the periodic clock
};

enum class SupervisorState : std::int8_t { ok = 0, tripped = 1 };

struct SupervisorOutput {
  hal::ValveCommand cmd;            // what to write this tick
  SupervisorState state = SupervisorState::ok;
  TripReason reason = TripReason::none;  // latched reason while tripped
  bool newly_tripped = false;       // this tick tripped: call backend.enter_safe_state(), publish the event
  bool clamped = false;             // command was clamped this tick
};

class Supervisor {
 public:
  explicit Supervisor(const SupervisorConfig& cfg);  // throws std::invalid_argument with one line

  // The sample alone (non-finite, out of range, backend fault bits), before anything uses it: latches
  // the trip and returns true if this call tripped. step() checks the same first (then the state, the
  // barrier and the command), so a caller of step() alone gets the same trip at the same tick.
  bool check_sample(const hal::SensorSample& s) noexcept;
  [[nodiscard]] SupervisorOutput step(const SupervisorInput& in) noexcept;
  // Latch a trip from outside (operator, daemon fault).
  void trip(TripReason r) noexcept;
  // Clears the latch; the stale-sample timer restarts from the next sample.
  void reset() noexcept;
  // Why a reset now would not hold (none: the trip's cause has cleared; issue 19 item 1): a bad or
  // stale sample (age > stale_after: a dead link), the state at the constraints (9) with margin, or
  // the tracking error over its bound. On the last tick's sample, estimate and reference.
  [[nodiscard]] TripReason reset_blocker(const hal::SensorSample& s, const core::MeasuredState& x,
                                         const core::RefSample& ref) const noexcept;

  [[nodiscard]] bool tripped() const noexcept { return state_ == SupervisorState::tripped; }
  [[nodiscard]] TripReason reason() const noexcept { return reason_; }
  [[nodiscard]] std::uint64_t clamp_count() const noexcept { return clamps_; }
  [[nodiscard]] std::uint64_t breach_count() const noexcept { return breaches_; }
  [[nodiscard]] std::uint64_t trip_count() const noexcept { return trips_; }
  [[nodiscard]] const SupervisorConfig& config() const noexcept { return cfg_; }

  // History: the last history_capacity tick records. Recording stops while tripped,
  // so the ring holds the ticks up to and including the trip until reset().
  void record(const runtime::TickRecord& r) noexcept;
  [[nodiscard]] std::size_t history_size() const noexcept { return size_; }
  // i = 0 is the oldest kept record.
  [[nodiscard]] const runtime::TickRecord& history(std::size_t i) const noexcept;

 private:
  SupervisorOutput latch(TripReason r) noexcept;
  [[nodiscard]] TripReason sample_problem(const hal::SensorSample& s) const noexcept;
  [[nodiscard]] bool stuck(const SupervisorInput& in, double p_Pa) noexcept;
  [[nodiscard]] bool tracking_lost(const SupervisorInput& in) noexcept;
  [[nodiscard]] bool valve_lost(const SupervisorInput& in) noexcept;
  SupervisorConfig cfg_;
  SupervisorState state_ = SupervisorState::ok;
  TripReason reason_ = TripReason::none;
  bool frozen_ = false;  // history frozen after the tripping tick was recorded
  bool have_sample_ = false;
  std::uint64_t last_seq_ = 0;
  std::int64_t last_new_ns_ = 0;
  // Stuck sensor: since the raw position last changed (between new samples).
  std::uint64_t stuck_bits_ = 0;
  std::uint32_t stuck_samples_ = 0;  // new samples equal to stuck_bits_ (0: none yet)
  std::int64_t stuck_since_ns_ = 0;
  double p_lo_ = 0, p_hi_ = 0, r_lo_ = 0, r_hi_ = 0;  // command [Pa] and reference [m] spans since then
  bool tracking_out_ = false;        // |z1| above the bound since tracking_out_since_ns_
  std::int64_t tracking_out_since_ns_ = 0;
  bool have_cmd_ = false;            // last_cmd_Pa_ holds the previous tick's command
  double last_cmd_Pa_ = 0.0;
  bool valve_out_ = false;           // pressure off the command since valve_out_since_ns_
  std::int64_t valve_out_since_ns_ = 0;
  std::uint64_t clamps_ = 0, breaches_ = 0, trips_ = 0;
  std::vector<runtime::TickRecord> ring_;
  std::size_t head_ = 0, size_ = 0;
};

}  // namespace pmilc::supervisor
