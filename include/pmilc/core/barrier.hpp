// Barrier Lyapunov functions (20)/(21) and the barrier factors the law and the
// proof use:
//   V(z; kb)      = kb²/π · tan(π z²/(2kb²))          (20), (21), (23)
//   dV/dz         = z · cos⁻²(π z²/(2kb²))            (26)
//   cos²(π z²/(2kb²)), cos⁻²(π z²/(2kb²))             (16a)–(16c), (17)
// Inside the barrier (|z| < kb) the values are exact (capped at kBarrierSaturation,
// which double precision reaches only within ~1e-15·kb of the barrier). At or beyond
// the barrier, for kb ≤ 0 or for non-finite z, the continuous-time functions are
// undefined (tan changes sign past π/2); we return the saturated finite value and
// `breached = true`, so no inf/NaN escapes and the caller learns it was breached.
#pragma once

#include <cmath>
#include <numbers>

namespace pmilc::core {

// Saturation of V/kb², cos⁻² and |dV/dz|/|z|: large, finite, and p·1e15·(0.1 m/s) stays far from overflow.
inline constexpr double kBarrierSaturation = 1e15;

struct BarrierValue {
  double value = 0.0;
  bool breached = false;  // |z| ≥ kb, kb ≤ 0, or z not finite: value is the saturated stand-in
};

namespace detail {
// φ = π z²/(2kb²) ∈ [0, π/2) inside the barrier. Returns false if breached.
[[nodiscard]] inline bool barrier_angle(double z, double kb, double& phi) noexcept {
  if (!std::isfinite(z) || !(kb > 0.0) || !std::isfinite(kb) || !(std::abs(z) < kb)) return false;
  const double r = z / kb;
  phi = 0.5 * std::numbers::pi * r * r;
  return true;
}
[[nodiscard]] inline double cap(double v) noexcept { return v < kBarrierSaturation ? v : kBarrierSaturation; }
}  // namespace detail

// cos²(π z²/(2kb²)) ∈ (0, 1]; 0 at/beyond the barrier (the factor multiplies terms that must vanish there).
[[nodiscard]] inline BarrierValue barrier_cos2(double z, double kb) noexcept {
  double phi = 0.0;
  if (!detail::barrier_angle(z, kb, phi)) return {0.0, true};
  const double c = std::cos(phi);
  return {c * c, false};
}

// cos⁻²(π z²/(2kb²)) ∈ [1, kBarrierSaturation]; saturated at/beyond the barrier.
[[nodiscard]] inline BarrierValue barrier_sec2(double z, double kb) noexcept {
  double phi = 0.0;
  if (!detail::barrier_angle(z, kb, phi)) return {kBarrierSaturation, true};
  const double c = std::cos(phi);  // > 0: cos of the double nearest π/2 is 6e-17, never 0
  return {detail::cap(1.0 / (c * c)), false};
}

// (20)/(21): V(z; kb) = kb²/π · tan(π z²/(2kb²)) [units of z²]; saturated at kb²/π·kBarrierSaturation.
[[nodiscard]] inline BarrierValue blf(double z, double kb) noexcept {
  const double scale = (kb > 0.0 && std::isfinite(kb)) ? kb * kb / std::numbers::pi : 1.0;
  double phi = 0.0;
  if (!detail::barrier_angle(z, kb, phi)) return {scale * kBarrierSaturation, true};
  return {scale * detail::cap(std::tan(phi)), false};
}

// dV/dz = z·cos⁻²(π z²/(2kb²)), used in (26). Saturated with the sign of z at/beyond the barrier.
[[nodiscard]] inline BarrierValue blf_derivative(double z, double kb) noexcept {
  const BarrierValue s = barrier_sec2(z, kb);
  if (s.breached) {
    const double sign = std::isnan(z) ? 0.0 : (z > 0.0 ? 1.0 : (z < 0.0 ? -1.0 : 0.0));
    const double mag = std::isfinite(kb) && kb > 0.0 ? kb : 1.0;
    return {sign * mag * kBarrierSaturation, true};
  }
  return {z * s.value, false};
}

// Margin 1 − |z|/kb: 1 at z = 0, 0 at the barrier, negative beyond; −1 for non-finite input or kb ≤ 0.
[[nodiscard]] inline double barrier_margin(double z, double kb) noexcept {
  if (!std::isfinite(z) || !(kb > 0.0) || !std::isfinite(kb)) return -1.0;
  return 1.0 - std::abs(z) / kb;
}

}  // namespace pmilc::core
