// CEF monitor (22)–(25) against closed forms.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <numbers>

#include "pmilc/core/barrier.hpp"
#include "pmilc/core/cef.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

TEST(Cef, BarrierPartIsSumOfBlfs) {
  CefMonitor m(0.01, 0.024, 1e6, 5e4);
  const double z1 = 0.01 / std::sqrt(2.0);  // tan = 1 → kb1²/π
  const double z2 = 0.0;
  // tolerance: ulps of kb²/π ≈ 3e-5
  EXPECT_NEAR(m.tick(z1, z2), 1e-4 / std::numbers::pi, 1e-18);
  EXPECT_NEAR(m.energy(), 1e-4 / std::numbers::pi, 1e-18);
  const CefTrialSummary s = m.end_trial();
  EXPECT_FALSE(s.full);        // only V¹ was supplied
  EXPECT_FALSE(s.has_delta);   // first trial
}

TEST(Cef, IntegralsByRectangleRuleClosedForm) {
  const double kb1 = 0.01, kb2 = 0.024, p = 1e6, q = 5e4, dt = 1e-3;
  CefMonitor m(kb1, kb2, p, q);
  const Eigen::Vector2d theta{-1265.2, -561.05}, theta_hat{-1000.0, -500.0};
  const double g_r = 2.9e-4, u_ilc = 1.2e5, u_r = 1.0e5;
  const int N = 1000;
  for (int k = 0; k < N; ++k) m.tick_full(0.002, 0.004, u_ilc, u_r, g_r, theta, theta_hat, dt);
  const double V2 = N * dt * g_r * (u_ilc - u_r) * (u_ilc - u_r) / (2 * p);   // (24), constant integrand
  const double V3 = N * dt * (theta - theta_hat).squaredNorm() / (2 * q);    // (25)
  const double V1 = blf(0.002, kb1).value + blf(0.004, kb2).value;            // (23)
  // tolerance: relative 1e-12 (sum of N = 1000 equal terms: ≤ N·eps relative)
  EXPECT_NEAR(m.V2(), V2, 1e-12 * V2);
  EXPECT_NEAR(m.V3(), V3, 1e-12 * V3);
  EXPECT_NEAR(m.V1(), V1, 1e-15);
  const CefTrialSummary s1 = m.end_trial();
  EXPECT_TRUE(s1.full);
  EXPECT_NEAR(s1.E_T, V1 + V2 + V3, 1e-12 * (V1 + V2 + V3));
  // Trial 2 with halved errors: ΔE = E_2(T) − E_1(T) < 0, and the integrals restarted.
  EXPECT_EQ(m.V2(), 0.0);
  for (int k = 0; k < N; ++k)
    m.tick_full(0.001, 0.002, u_r + 0.5 * (u_ilc - u_r), u_r, g_r, theta, 0.5 * (theta + theta_hat), dt);
  const CefTrialSummary s2 = m.end_trial();
  ASSERT_TRUE(s2.has_delta);
  EXPECT_NEAR(s2.delta_E, s2.E_T - s1.E_T, 1e-18);
  EXPECT_LT(s2.delta_E, 0.0);
  EXPECT_NEAR(m.V2(), 0.0, 0.0);
}

TEST(Cef, BreachIsFiniteAndFlagged) {
  CefMonitor m(0.01, 0.024, 1e6, 5e4);
  m.tick(0.02, 0.0);  // |z1| > kb1
  EXPECT_TRUE(std::isfinite(m.energy()));
  EXPECT_TRUE(m.end_trial().breached);
  m.tick(0.0, 0.0);
  EXPECT_FALSE(m.end_trial().breached);  // the flag is per trial
}

TEST(Cef, AllocationFreePerTick) {
  if (!pmilc::test::counts_malloc()) GTEST_SKIP() << "malloc owned by the sanitizer runtime";
  CefMonitor m(0.01, 0.024, 1e6, 5e4);
  const Eigen::Vector2d th{-1.0, -2.0}, thh{0.0, 0.0};
  double acc = 0.0;
  pmilc::test::AllocationScope scope;
  for (int k = 0; k < 100000; ++k) {
    acc += m.tick_full(1e-3 * std::sin(1e-3 * k), 2e-3, 1.0, 2.0, 3e-4, th, thh, 1e-3);
    if (k % 1000 == 999) acc += m.end_trial().E_T;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

// observe() is tick() without evaluating V¹ per tick: the same V¹/E(T) from the last tick's errors,
// and the same per-trial breach flag for |z| ≥ kb, NaN and inf (exact equality: the same blf calls).
TEST(Cef, ObserveDefersV1ButMatchesTick) {
  const double kb1 = 0.01, kb2 = 0.024;
  CefMonitor a(kb1, kb2, 1e6, 5e4), b(kb1, kb2, 1e6, 5e4);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double z1s[] = {0.0, 0.004, -0.009, 0.01, nan, 0.002, -inf, 0.003};
  const double z2s[] = {0.0, 0.01, 0.02, 0.0, 0.001, -0.03, 0.0, 0.001};
  for (int trial = 0; trial < 8; ++trial) {
    for (int k = 0; k <= trial; ++k) {
      (void)a.tick(z1s[k], z2s[k]);
      b.observe(z1s[k], z2s[k]);
    }
    EXPECT_EQ(a.V1(), b.V1()) << trial;
    const CefTrialSummary sa = a.end_trial(), sb = b.end_trial();
    EXPECT_EQ(sa.E_T, sb.E_T) << trial;
    EXPECT_EQ(sa.breached, sb.breached) << trial;
    EXPECT_EQ(sa.delta_E, sb.delta_E) << trial;
  }
  CefMonitor bad(0.0, kb2, 1e6, 5e4);  // kb1 = 0: every z1 breaches, as blf says
  bad.observe(0.0, 0.0);
  EXPECT_TRUE(bad.end_trial().breached);
}
