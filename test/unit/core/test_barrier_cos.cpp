// barrier_cos (barrier_cos.hpp) against a long-double reference of cos(π r²/2) over 0 ≤ r < 1:
// cosl(π/2·r²) below r² = ½, sinl(π/2·(1 − r²)) above (the same identity, evaluated where long double
// keeps the relative accuracy near the barrier). Tolerance 1e-15 relative (~5 ulp; measured
// 3.8e-16): the series truncations are ≤ 2e-18, the rest is the rounding of ~10 operations.
// std::cos of the double angle, what the law used before, is checked to 1e-15 only away from the
// barrier (r ≤ 0.9): near it its relative error grows to ~3.5e-11, which barrier_cos does not have.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pmilc/core/barrier_cos.hpp"

TEST(BarrierCos, MatchesLongDoubleReferenceToFiveUlp) {
  const long double H = 0.5L * 3.14159265358979323846264338327950288L;
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double r = (i + 0.5) / 200000.0;
    const double r2 = r * r;
    const long double ref = r2 <= 0.5 ? std::cos(H * static_cast<long double>(r2))
                                      : std::sin(H * (1.0L - static_cast<long double>(r2)));
    const double c = pmilc::core::barrier_cos(r2);
    worst = std::max(worst, static_cast<double>(std::fabs((c - ref) / ref)));
    if (r <= 0.9) {
      ASSERT_NEAR(c, std::cos(0.5 * std::numbers::pi * r2), 1e-15 * c) << "r = " << r;
    }
  }
  EXPECT_LT(worst, 1e-15);
  EXPECT_EQ(pmilc::core::barrier_cos(0.0), 1.0);
  EXPECT_GT(pmilc::core::barrier_cos(std::nextafter(1.0, 0.0)), 0.0);  // next to the barrier: > 0, finite cos⁻²
}
