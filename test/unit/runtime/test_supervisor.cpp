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

// Issue 19 item 1: a reset is allowed only once the cause has cleared, judged on the last tick.
TEST(Supervisor, ResetBlockerNamesWhatHasNotCleared) {
  Supervisor s(cfg());
  SupervisorInput in = good(1);
  in.ref.x1 = 0.01;
  EXPECT_EQ(s.reset_blocker(in.sample, in.x, in.ref), TripReason::none);
  pmilc::hal::SensorSample old = in.sample;
  old.age_ns = 5'000'001;  // a dead link: the last sample is older than the stale window
  EXPECT_EQ(s.reset_blocker(old, in.x, in.ref), TripReason::sensor_stale);
  pmilc::hal::SensorSample fault = in.sample;
  fault.status = pmilc::hal::kSensorHeartbeatLost;
  EXPECT_EQ(s.reset_blocker(fault, in.x, in.ref), TripReason::sensor_fault);
  EXPECT_EQ(s.reset_blocker(in.sample, {0.048, 0.0}, {0.048, 0.0}), TripReason::position_limit);  // ≥ ks1 − margin1
  EXPECT_EQ(s.reset_blocker(in.sample, {0.01, 0.171}, in.ref), TripReason::velocity_limit);
  EXPECT_EQ(s.reset_blocker(in.sample, {0.01, 0.0}, {0.0305, 0.0}), TripReason::tracking_error);  // 20.5 mm > 20 mm
  EXPECT_EQ(s.reset_blocker(in.sample, {std::nan(""), 0.0}, in.ref), TripReason::sensor_non_finite);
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
  for (auto bad : {+[](SupervisorConfig& x) { x.tracking_window_ns = 0; },
                   +[](SupervisorConfig& x) { x.stuck_after_ns = 0; },
                   +[](SupervisorConfig& x) { x.valve_follow_window_ns = -1; },
                   +[](SupervisorConfig& x) { x.valve_follow_error_Pa = -1.0; },
                   +[](SupervisorConfig& x) { x.stuck_command_span_Pa = -1.0; },
                   +[](SupervisorConfig& x) { x.tracking_error_max_m = std::numeric_limits<double>::quiet_NaN(); }}) {
    c = cfg();
    bad(c);
    EXPECT_THROW(Supervisor{c}, std::invalid_argument);
  }
}

// Stuck sensor (TripReason::sensor_stuck): defaults stuck_after 50 ms, command span
// 2e4 Pa (reference span off by default; 1 mm where enabled). The interval starts at the first sample of the frozen
// value (t = 1 ms here), so "> 50 ms" first holds at t = 52 ms: exact, integer ns.
TEST(Supervisor, StuckSensorTripsWhenCommandOrReferenceMoves) {
  {  // command ramps 1 kPa per tick (span 2e4 Pa passed at t = 22): trips at 52, not at 51
    Supervisor s(cfg());
    for (std::int64_t t = 1; t <= 51; ++t) {
      auto in = good(t);
      in.law.u = 1000.0 * static_cast<double>(t);
      ASSERT_FALSE(s.step(in).newly_tripped) << t;
    }
    auto in = good(52);
    in.law.u = 52000.0;
    expect_trip(s, in, TripReason::sensor_stuck);
  }
  {  // reference moves 0.1 mm per tick, constant command (reference criterion enabled)
    SupervisorConfig c = cfg();
    c.stuck_reference_span_m = 1e-3;
    Supervisor s(c);
    for (std::int64_t t = 1; t <= 51; ++t) {
      auto in = good(t);
      in.ref.x1 = 1e-4 * static_cast<double>(t);
      in.x.x1 = in.ref.x1;
      ASSERT_FALSE(s.step(in).newly_tripped) << t;
    }
    auto in = good(52);
    in.ref.x1 = 52e-4;
    expect_trip(s, in, TripReason::sensor_stuck);
  }
}

TEST(Supervisor, StuckSensorSparesAStillMuscleAFlickeringSensorAndNoNewSamples) {
  Supervisor still(cfg());  // constant command and reference, bit-identical position for 10 s
  for (std::int64_t t = 1; t <= 10000; ++t) ASSERT_FALSE(still.step(good(t)).newly_tripped) << t;

  Supervisor open_loop(cfg());  // default: a still muscle under a constant command while the reference moves
  for (std::int64_t t = 1; t <= 1000; ++t) {
    auto in = good(t);
    in.ref.x1 = 0.005 * std::sin(0.0125 * static_cast<double>(t));
    ASSERT_FALSE(open_loop.step(in).newly_tripped) << t;
  }

  Supervisor flicker(cfg());  // moving command, but the reading changes by one 1 µm quantum every 40 ms
  for (std::int64_t t = 1; t <= 2000; ++t) {
    auto in = good(t);
    in.law.u = 1000.0 * static_cast<double>(t % 100);
    in.sample.position_m = 0.01 + 1e-6 * static_cast<double>((t / 40) % 2);
    ASSERT_FALSE(flicker.step(in).newly_tripped) << t;
  }

  SupervisorConfig c = cfg();
  c.stale_after_ns = 1'000'000'000;  // no new samples (same sequence) is sensor_stale's case, not stuck
  Supervisor frozen(c);
  for (std::int64_t t = 1; t <= 500; ++t) {
    auto in = good(t);
    in.sample.sequence = 1;
    in.law.u = 1000.0 * static_cast<double>(t);
    ASSERT_FALSE(frozen.step(in).newly_tripped) << t;
  }

  c = cfg();  // both spans 0: the detector is off
  c.stuck_command_span_Pa = 0.0;
  Supervisor off(c);
  for (std::int64_t t = 1; t <= 500; ++t) {
    auto in = good(t);
    in.law.u = 1000.0 * static_cast<double>(t);
    ASSERT_FALSE(off.step(in).newly_tripped) << t;
  }
}

// Tracking error (TripReason::tracking_error): |x1 − x_r1| > 0.02 m for > 50 ms (defaults).
TEST(Supervisor, TrackingErrorTripsAfterItsWindow) {
  Supervisor s(cfg());
  auto tick = [](std::int64_t t, double err) {
    auto in = good(t);
    in.sample.position_m += 1e-6 * static_cast<double>(t % 2);  // live sensor
    in.ref.x1 = 0.0;
    in.x.x1 = err;
    return in;
  };
  // 40 ticks out of bound, one back inside (restarts the window), then out again from t = 42.
  for (std::int64_t t = 1; t <= 40; ++t) ASSERT_FALSE(s.step(tick(t, 0.0201)).newly_tripped) << t;
  ASSERT_FALSE(s.step(tick(41, 0.0199)).newly_tripped);
  for (std::int64_t t = 42; t <= 92; ++t) ASSERT_FALSE(s.step(tick(t, -0.0201)).newly_tripped) << t;
  expect_trip(s, tick(93, -0.0201), TripReason::tracking_error);  // 51 ms > 50 ms after t = 42

  SupervisorConfig c = cfg();
  c.tracking_error_max_m = 0.0;  // off
  Supervisor off(c);
  for (std::int64_t t = 1; t <= 500; ++t) ASSERT_FALSE(off.step(tick(t, 0.04)).newly_tripped) << t;
}

// Valve not following (TripReason::valve_not_following): only with a pressure in the
// sample; |P_meas − previous command| > 1e5 Pa for > 50 ms (defaults).
TEST(Supervisor, ValveNotFollowingTripsOnlyWithAPressureReading) {
  auto tick = [](std::int64_t t, double measured_Pa, bool has) {
    auto in = good(t);  // command P = 1.8e5 + 1000 Pa every tick
    in.sample.position_m += 1e-6 * static_cast<double>(t % 2);
    in.sample.has_pressure = has;
    in.sample.pressure_Pa = measured_Pa;
    return in;
  };
  Supervisor s(cfg());
  for (std::int64_t t = 1; t <= 10; ++t) ASSERT_FALSE(s.step(tick(t, 1.81e5 + 9.9e4, true)).newly_tripped) << t;  // within 1 bar
  for (std::int64_t t = 11; t <= 61; ++t) ASSERT_FALSE(s.step(tick(t, 3.0e5, true)).newly_tripped) << t;  // 1.19 bar off
  expect_trip(s, tick(62, 3.0e5, true), TripReason::valve_not_following);  // 51 ms > 50 ms after t = 11

  Supervisor blind(cfg());  // the same readings flagged "no pressure sensor": nothing to compare
  for (std::int64_t t = 1; t <= 500; ++t) ASSERT_FALSE(blind.step(tick(t, 3.0e5, false)).newly_tripped) << t;
}

TEST(Supervisor, NewReasonsHaveStableCodesAndNames) {
  EXPECT_EQ(static_cast<int>(TripReason::sensor_stuck), 12);  // published in LCM: REASON_SENSOR_STUCK
  EXPECT_EQ(static_cast<int>(TripReason::tracking_error), 13);  // REASON_TRACKING_ERROR
  EXPECT_EQ(to_string(TripReason::sensor_stuck), "sensor-stuck");
  EXPECT_EQ(to_string(TripReason::tracking_error), "tracking-error");
  EXPECT_EQ(static_cast<int>(TripReason::valve_not_following), 14);  // REASON_VALVE_NOT_FOLLOWING
  EXPECT_EQ(to_string(TripReason::valve_not_following), "valve-not-following");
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
    in.sample.position_m += 1e-6 * static_cast<double>(t % 2);  // a live sensor (else: stuck under a moving command)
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
