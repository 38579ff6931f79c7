// barrier_cos (barrier_cos.hpp) against a long-double reference of cos(π r²/2) over 0 ≤ r < 1:
// cosl(π/2·r²) below r² = ½, sinl(π/2·(1 − r²)) above (the same identity, evaluated where long double
// keeps the relative accuracy near the barrier). Tolerance 1e-15 relative (~5 ulp; measured
// 3.8e-16): the series truncations are ≤ 2e-18, the rest is the rounding of ~10 operations.
// std::cos of the double angle, what the law used before, is checked to 1e-15 only away from the
// barrier (r ≤ 0.9): near it its relative error grows to ~3.5e-11, which barrier_cos does not have.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/rcilc_paper.hpp"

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

// sigma_cos2 is σ's factor of sigma_factor (rcilc_paper.hpp) without libm: the study runner's and the
// daemon's per-tick metrics use it. Tolerance 1e-14 relative away from the barrier (|z| ≤ 0.9 kb:
// two roundings of z/kb vs z·(1/kb), each moving cos² by ≤ 2φ·tan φ·ulp, plus std::cos's own
// ≤ 1 ulp). Beyond 0.9 kb, 1e-15 absolute: there cos² → 0 and one ulp of r (z/kb rounded vs
// z·(1/kb)) moves it by |d cos²/dr| ≤ π per unit r, ≈ 3.5e-16 — any relative bound fails next to the
// barrier, where 1 − r² is itself only a few ulp. At/beyond the barrier and for NaN/inf: 0, as
// sigma_factor returns.
TEST(BarrierCos, SigmaCos2IsSigmaFactorsValue) {
  using pmilc::core::sigma_cos2;
  const double kb = 0.005;
  for (int i = -10000; i <= 10000; ++i) {
    const double z = kb * i / 10000.0 * (1.0 - 1e-12);
    const double ref = pmilc::core::sigma_factor(z, kb, pmilc::core::SigmaForm::squared).c;
    const double tol = std::abs(z) <= 0.9 * kb ? 1e-14 * ref : 1e-15;
    ASSERT_NEAR(sigma_cos2(z, 1.0 / kb), ref, tol) << "z = " << z;
  }
  for (const double z : {kb, -kb, 2 * kb, std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_EQ(sigma_cos2(z, 1.0 / kb), 0.0) << z;
    EXPECT_EQ(pmilc::core::sigma_factor(z, kb, pmilc::core::SigmaForm::squared).c, 0.0) << z;
  }
  EXPECT_EQ(sigma_cos2(0.0, 1.0 / kb), 1.0);
}
