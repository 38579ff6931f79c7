// Valve stages: clamp, first-order lag, dead time, rate limit, rejection of non-finite commands.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pmilc/sim/valve.hpp"

using pmilc::sim::Valve;
using pmilc::sim::ValveSettings;

namespace {
constexpr double kTick = 1e-3;
}

TEST(SimValve, ClampsToTheVppmRange) {
  Valve v(ValveSettings{}, kTick, 1.8e5);
  EXPECT_EQ(v.step(7.5e5), 6.0e5);
  EXPECT_EQ(v.step(-1.0e5), 0.0);
  EXPECT_EQ(v.step(2.5e5), 2.5e5);  // inside the range: passed exactly
}

// Exact discretisation of τṖ = P_in − P: after τ/dt ticks of a unit step, 1 − e⁻¹ = 63.2 % of it.
TEST(SimValve, FirstOrderLagReaches63PercentAtTau) {
  ValveSettings s;
  s.lag_time_constant_s = 0.02;  // 20 ticks
  Valve v(s, kTick, 1.0e5);
  double p = 0.0;
  for (int k = 0; k < 20; ++k) p = v.step(3.0e5);
  EXPECT_NEAR((p - 1.0e5) / 2.0e5, 1.0 - std::exp(-1.0), 1e-12);  // closed form; rounding only
  for (int k = 0; k < 20; ++k) p = v.step(3.0e5);
  EXPECT_NEAR((p - 1.0e5) / 2.0e5, 1.0 - std::exp(-2.0), 1e-12);
}

TEST(SimValve, DeadTimeDelaysByExactlyItsTickCount) {
  ValveSettings s;
  s.dead_time_ticks = 7;
  Valve v(s, kTick, 1.0e5);
  for (int k = 0; k < 7; ++k) EXPECT_EQ(v.step(3.0e5), 1.0e5) << "tick " << k;  // still the old pressure
  EXPECT_EQ(v.step(2.0e5), 3.0e5);  // the command of tick 0 arrives at tick 7
  for (int k = 0; k < 6; ++k) EXPECT_EQ(v.step(2.0e5), 3.0e5);
  EXPECT_EQ(v.step(2.0e5), 2.0e5);  // and the command of tick 7 at tick 14
}

TEST(SimValve, RateLimitBoundsTheChangePerTick) {
  ValveSettings s;
  s.rate_limit_Pa_per_s = 1.0e6;  // 1000 Pa per 1 ms tick
  Valve v(s, kTick, 1.0e5);
  for (int k = 1; k <= 50; ++k) EXPECT_NEAR(v.step(2.0e5), 1.0e5 + 1000.0 * k, 1e-6);
  for (int k = 0; k < 200; ++k) v.step(2.0e5);
  EXPECT_EQ(v.applied_Pa(), 2.0e5);  // reaches the target, no overshoot
  EXPECT_NEAR(v.step(0.0), 2.0e5 - 1000.0, 1e-6);  // falling too
}

TEST(SimValve, NonFiniteCommandIsRejectedAsTheMinimum) {
  Valve v(ValveSettings{}, kTick, 1.8e5);
  EXPECT_EQ(v.step(std::numeric_limits<double>::quiet_NaN()), 0.0);
  EXPECT_TRUE(v.last_command_rejected());
  EXPECT_EQ(v.step(std::numeric_limits<double>::infinity()), 0.0);
  EXPECT_EQ(v.step(1.0e5), 1.0e5);
  EXPECT_FALSE(v.last_command_rejected());
}

TEST(SimValve, StuckValveHoldsItsOutput) {
  Valve v(ValveSettings{}, kTick, 1.8e5);
  v.step(2.0e5);
  EXPECT_EQ(v.step(4.0e5, true), 2.0e5);
  EXPECT_EQ(v.step(0.0, true), 2.0e5);
  EXPECT_EQ(v.step(3.0e5, false), 3.0e5);
}

TEST(SimValve, BadSettingsAreRejected) {
  ValveSettings s;
  s.max_pressure_Pa = -1.0;
  EXPECT_THROW(Valve(s, kTick, 0.0), std::invalid_argument);
  s = {};
  s.lag_time_constant_s = -0.1;
  EXPECT_THROW(Valve(s, kTick, 0.0), std::invalid_argument);
  s = {};
  s.dead_time_ticks = -1;
  EXPECT_THROW(Valve(s, kTick, 0.0), std::invalid_argument);
}
