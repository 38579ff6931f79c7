#include "pmilc/hw/calibration.hpp"

#include <algorithm>
#include <cmath>

#include "pmilc/hw/io_codec.hpp"

namespace pmilc::hw {

std::string validate(const Calibration& c) {
  auto fin = [](double v) { return std::isfinite(v); };
  if (!fin(c.valve.Pa_at_0V) || !fin(c.valve.Pa_at_10V) || c.valve.Pa_at_0V == c.valve.Pa_at_10V)
    return "valve calibration: Pa_at_0V and Pa_at_10V must be finite and differ";
  if (!fin(c.position.zero_counts) || !fin(c.position.m_per_count) || !(c.position.m_per_count > 0.0))
    return "position calibration: zero_counts must be finite and m_per_count > 0 m/count";
  if (c.position.direction != 1 && c.position.direction != -1) return "position calibration: direction must be +1 or -1";
  if (c.position.adc_min >= c.position.adc_max) return "position calibration: adc_min must be < adc_max";
  if (!fin(c.pressure.zero_counts) || !fin(c.pressure.Pa_per_count) || !(c.pressure.Pa_per_count > 0.0))
    return "pressure calibration: zero_counts must be finite and Pa_per_count > 0 Pa/count";
  return {};
}

std::uint16_t pressure_to_setpoint_mV(const ValveCalibration& c, double pressure_Pa) noexcept {
  if (!std::isfinite(pressure_Pa)) return 0;
  const double mV = (pressure_Pa - c.Pa_at_0V) / (c.Pa_at_10V - c.Pa_at_0V) * 10000.0;  // 10 V = 10000 mV
  return static_cast<std::uint16_t>(std::lround(std::clamp(mV, 0.0, static_cast<double>(kSetpointMaxRaw))));
}

double setpoint_mV_to_pressure(const ValveCalibration& c, std::uint16_t mV) noexcept {
  return c.Pa_at_0V + (c.Pa_at_10V - c.Pa_at_0V) * (static_cast<double>(mV) / 10000.0);
}

double counts_to_position_m(const PositionCalibration& c, std::uint16_t counts) noexcept {
  return c.direction * (static_cast<double>(counts) - c.zero_counts) * c.m_per_count;
}

bool position_in_range(const PositionCalibration& c, std::uint16_t counts) noexcept {
  return counts >= c.adc_min && counts <= c.adc_max;
}

double counts_to_pressure_Pa(const PressureCalibration& c, std::uint16_t counts) noexcept {
  return (static_cast<double>(counts) - c.zero_counts) * c.Pa_per_count;
}

}  // namespace pmilc::hw
