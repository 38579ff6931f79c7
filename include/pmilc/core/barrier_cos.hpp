// cos(π r²/2) for the barrier factors of rcilc_sampled.hpp (barrier.hpp's φ = π z²/(2kb²) with
// r = z/kb, |r| < 1), inline and without a libm call: the two per tick cost ≈ 23 ns through
// glibc's cos (perf, issue 8). φ ≤ π/4 (r² ≤ ½): Taylor series of cos(φ) to φ¹⁶ (truncation
// (π/4)¹⁸/18! ≈ 2e-18); φ > π/4: cos φ = sin(y), y = (π/2)(1 − r²) ∈ (0, π/4) (1 − r² is exact
// there), series to y¹⁷ (truncation 8e-20). The sine form keeps the RELATIVE accuracy near the
// barrier, where cos → 0 and the factor cos⁻² is large (std::cos of the rounded φ loses it:
// its error is ~1e-16 absolute). Both series in Estrin form (short dependency chains).
// Measured against std::cos (long double reference) in test_barrier_cos.
#pragma once

#include <cmath>
#include <numbers>

namespace pmilc::core {

[[nodiscard]] inline double barrier_cos(double r2) noexcept {
  constexpr double h = 0.5 * std::numbers::pi;
  // Well inside the barrier (x = φ < 5e-3: r < 0.056, the usual state of a tracking loop) three
  // terms suffice, x⁶/720 < 2.2e-17 relative: a shorter dependency chain on the step's critical
  // path (z1 → σ → z2 → cos⁻² → u; −8 ns per step in the study, issue 8).
  if (r2 < 5e-3 / h) {
    const double x = h * r2, x2 = x * x;
    return 1.0 - x2 * (0.5 - x2 * (1.0 / 24.0));
  }
  if (r2 <= 0.5) {
    const double x = h * r2, x2 = x * x, x4 = x2 * x2, x8 = x4 * x4;
    // cos x = Σ (−1)^n x^{2n}/(2n)!, n = 0 … 8, grouped in pairs of x2 powers
    const double a = 1.0 - x2 * (1.0 / 2.0);
    const double b = 1.0 / 24.0 - x2 * (1.0 / 720.0);
    const double c = 1.0 / 40320.0 - x2 * (1.0 / 3628800.0);
    const double d = 1.0 / 479001600.0 - x2 * (1.0 / 87178291200.0);
    const double e = 1.0 / 20922789888000.0;
    return (a + x4 * b) + x8 * ((c + x4 * d) + x8 * e);
  }
  const double y = h * (1.0 - r2), y2 = y * y, y4 = y2 * y2, y8 = y4 * y4;
  // sin y = y·Σ (−1)^n y^{2n}/(2n+1)!, n = 0 … 8
  const double a = 1.0 - y2 * (1.0 / 6.0);
  const double b = 1.0 / 120.0 - y2 * (1.0 / 5040.0);
  const double c = 1.0 / 362880.0 - y2 * (1.0 / 39916800.0);
  const double d = 1.0 / 6227020800.0 - y2 * (1.0 / 1307674368000.0);
  const double e = 1.0 / 355687428096000.0;
  return y * ((a + y4 * b) + y8 * ((c + y4 * d) + y8 * e));
}

// σ's factor cos²(π z²/(2kb²)) of II.B (squared form): sigma_factor(z, kb, squared).c up to
// rounding, without libm; 0 at/beyond the barrier and for a non-finite z (as sigma_factor).
// inv_kb = 1/kb > 0 [1/(unit of z)]. For the per-tick metrics (study runner, daemon trial stats).
[[nodiscard]] inline double sigma_cos2(double z, double inv_kb) noexcept {
  const double r = z * inv_kb;
  if (!(std::abs(r) < 1.0)) return 0.0;
  const double c = barrier_cos(r * r);
  return c * c;
}

}  // namespace pmilc::core
