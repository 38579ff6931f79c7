// proj (18)/(19).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "pmilc/core/proj.hpp"

using namespace pmilc::core;

TEST(Proj, ScalarCases) {
  EXPECT_EQ(proj(0.5, 1.0), 0.5);    // inside: unchanged
  EXPECT_EQ(proj(1.0, 1.0), 1.0);    // on the bound: unchanged (|u| ≤ ū)
  EXPECT_EQ(proj(3.0, 1.0), 1.0);    // sgn(u)·ū
  EXPECT_EQ(proj(-3.0, 1.0), -1.0);
  EXPECT_EQ(proj(std::numeric_limits<double>::infinity(), 2.0), 2.0);
  EXPECT_EQ(proj(std::numeric_limits<double>::quiet_NaN(), 2.0), 0.0);  // NaN never propagates
}

TEST(Proj, IdempotentAndBoundedOnAGrid) {
  for (double b : {0.0, 1e-3, 1.0, 4.2e5}) {
    for (int i = -200; i <= 200; ++i) {
      const double v = b * 0.02 * i + 1e-3 * i;
      const double once = proj(v, b);
      EXPECT_LE(std::abs(once), b);
      EXPECT_EQ(proj(once, b), once);  // exact: idempotent
      if (std::abs(v) <= b) EXPECT_EQ(once, v);
      else EXPECT_EQ(once, std::copysign(b, v));
    }
  }
}

TEST(Proj, VectorIsPerComponent) {
  const Eigen::Vector2d bound{2000.0, 1200.0};
  const Eigen::Vector2d v{-5000.0, 300.0};
  const Eigen::Vector2d p = proj<2>(v, bound);
  EXPECT_EQ(p(0), -2000.0);
  EXPECT_EQ(p(1), 300.0);
  EXPECT_EQ(proj<2>(p, bound), p);
  const Eigen::Vector2d w{1e9, -1e9};
  EXPECT_EQ(proj<2>(w, bound), Eigen::Vector2d(2000.0, -1200.0));
}
