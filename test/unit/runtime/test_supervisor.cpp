#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pmilc/supervisor/supervisor.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::supervisor;

namespace {
SupervisorConfig cfg() {
  SupervisorConfig c;  // paper's simulation constraints: ks1 = 0.05 m, ks2 = 0.18 m/s
  c.ks1_m = 0.05;
  c.ks2_mps = 0.18;
  c.margin1_m = 0.002;
  c.margin2_mps = 0.01;
  c.stale_after_ns = 5'000'000;
  c.safe_pressure_Pa = 1.8e5;
  return c;
}
// A healthy tick t (1 ms apart, a new sample each tick).
SupervisorInput good(std::int64_t t) {
  SupervisorInput in;
  in.now_ns = t * 1'000'000;
  in.sample.sequence = static_cast<std::uint64_t>(t);
  in.sample.stamp_ns = in.now_ns;
  in.sample.position_m = 0.01;
  in.x = {0.01, 0.02};
  in.law.u = 1000.0;
  in.law.barrier_margin1 = 0.5;
  in.law.barrier_margin2 = 0.5;
  in.p0_Pa = 1.8e5;
  return in;
}
void expect_trip(Supervisor& s, const SupervisorInput& in, TripReason want) {
  const SupervisorOutput o = s.step(in);
  EXPECT_TRUE(o.newly_tripped);
  EXPECT_EQ(o.reason, want) << to_string(o.reason);
  EXPECT_EQ(o.state, SupervisorState::tripped);
  EXPECT_EQ(o.cmd.pressure_Pa, 1.8e5);
  EXPECT_FALSE(o.cmd.enable);
}
}  // namespace

TEST(Supervisor, HealthyTickPassesCommandThrough) {
  Supervisor s(cfg());
  const SupervisorOutput o = s.step(good(1));
  EXPECT_EQ(o.state, SupervisorState::ok);
  EXPECT_TRUE(o.cmd.enable);
  EXPECT_EQ(o.cmd.pressure_Pa, 1.8e5 + 1000.0);  // P = P0 + u (3)
}

TEST(Supervisor, PositionAndVelocityMargins) {
  {
    Supervisor s(cfg());
    auto in = good(1);
    in.x.x1 = 0.0479;  // below ks1 − margin = 0.048
    EXPECT_FALSE(s.step(in).newly_tripped);
    in = good(2);
    in.x.x1 = -0.048;  // |x1| at ks1 − margin
    expect_trip(s, in, TripReason::position_limit);
  }
  {
    Supervisor s(cfg());
    auto in = good(1);
    in.x.x2 = 0.1699;  // below ks2 − margin = 0.17
    EXPECT_FALSE(s.step(in).newly_tripped);
    in = good(2);
    in.x.x2 = 0.17;
    expect_trip(s, in, TripReason::velocity_limit);
  }
}

TEST(Supervisor, BarrierBreachTripsOrCounts) {
  auto in = good(1);
  in.law.barrier_margin2 = -0.01;
  SupervisorConfig c = cfg();
  c.barrier_policy = BreachPolicy::count;
  Supervisor counting(c);
  EXPECT_FALSE(counting.step(in).newly_tripped);
  EXPECT_EQ(counting.breach_count(), 1u);
  c.barrier_policy = BreachPolicy::trip;
  Supervisor tripping(c);
  expect_trip(tripping, in, TripReason::barrier_breach);
}

TEST(Supervisor, NonFiniteAndOutOfRangeSensor) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (double v : bad) {
    Supervisor s(cfg());
    auto in = good(1);
    in.sample.position_m = v;
    expect_trip(s, in, TripReason::sensor_non_finite);
    Supervisor s2(cfg());
    in = good(1);
    in.x.x2 = v;  // the estimate blew up
    expect_trip(s2, in, TripReason::sensor_non_finite);
  }
  Supervisor s(cfg());
  auto in = good(1);
  in.sample.position_m = 0.2;  // outside the plausible [−0.1, 0.1] m
  expect_trip(s, in, TripReason::sensor_out_of_range);
  Supervisor s2(cfg());
  in = good(1);
  in.sample.status = pmilc::hal::kSensorOutOfRange;
  expect_trip(s2, in, TripReason::sensor_out_of_range);
  Supervisor s3(cfg());
  in = good(1);
  in.sample.status = pmilc::hal::kSensorHeartbeatLost;
  expect_trip(s3, in, TripReason::sensor_fault);
}

TEST(Supervisor, StaleSensorTripsAfterConfiguredTime) {
  Supervisor s(cfg());
  auto in = good(1);  // sequence 1 at t = 1 ms
  EXPECT_FALSE(s.step(in).newly_tripped);
  // Same sequence for ticks 2..6: 5 ms since the last new sample is still allowed (> is stale).
  for (std::int64_t t = 2; t <= 6; ++t) {
    in.now_ns = t * 1'000'000;
    EXPECT_FALSE(s.step(in).newly_tripped) << t;
  }
  in.now_ns = 6'000'001;  // 5 ms + 1 ns
  expect_trip(s, in, TripReason::sensor_stale);
  // A sample that the backend reports as too old is stale at once.
  Supervisor s2(cfg());
  in = good(1);
  in.sample.age_ns = 5'000'001;
  expect_trip(s2, in, TripReason::sensor_stale);
}

TEST(Supervisor, CommandClampedAndCountedOrTrips) {
  Supervisor s(cfg());
  auto in = good(1);
  in.law.u = 5.0e5;  // P = 6.8e5 Pa > 6e5
  SupervisorOutput o = s.step(in);
  EXPECT_TRUE(o.clamped);
  EXPECT_EQ(o.cmd.pressure_Pa, 6.0e5);
  in = good(2);
  in.law.u = -2.0e5;  // P = −0.2e5 Pa < 0
  o = s.step(in);
  EXPECT_EQ(o.cmd.pressure_Pa, 0.0);
  EXPECT_EQ(s.clamp_count(), 2u);
  EXPECT_FALSE(s.tripped());

  SupervisorConfig c = cfg();
  c.command_policy = RangePolicy::trip;
  Supervisor t(c);
  in = good(1);
  in.law.u = 5.0e5;
  expect_trip(t, in, TripReason::command_out_of_range);
  Supervisor n(cfg());
  in = good(1);
  in.law.u = std::numeric_limits<double>::quiet_NaN();
  expect_trip(n, in, TripReason::command_non_finite);
}

TEST(Supervisor, OverrunRun) {
  Supervisor s(cfg());  // limit 5
  auto in = good(1);
  in.consecutive_overruns = 4;
  EXPECT_FALSE(s.step(in).newly_tripped);
  in = good(2);
  in.consecutive_overruns = 5;
  expect_trip(s, in, TripReason::overrun_run);
}

TEST(Supervisor, LatchesUntilResetThenRearms) {
  Supervisor s(cfg());
  auto in = good(1);
  in.x.x1 = 0.049;
  expect_trip(s, in, TripReason::position_limit);
  // Healthy ticks afterwards: still tripped, same reason, safe pressure, not "newly".
  for (std::int64_t t = 2; t < 10; ++t) {
    const SupervisorOutput o = s.step(good(t));
    EXPECT_FALSE(o.newly_tripped);
    EXPECT_EQ(o.reason, TripReason::position_limit);
    EXPECT_EQ(o.cmd.pressure_Pa, 1.8e5);
  }
  s.reset();
  // After reset the stale timer restarts: a healthy tick much later is fine.
  const SupervisorOutput o = s.step(good(1000));
  EXPECT_EQ(o.state, SupervisorState::ok);
  EXPECT_TRUE(o.cmd.enable);
  EXPECT_EQ(s.trip_count(), 1u);
  s.trip(TripReason::external);
  EXPECT_EQ(s.step(good(1001)).reason, TripReason::external);
}

TEST(Supervisor, HistoryKeepsLastTicksAndFreezesOnTrip) {
  SupervisorConfig c = cfg();
  c.history_capacity = 8;
  Supervisor s(c);
  for (std::int64_t t = 1; t <= 20; ++t) {
    auto in = good(t);
    if (t == 15) in.x.x1 = 0.049;  // trips at tick 15
    (void)s.step(in);
    pmilc::runtime::TickRecord r;
    r.k = static_cast<std::int32_t>(t);
    s.record(r);
  }
  ASSERT_EQ(s.history_size(), 8u);
  // Ticks 8..15: the ring stopped after recording the tripping tick.
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(s.history(i).k, static_cast<std::int32_t>(8 + i));
}

TEST(Supervisor, RejectsBadConfigWithOneLine) {
  SupervisorConfig c = cfg();
  c.margin1_m = 0.06;
  try {
    Supervisor s(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "supervisor: margin1_m must be in [0, ks1_m), got 0.060000");
  }
  c = cfg();
  c.safe_pressure_Pa = 7e5;
  EXPECT_THROW(Supervisor{c}, std::invalid_argument);
}

TEST(Supervisor, StepAndRecordAllocateNothing) {
  SupervisorConfig c = cfg();
  c.history_capacity = 512;
  Supervisor s(c);
  pmilc::test::AllocationScope scope;
  double acc = 0.0;
  for (std::int64_t t = 1; t <= 100000; ++t) {
    auto in = good(t);
    in.law.u = (t % 7 == 0) ? 9e5 : 100.0;  // clamps too
    const SupervisorOutput o = s.step(in);
    acc += o.cmd.pressure_Pa;
    pmilc::runtime::TickRecord r;
    r.valve_pressure_Pa = o.cmd.pressure_Pa;
    s.record(r);
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(acc, 0.0);
  EXPECT_FALSE(s.tripped());
}
