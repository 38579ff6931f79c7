// Barrier functions (20)/(21), their factors and dV/dz (26), against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "pmilc/core/barrier.hpp"

using namespace pmilc::core;

TEST(Barrier, ClosedFormInside) {
  const double kb = 0.01;
  // z = kb/√2 → φ = π/4: tan = 1, cos² = 1/2, V = kb²/π (hand computation).
  const double z = kb / std::sqrt(2.0);
  // tolerance: a few ulps of the O(1) results.
  EXPECT_NEAR(blf(z, kb).value, kb * kb / std::numbers::pi, 1e-15 * kb * kb);
  EXPECT_NEAR(barrier_cos2(z, kb).value, 0.5, 1e-15);
  EXPECT_NEAR(barrier_sec2(z, kb).value, 2.0, 1e-14);
  EXPECT_NEAR(blf_derivative(z, kb).value, 2.0 * z, 1e-15);
  EXPECT_FALSE(blf(z, kb).breached);
  EXPECT_EQ(blf(0.0, kb).value, 0.0);
  EXPECT_EQ(barrier_sec2(0.0, kb).value, 1.0);
}

TEST(Barrier, SmallZMatchesQuadratic) {
  // tan φ ≈ φ for small φ: V ≈ z²/2 (the usual quadratic Lyapunov function); relative error φ²/3.
  const double kb = 0.024, z = 1e-4;
  const double phi = std::numbers::pi * z * z / (2 * kb * kb);
  EXPECT_NEAR(blf(z, kb).value, 0.5 * z * z, 0.5 * z * z * phi * phi);
}

TEST(Barrier, DerivativeMatchesFiniteDifference) {
  const double kb = 0.01;
  for (double z : {-0.009, -0.005, 0.001, 0.007, 0.0095}) {
    const double h = 1e-7;
    const double fd = (blf(z + h, kb).value - blf(z - h, kb).value) / (2 * h);
    // Central FD truncation h²/6·|V'''|; V''' ≲ 1e8 at z = 0.0095 (tan near π/2·0.9): bound 1e-6 relative + abs slack.
    EXPECT_NEAR(blf_derivative(z, kb).value, fd, 1e-6 * std::abs(fd) + 1e-9) << "z = " << z;
  }
}

TEST(Barrier, GrowsWithoutBoundMonotonically) {
  const double kb = 0.024;
  double prev = -1.0;
  // monotone along z → kb from inside
  for (int i = 0; i <= 60; ++i) {
    const double z = kb * (1.0 - std::pow(10.0, -0.25 * i));
    const BarrierValue v = blf(z, kb);
    ASSERT_FALSE(v.breached);
    ASSERT_TRUE(std::isfinite(v.value));
    EXPECT_GE(v.value, prev) << "i = " << i;
    prev = v.value;
  }
  // exceeds any given value for |z| close enough to kb (closed form: tan φ > M ⇔ φ > atan M)
  for (double M : {1.0, 1e3, 1e6, 1e9}) {
    const double phi = std::atan(M * std::numbers::pi / (kb * kb));
    const double z = kb * std::sqrt(2 * phi / std::numbers::pi) * (1 + 1e-16);
    const double zz = std::nextafter(std::max(z, 0.0), kb);
    EXPECT_GT(blf(zz, kb).value, M) << M;
    EXPECT_GT(blf(-zz, kb).value, M) << M;  // symmetric
    EXPECT_GT(barrier_sec2(zz, kb).value, M);
  }
}

TEST(Barrier, AtAndBeyondBarrierFiniteAndFlagged) {
  const double kb = 0.01;
  for (double z : {kb, -kb, 1.5 * kb, -3 * kb, 1e300, std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::quiet_NaN()}) {
    for (BarrierValue v : {blf(z, kb), barrier_sec2(z, kb), barrier_cos2(z, kb), blf_derivative(z, kb)}) {
      EXPECT_TRUE(v.breached) << z;
      EXPECT_TRUE(std::isfinite(v.value)) << z;
    }
    EXPECT_GE(blf(z, kb).value, kb * kb / std::numbers::pi * kBarrierSaturation * 0.999);
    EXPECT_EQ(barrier_sec2(z, kb).value, kBarrierSaturation);
    EXPECT_EQ(barrier_cos2(z, kb).value, 0.0);
    EXPECT_LE(barrier_margin(z, kb), 0.0);
  }
  // kb ≤ 0 is a breach, not a division by zero
  EXPECT_TRUE(blf(0.0, 0.0).breached);
  EXPECT_TRUE(std::isfinite(blf(0.0, 0.0).value));
  // just inside: not flagged, still finite
  const double z_in = std::nextafter(kb, 0.0);
  EXPECT_FALSE(barrier_sec2(z_in, kb).breached);
  EXPECT_TRUE(std::isfinite(barrier_sec2(z_in, kb).value));
  EXPECT_GT(barrier_margin(z_in, kb), 0.0);
  EXPECT_DOUBLE_EQ(barrier_margin(0.5 * kb, kb), 0.5);
}
