// Seeded Gaussian noise that is identical on every platform: std::mt19937_64's
// output sequence is fixed by the standard, std::normal_distribution's is not,
// so the normal deviates come from our own Box–Muller transform.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace pmilc::sim {

class GaussianRng {
 public:
  explicit GaussianRng(std::uint64_t seed) noexcept : engine_(seed) {}

  // Standard normal deviate N(0, 1). Box–Muller: two uniforms → two deviates; the second is cached.
  [[nodiscard]] double standard_normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = uniform_open();
    const double u2 = uniform_open();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double phi = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(phi);
    has_spare_ = true;
    return r * std::cos(phi);
  }
  [[nodiscard]] double normal(double stddev) noexcept { return stddev * standard_normal(); }

 private:
  // Uniform on the open interval (0, 1) from the top 53 bits: never 0, so log(u1) is finite.
  [[nodiscard]] double uniform_open() noexcept {
    return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53;
  }
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace pmilc::sim
