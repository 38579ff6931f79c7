#include "pmilc/sim/valve.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pmilc::sim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sim valve: " + what);
}
}  // namespace

Valve::Valve(const ValveSettings& s, double tick_s, double initial_pressure_Pa) : s_(s) {
  require(std::isfinite(tick_s) && tick_s > 0.0, "tick_s must be > 0 s");
  require(std::isfinite(s.min_pressure_Pa) && std::isfinite(s.max_pressure_Pa) && s.min_pressure_Pa >= 0.0 &&
              s.min_pressure_Pa < s.max_pressure_Pa,
          "needs 0 ≤ min_pressure_Pa < max_pressure_Pa, got [" + std::to_string(s.min_pressure_Pa) + ", " +
              std::to_string(s.max_pressure_Pa) + "]");
  require(std::isfinite(s.lag_time_constant_s) && s.lag_time_constant_s >= 0.0,
          "lag_time_constant_s must be ≥ 0 s (0 = off)");
  require(std::isfinite(s.rate_limit_Pa_per_s) && s.rate_limit_Pa_per_s >= 0.0,
          "rate_limit_Pa_per_s must be ≥ 0 Pa/s (0 = off)");
  require(s.dead_time_ticks >= 0 && s.dead_time_ticks <= 1000000, "dead_time_ticks must be 0 … 1e6");
  require(std::isfinite(initial_pressure_Pa), "initial pressure must be finite");
  if (s.lag_time_constant_s > 0.0) lag_alpha_ = 1.0 - std::exp(-tick_s / s.lag_time_constant_s);
  max_step_Pa_ = s.rate_limit_Pa_per_s * tick_s;
  const double p0 = std::clamp(initial_pressure_Pa, s.min_pressure_Pa, s.max_pressure_Pa);
  line_.assign(static_cast<std::size_t>(s.dead_time_ticks), p0);
  lagged_Pa_ = applied_Pa_ = clamped_Pa_ = p0;
}

double Valve::step(double command_Pa, bool stuck) noexcept {
  rejected_ = !std::isfinite(command_Pa);
  clamped_Pa_ = rejected_ ? s_.min_pressure_Pa : std::clamp(command_Pa, s_.min_pressure_Pa, s_.max_pressure_Pa);

  // Dead time: the ring holds the last n commands; the oldest comes out (exactly n ticks late).
  double delayed = clamped_Pa_;
  if (!line_.empty()) {
    delayed = line_[head_];
    line_[head_] = clamped_Pa_;
    head_ = (head_ + 1 == line_.size()) ? 0 : head_ + 1;
  }
  if (stuck) return applied_Pa_;

  // First-order lag τ·Ṗ = P_in − P, discretised exactly for a held input.
  lagged_Pa_ = (s_.lag_time_constant_s > 0.0) ? lagged_Pa_ + lag_alpha_ * (delayed - lagged_Pa_) : delayed;
  // Rate limit on the applied pressure.
  if (max_step_Pa_ > 0.0)
    applied_Pa_ += std::clamp(lagged_Pa_ - applied_Pa_, -max_step_Pa_, max_step_Pa_);
  else
    applied_Pa_ = lagged_Pa_;
  return applied_Pa_;
}

}  // namespace pmilc::sim
