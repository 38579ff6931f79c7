// Position sensor (MLO-POT potentiometer + ADC) and optional pressure sensor.
// Per tick: true value + Gaussian noise → quantisation (absolute x_s on a grid of q, as
// an ADC sees it; reported as x_s − x0) → delay line (ticks). Noise is drawn every tick,
// whatever the faults, so a fault schedule never shifts the noise sequence.
#pragma once

#include <cstdint>
#include <vector>

#include "pmilc/sim/rng.hpp"

namespace pmilc::sim {

struct SensorSettings {
  double quantisation_m = 0.0;         // resolution of x_s [m]; 0 = none
  double noise_std_m = 0.0;            // Gaussian noise σ [m]; 0 = none
  std::uint64_t seed = 1;              // seeds position and pressure noise
  int delay_ticks = 0;                 // the reader sees the measurement of delay_ticks ticks ago
  bool pressure_sensor = false;        // report the applied pressure too
  double pressure_noise_std_Pa = 0.0;  // σ [Pa]
  double pressure_quantisation_Pa = 0.0;  // [Pa]; 0 = none
};

struct Measurement {
  double position_m = 0.0;  // x_s − x0 as measured [m]
  double pressure_Pa = 0.0; // as measured [Pa] (0 unless pressure_sensor)
};

class Sensor {
 public:
  // Throws std::invalid_argument on bad settings. The delay line is sized for
  // delay_ticks + max_extra_delay_ticks and prefilled with the first measurement of
  // (x_s_initial, pressure_initial).
  Sensor(const SensorSettings& s, double x0_m, std::uint32_t max_extra_delay_ticks, double x_s_initial_m,
         double pressure_initial_Pa);

  // Measures the true state now and returns what the reader sees (delayed by
  // delay_ticks + extra_delay_ticks, capped at the line length).
  Measurement sample(double x_s_true_m, double pressure_true_Pa, std::uint32_t extra_delay_ticks) noexcept;

  [[nodiscard]] const SensorSettings& settings() const noexcept { return s_; }
  // What the reader sees before the first tick: the noiseless, quantised initial state.
  [[nodiscard]] const Measurement& initial_measurement() const noexcept { return initial_; }

 private:
  Measurement measure(double x_s_m, double pressure_Pa) noexcept;

  SensorSettings s_;
  double x0_m_;
  GaussianRng position_rng_;
  GaussianRng pressure_rng_;
  Measurement initial_{};
  std::vector<Measurement> line_;  // ring, newest at head_
  std::size_t head_ = 0;
};

}  // namespace pmilc::sim
