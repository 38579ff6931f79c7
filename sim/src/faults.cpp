#include "pmilc/sim/faults.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pmilc::sim {

std::string_view to_string(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::sensor_stuck: return "sensor_stuck";
    case FaultKind::dropout: return "dropout";
    case FaultKind::sensor_nan: return "sensor_nan";
    case FaultKind::spike: return "spike";
    case FaultKind::valve_stuck: return "valve_stuck";
    case FaultKind::added_delay: return "added_delay";
  }
  return "unknown";
}

FaultKind parse_fault_kind(std::string_view s) {
  for (FaultKind k : {FaultKind::sensor_stuck, FaultKind::dropout, FaultKind::sensor_nan, FaultKind::spike,
                      FaultKind::valve_stuck, FaultKind::added_delay})
    if (s == to_string(k)) return k;
  throw std::invalid_argument("fault kind must be one of sensor_stuck, dropout, sensor_nan, spike, valve_stuck, "
                              "added_delay; got \"" + std::string(s) + "\"");
}

void validate_faults(std::span<const FaultEvent> events) {
  for (std::size_t i = 0; i < events.size(); ++i) {
    const FaultEvent& e = events[i];
    const std::string where = "fault #" + std::to_string(i) + " (" + std::string(to_string(e.kind)) + "): ";
    if (e.end_tick <= e.start_tick) throw std::invalid_argument(where + "end_tick must be > start_tick");
    if (!std::isfinite(e.magnitude)) throw std::invalid_argument(where + "magnitude must be finite");
    if (e.kind == FaultKind::added_delay &&
        (e.magnitude < 0.0 || e.magnitude != std::floor(e.magnitude) || e.magnitude > kMaxAddedDelayTicks))
      throw std::invalid_argument(where + "magnitude is a delay in ticks: a whole number 0 … " +
                                  std::to_string(kMaxAddedDelayTicks));
  }
}

std::uint32_t max_added_delay_ticks(std::span<const FaultEvent> events) noexcept {
  std::uint32_t m = 0;
  for (const FaultEvent& e : events)
    if (e.kind == FaultKind::added_delay) m = std::max(m, static_cast<std::uint32_t>(e.magnitude));
  return m;
}

ActiveFaults active_faults(std::span<const FaultEvent> events, std::uint64_t tick) noexcept {
  ActiveFaults a;
  for (const FaultEvent& e : events) {
    if (tick < e.start_tick || tick >= e.end_tick) continue;
    switch (e.kind) {
      case FaultKind::sensor_stuck: a.sensor_stuck = true; break;
      case FaultKind::dropout: a.dropout = true; break;
      case FaultKind::sensor_nan: a.sensor_nan = true; break;
      case FaultKind::spike: a.spike_m += e.magnitude; break;
      case FaultKind::valve_stuck: a.valve_stuck = true; break;
      case FaultKind::added_delay:
        a.added_delay_ticks = std::max(a.added_delay_ticks, static_cast<std::uint32_t>(e.magnitude));
        break;
    }
  }
  return a;
}

}  // namespace pmilc::sim
