// Proportional pressure valve (Festo VPPM-6L: 0–6 bar). Per tick, in this order:
//   clamp to [min, max] → dead time (ticks) → first-order lag (τ) → rate limit.
// Each stage but the clamp is off when its setting is 0. Discrete-time per tick: the
// plant sees the applied pressure as a zero-order hold over the tick.
#pragma once

#include <cstdint>
#include <vector>

namespace pmilc::sim {

struct ValveSettings {
  double min_pressure_Pa = 0.0;
  double max_pressure_Pa = 6.0e5;   // VPPM-6L range
  double lag_time_constant_s = 0.0; // τ of the first-order lag; 0 = no lag
  double rate_limit_Pa_per_s = 0.0; // |dP/dt| bound of the applied pressure; 0 = unlimited
  int dead_time_ticks = 0;          // transport delay of the command [ticks]; 0 = none
};

class Valve {
 public:
  // Throws std::invalid_argument with one line on bad settings. initial_pressure_Pa is
  // the pressure in the muscle (and in the dead-time line) at start.
  Valve(const ValveSettings& s, double tick_s, double initial_pressure_Pa);

  // One tick: returns the applied pressure [Pa]. A non-finite command is rejected
  // (treated as min_pressure, what 0 V gives on a VPPM) and step() returns it flagged via
  // last_command_rejected(). stuck: the output keeps its previous value (fault injection);
  // the dead-time line still advances.
  double step(double command_Pa, bool stuck = false) noexcept;

  [[nodiscard]] double applied_Pa() const noexcept { return applied_Pa_; }
  [[nodiscard]] double last_clamped_command_Pa() const noexcept { return clamped_Pa_; }
  [[nodiscard]] bool last_command_rejected() const noexcept { return rejected_; }
  [[nodiscard]] const ValveSettings& settings() const noexcept { return s_; }

 private:
  ValveSettings s_;
  double lag_alpha_ = 1.0;      // 1 − exp(−dt/τ): exact discretisation of the lag
  double max_step_Pa_ = 0.0;    // rate limit · dt; 0 = unlimited
  std::vector<double> line_;    // dead-time ring, dead_time_ticks entries, preallocated
  std::size_t head_ = 0;
  double lagged_Pa_;
  double applied_Pa_;
  double clamped_Pa_;
  bool rejected_ = false;
};

}  // namespace pmilc::sim
