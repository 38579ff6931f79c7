#include "pmilc/sim/sensor.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pmilc::sim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sim sensor: " + what);
}
double quantise(double v, double q) noexcept { return q > 0.0 ? q * std::round(v / q) : v; }
// A second, independent stream for pressure noise (an arbitrary odd constant keeps it apart).
constexpr std::uint64_t kPressureStream = 0x9E3779B97F4A7C15ull;
}  // namespace

Sensor::Sensor(const SensorSettings& s, double x0_m, std::uint32_t max_extra_delay_ticks, double x_s_initial_m,
               double pressure_initial_Pa)
    : s_(s), x0_m_(x0_m), position_rng_(s.seed), pressure_rng_(s.seed ^ kPressureStream) {
  require(std::isfinite(s.quantisation_m) && s.quantisation_m >= 0.0, "quantisation_m must be ≥ 0 m (0 = off)");
  require(std::isfinite(s.noise_std_m) && s.noise_std_m >= 0.0, "noise_std_m must be ≥ 0 m");
  require(s.delay_ticks >= 0 && s.delay_ticks <= 1000000, "delay_ticks must be 0 … 1e6");
  require(std::isfinite(s.pressure_noise_std_Pa) && s.pressure_noise_std_Pa >= 0.0 &&
              std::isfinite(s.pressure_quantisation_Pa) && s.pressure_quantisation_Pa >= 0.0,
          "pressure sensor noise and quantisation must be ≥ 0 Pa");
  initial_.position_m = quantise(x_s_initial_m, s.quantisation_m) - x0_m_;
  initial_.pressure_Pa = s.pressure_sensor ? quantise(pressure_initial_Pa, s.pressure_quantisation_Pa) : 0.0;
  line_.assign(static_cast<std::size_t>(s.delay_ticks) + max_extra_delay_ticks + 1, initial_);
}

Measurement Sensor::measure(double x_s_m, double pressure_Pa) noexcept {
  Measurement m;
  // Noise is analog (before the ADC), quantisation acts on the absolute position x_s.
  const double noisy = s_.noise_std_m > 0.0 ? x_s_m + position_rng_.normal(s_.noise_std_m) : x_s_m;
  m.position_m = quantise(noisy, s_.quantisation_m) - x0_m_;
  if (s_.pressure_sensor) {
    const double p = s_.pressure_noise_std_Pa > 0.0 ? pressure_Pa + pressure_rng_.normal(s_.pressure_noise_std_Pa)
                                                    : pressure_Pa;
    m.pressure_Pa = quantise(p, s_.pressure_quantisation_Pa);
  }
  return m;
}

Measurement Sensor::sample(double x_s_true_m, double pressure_true_Pa, std::uint32_t extra_delay_ticks) noexcept {
  const std::size_t n = line_.size();
  head_ = (head_ + 1 == n) ? 0 : head_ + 1;
  line_[head_] = measure(x_s_true_m, pressure_true_Pa);
  const std::size_t delay =
      std::min<std::size_t>(static_cast<std::size_t>(s_.delay_ticks) + extra_delay_ticks, n - 1);
  const std::size_t at = head_ >= delay ? head_ - delay : head_ + n - delay;  // (head − delay) mod n, no division
  return line_[at];
}

}  // namespace pmilc::sim
