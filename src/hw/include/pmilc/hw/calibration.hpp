// Calibration of the rig's analog I/O: the transports move raw values only; this is where
// volts, counts and SI meet (issue 5). Affine maps, configured once, evaluated per tick
// (noexcept, no allocation).
//   valve:    P [Pa gauge] ↔ U [V], VPPM-6L: 0–10 V ↔ 0–6 bar; on the wire in mV (0..10000)
//   position: x = direction · (counts − zero_counts) · m_per_count  [m], x = x_s − x0 (HAL)
//   pressure: P = (counts − zero_counts) · Pa_per_count  [Pa gauge]
#pragma once

#include <cstdint>
#include <string>

namespace pmilc::hw {

struct ValveCalibration {
  double Pa_at_0V = 0.0;      // pressure the valve delivers at 0 V [Pa]
  double Pa_at_10V = 6.0e5;   // … at 10 V [Pa] (VPPM-6L: 6 bar)
};

struct PositionCalibration {
  double zero_counts = 32768.0;               // counts at x = 0 (the load at rest under P0, (2))
  double m_per_count = 0.1 / 65536.0;         // 0.1 m over the 16-bit range [m/count]
  int direction = 1;                          // +1: counts rise with contraction, −1: they fall
  std::uint16_t adc_min = 0;                  // readings outside [adc_min, adc_max] are out of
  std::uint16_t adc_max = 65535;              //   range (broken wire, end of the pot's track)
};

struct PressureCalibration {
  bool fitted = false;                        // a pressure sensor is wired to the node
  double zero_counts = 0.0;                   // counts at 0 Pa gauge
  double Pa_per_count = 1.0e6 / 65535.0;      // 0–10 bar sensor over the 16-bit range [Pa/count]
};

struct Calibration {
  ValveCalibration valve{};
  PositionCalibration position{};
  PressureCalibration pressure{};
};

// Empty string when usable, else one line saying what is wrong (configure time).
[[nodiscard]] std::string validate(const Calibration& c);

// (pressure [Pa]) → SETPOINT_V raw [mV], rounded to the nearest mV and clamped to 0..10000.
// A non-finite pressure maps to 0 mV (what a VPPM does with no signal).
[[nodiscard]] std::uint16_t pressure_to_setpoint_mV(const ValveCalibration& c, double pressure_Pa) noexcept;
[[nodiscard]] double setpoint_mV_to_pressure(const ValveCalibration& c, std::uint16_t mV) noexcept;
[[nodiscard]] double counts_to_position_m(const PositionCalibration& c, std::uint16_t counts) noexcept;
[[nodiscard]] bool position_in_range(const PositionCalibration& c, std::uint16_t counts) noexcept;
[[nodiscard]] double counts_to_pressure_Pa(const PressureCalibration& c, std::uint16_t counts) noexcept;

}  // namespace pmilc::hw
