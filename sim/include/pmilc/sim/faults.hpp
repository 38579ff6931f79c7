// Faults injected on a schedule of tick ranges, configured once before the run.
// Tick k is the k-th call of SimBackend::write() (0-based); an event is active for
// start_tick ≤ k < end_tick. Sensor faults act on the sample the reader sees after
// tick k (after the sensor delay); valve faults on the pressure applied during tick k.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pmilc::sim {

enum class FaultKind {
  sensor_stuck,   // position frozen at the last value reported before the fault; samples still "new"
  dropout,        // no new sample: sequence does not advance, status kSensorStale
  sensor_nan,     // position reported as NaN (passes through: the supervisor must catch it)
  spike,          // magnitude [m] added to the reported position
  valve_stuck,    // applied pressure frozen at its value when the fault began
  added_delay,    // magnitude = extra sensor delay [ticks], a whole number ≥ 0
};

[[nodiscard]] std::string_view to_string(FaultKind k) noexcept;
// "sensor_stuck" | "dropout" | "sensor_nan" | "spike" | "valve_stuck" | "added_delay"; throws std::invalid_argument.
[[nodiscard]] FaultKind parse_fault_kind(std::string_view s);

struct FaultEvent {
  FaultKind kind = FaultKind::dropout;
  std::uint64_t start_tick = 0;  // first affected tick
  std::uint64_t end_tick = 0;    // first tick no longer affected (exclusive)
  double magnitude = 0.0;        // spike [m]; added_delay [ticks]; unused otherwise
};

// The combined effect of every event active at one tick.
struct ActiveFaults {
  bool sensor_stuck = false;
  bool dropout = false;
  bool sensor_nan = false;
  double spike_m = 0.0;           // sum of active spikes
  bool valve_stuck = false;
  std::uint32_t added_delay_ticks = 0;  // largest active added delay
};

inline constexpr std::uint32_t kMaxAddedDelayTicks = 100000;

// Throws std::invalid_argument with one line naming the bad event (configure time).
void validate_faults(std::span<const FaultEvent> events);
// Largest added delay any event can request [ticks] (sizes the sensor ring).
[[nodiscard]] std::uint32_t max_added_delay_ticks(std::span<const FaultEvent> events) noexcept;
// Scans the (small) schedule; no allocation.
[[nodiscard]] ActiveFaults active_faults(std::span<const FaultEvent> events, std::uint64_t tick) noexcept;

}  // namespace pmilc::sim
