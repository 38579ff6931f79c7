// The sim backend behind the HAL: lifecycle, sample protocol, alignment, determinism, faults.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "pmilc/sim/sim_backend.hpp"

using namespace pmilc;

namespace {
constexpr std::int64_t kTickNs = 1000000;

hal::ValveCommand cmd(double P) { return {P, true}; }
// A smooth, non-trivial command: P0 + 0.6e5·sin(2π·1 Hz·t).
double sine_cmd(std::uint64_t k) { return 1.8e5 + 0.6e5 * std::sin(2.0 * std::numbers::pi * 1e-3 * static_cast<double>(k)); }

sim::SimSettings noisy() {
  sim::SimSettings s;
  s.sensor.noise_std_m = 5e-5;
  s.sensor.quantisation_m = 1e-5;
  s.sensor.delay_ticks = 2;
  s.valve.lag_time_constant_s = 0.005;
  return s;
}

struct Tick {
  hal::SensorSample sample;
  sim::TrueState truth;
};

sim::SimBackend configured_active(sim::SimSettings s) {
  sim::SimBackend b(std::move(s));
  std::string err;
  EXPECT_TRUE(b.configure(&err)) << err;
  EXPECT_TRUE(b.activate(&err)) << err;
  return b;
}
}  // namespace

TEST(SimBackend, PressureIsAppliedOnlyWhileActive) {
  sim::SimBackend b(sim::SimSettings{});
  hal::SensorSample smp;
  EXPECT_FALSE(b.read(0, smp));
  EXPECT_FALSE(b.write(0, cmd(3e5)));
  std::string err;
  ASSERT_TRUE(b.configure(&err)) << err;
  EXPECT_EQ(b.state(), hal::Lifecycle::configured);
  EXPECT_TRUE(b.write(0, cmd(3e5)));  // time passes, but under the safe pressure
  EXPECT_EQ(b.true_state().applied_pressure_Pa, b.safe_pressure_Pa());
  ASSERT_TRUE(b.activate(&err));
  b.write(kTickNs, cmd(3e5));
  EXPECT_EQ(b.true_state().applied_pressure_Pa, 3e5);
  b.write(2 * kTickNs, {3e5, false});  // enable = false: safe output
  EXPECT_EQ(b.true_state().applied_pressure_Pa, b.safe_pressure_Pa());
  b.enter_safe_state();  // latched until the next activate()
  for (int k = 0; k < 5; ++k) b.write((3 + k) * kTickNs, cmd(4e5));
  EXPECT_EQ(b.true_state().applied_pressure_Pa, b.safe_pressure_Pa());
  EXPECT_FALSE(b.activate(&err));  // already active: refused with a message
  EXPECT_NE(err.find("activate"), std::string::npos);
  ASSERT_TRUE(b.deactivate(&err));
  ASSERT_TRUE(b.activate(&err));
  b.write(9 * kTickNs, cmd(4e5));
  EXPECT_EQ(b.true_state().applied_pressure_Pa, 4e5);
  ASSERT_TRUE(b.deactivate(&err));
  b.write(10 * kTickNs, cmd(5e5));
  EXPECT_EQ(b.true_state().applied_pressure_Pa, b.safe_pressure_Pa());
  b.close();
  EXPECT_FALSE(b.write(11 * kTickNs, cmd(3e5)));
  EXPECT_FALSE(b.read(11 * kTickNs, smp));
}

TEST(SimBackend, ConfigureRejectsBadSettingsWithOneLine) {
  sim::SimSettings s;
  s.faults.push_back({sim::FaultKind::spike, 10, 5, 1e-3});
  sim::SimBackend b(s);
  std::string err;
  EXPECT_FALSE(b.configure(&err));
  EXPECT_NE(err.find("fault #0 (spike)"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos);
  EXPECT_EQ(b.state(), hal::Lifecycle::unconfigured);
  s = {};
  s.safe_pressure_Pa = 7e5;
  sim::SimBackend c(s);
  EXPECT_FALSE(c.configure(&err));
  EXPECT_NE(err.find("safe_pressure_Pa"), std::string::npos);
}

TEST(SimBackend, SamplesAreSequencedStampedAndStaleWhenRepeated) {
  sim::SimBackend b = configured_active(sim::SimSettings{});
  hal::SensorSample s;
  const std::int64_t t0 = 5'000'000'000;
  ASSERT_TRUE(b.read(t0, s));
  EXPECT_EQ(s.sequence, 0u);
  EXPECT_EQ(s.status, hal::kSensorOk);
  EXPECT_EQ(s.position_m, 0.0);  // starts at the equilibrium x = 0
  b.read(t0, s);
  EXPECT_TRUE(s.status & hal::kSensorStale);  // nothing new since the last read
  b.write(t0, cmd(1.8e5));
  b.read(t0 + kTickNs, s);
  EXPECT_EQ(s.sequence, 1u);
  EXPECT_EQ(s.stamp_ns, t0 + kTickNs);
  EXPECT_EQ(s.age_ns, 0);
  EXPECT_EQ(s.status, hal::kSensorOk);
}

// sample_age_ns ≥ 0 (issue 18): a read before the sample's instant (write + one tick: the loop
// woke early) takes the sample then (age 0); later reads of the same sample age from there; a
// read after the instant ages from the instant.
TEST(SimBackend, SampleAgeIsNeverNegative) {
  sim::SimBackend b = configured_active(sim::SimSettings{});
  hal::SensorSample s;
  const std::int64_t t0 = 5'000'000'000;
  const std::int64_t early = 300'000;  // this tick woke 0.3 ms before the last one's grid point + 1 tick
  b.read(t0, s);
  b.write(t0, cmd(1.8e5));
  b.read(t0 + kTickNs - early, s);
  EXPECT_EQ(s.age_ns, 0);
  EXPECT_EQ(s.stamp_ns, t0 + kTickNs - early);
  b.read(t0 + 2 * kTickNs, s);  // the same sample again (stale): aged from when it was taken
  EXPECT_EQ(s.age_ns, kTickNs + early);
  b.write(t0 + 2 * kTickNs, cmd(1.8e5));
  b.read(t0 + 3 * kTickNs + 250'000, s);  // late wake-up: aged from the sample's instant
  EXPECT_EQ(s.age_ns, 250'000);
}

// Assumption 3: the plant knows nothing of trials. Two trials of N ticks in one go equal
// two trials with a pause between (extra reads, a 1 s gap in the caller's clock, state
// queries) — bit for bit, noise included.
TEST(SimBackend, AlignmentTrialsRunBackToBackFromWhereTheLastEnded) {
  constexpr std::uint64_t N = 1000;
  auto run = [&](bool pause) {
    sim::SimBackend b = configured_active(noisy());
    std::vector<Tick> out;
    std::int64_t now = 0;
    for (std::uint64_t k = 0; k < 2 * N; ++k) {
      if (pause && k == N) {
        hal::SensorSample dummy;
        for (int i = 0; i < 3; ++i) b.read(now, dummy);
        (void)b.true_state();
        now += 1'000'000'000;
      }
      Tick t;
      b.read(now, t.sample);
      b.write(now, cmd(sine_cmd(k % N)));
      t.truth = b.true_state();
      out.push_back(t);
      now += kTickNs;
    }
    return out;
  };
  const std::vector<Tick> a = run(false), b = run(true);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].truth.x_s_m, b[k].truth.x_s_m) << k;
    ASSERT_EQ(a[k].truth.v_mps, b[k].truth.v_mps) << k;
    ASSERT_EQ(a[k].sample.position_m, b[k].sample.position_m) << k;
    ASSERT_EQ(a[k].sample.sequence, b[k].sample.sequence) << k;
  }
  // And trial 2 did start where trial 1 ended (not at x = 0): the state moved during trial 1.
  EXPECT_GT(std::abs(a[N - 1].truth.v_mps), 1e-4);
}

TEST(SimBackend, SameSeedIdenticalSamplesDifferentSeedDifferent) {
  auto positions = [](std::uint64_t seed) {
    sim::SimSettings s = noisy();
    s.sensor.seed = seed;
    sim::SimBackend b = configured_active(s);
    std::vector<double> v;
    hal::SensorSample smp;
    for (std::uint64_t k = 0; k < 2000; ++k) {
      b.read(static_cast<std::int64_t>(k) * kTickNs, smp);
      v.push_back(smp.position_m);
      b.write(static_cast<std::int64_t>(k) * kTickNs, cmd(sine_cmd(k)));
    }
    return v;
  };
  EXPECT_EQ(positions(42), positions(42));
  const std::vector<double> a = positions(42), b = positions(43);
  int same = 0;
  for (std::size_t k = 3; k < a.size(); ++k) same += a[k] == b[k];  // first 3: the delayed initial sample
  // σ = 5 µm noise on a 10 µm grid: two independent draws land on the same grid point with
  // probability ≈ 0.4, so "different" means: far fewer matches than all 1997.
  EXPECT_LT(same, 1200);
}

// Every fault kind, on one schedule, against the run's own ground truth (no noise, no delay).
TEST(SimBackend, FaultScheduleEffects) {
  sim::SimSettings s;
  s.faults = {{sim::FaultKind::dropout, 10, 15, 0.0},      {sim::FaultKind::sensor_nan, 20, 22, 0.0},
              {sim::FaultKind::spike, 30, 33, 1e-3},       {sim::FaultKind::sensor_stuck, 40, 50, 0.0},
              {sim::FaultKind::valve_stuck, 60, 70, 0.0},  {sim::FaultKind::added_delay, 80, 90, 4.0}};
  sim::SimBackend b = configured_active(s);
  std::vector<Tick> t;  // t[k]: what the reader sees after write k, and the truth after write k
  for (std::uint64_t k = 0; k < 100; ++k) {
    b.write(static_cast<std::int64_t>(k) * kTickNs, cmd(sine_cmd(10 * k)));
    Tick x;
    x.truth = b.true_state();
    b.read(static_cast<std::int64_t>(k + 1) * kTickNs, x.sample);
    t.push_back(x);
  }
  auto in = [](std::size_t k, std::size_t lo, std::size_t hi) { return k >= lo && k < hi; };
  for (std::size_t k = 0; k < t.size(); ++k) {
    const hal::SensorSample& s_k = t[k].sample;
    if (in(k, 10, 15)) {  // dropout: the sample of tick 9, stale, sequence frozen
      EXPECT_EQ(s_k.sequence, t[9].sample.sequence) << k;
      EXPECT_TRUE(s_k.status & hal::kSensorStale) << k;
      EXPECT_EQ(s_k.position_m, t[9].sample.position_m);
      EXPECT_EQ(s_k.age_ns, static_cast<std::int64_t>(k - 9) * kTickNs);
      continue;
    }
    EXPECT_FALSE(s_k.status & hal::kSensorStale) << k;
    if (k > 0) {
      EXPECT_EQ(s_k.sequence, t[k - 1].sample.sequence + 1) << k;
    }
    if (in(k, 20, 22)) {
      EXPECT_TRUE(std::isnan(s_k.position_m)) << k;  // passes through: the supervisor must catch it
    } else if (in(k, 30, 33)) {
      EXPECT_NEAR(s_k.position_m, t[k].truth.x_m + 1e-3, 1e-15) << k;
    } else if (in(k, 40, 50)) {
      EXPECT_EQ(s_k.position_m, t[39].sample.position_m) << k;  // frozen, yet "new"
      EXPECT_NE(t[k].truth.x_m, t[39].truth.x_m);
    } else if (in(k, 80, 90)) {
      EXPECT_NEAR(s_k.position_m, t[k - 4].truth.x_m, 1e-15) << k;
    } else {
      EXPECT_NEAR(s_k.position_m, t[k].truth.x_m, 1e-15) << k;
    }
    if (in(k, 60, 70)) {
      EXPECT_EQ(t[k].truth.applied_pressure_Pa, t[59].truth.applied_pressure_Pa) << k;
      EXPECT_NE(t[k].truth.commanded_pressure_Pa, t[59].truth.commanded_pressure_Pa) << k;
    } else {
      EXPECT_EQ(t[k].truth.applied_pressure_Pa, t[k].truth.commanded_pressure_Pa) << k;
    }
  }
  // The dropout ended with the next sequence number, not a jump.
  EXPECT_EQ(t[15].sample.sequence, t[9].sample.sequence + 1);
}

TEST(SimBackend, NonFiniteCommandIsRejectedAndReported) {
  sim::SimBackend b = configured_active(sim::SimSettings{});
  EXPECT_FALSE(b.write(0, cmd(std::nan(""))));
  EXPECT_EQ(b.true_state().applied_pressure_Pa, 0.0);
  hal::SensorSample s;
  b.read(kTickNs, s);
  EXPECT_TRUE(s.status & hal::kValveRejected);
  EXPECT_TRUE(std::isfinite(s.position_m));
  EXPECT_TRUE(b.write(kTickNs, cmd(1.8e5)));
  b.read(2 * kTickNs, s);
  EXPECT_EQ(s.status, hal::kSensorOk);
}

TEST(SimBackend, PressureSensorReportsTheAppliedPressure) {
  sim::SimSettings st;
  st.sensor.pressure_sensor = true;
  sim::SimBackend b = configured_active(st);
  b.write(0, cmd(2.5e5));
  hal::SensorSample s;
  b.read(kTickNs, s);
  EXPECT_TRUE(s.has_pressure);
  EXPECT_EQ(s.pressure_Pa, 2.5e5);
}

// [plant.drift]: F, K, B of (44) are × (1 + rate·n) from the first tick of trial n + 1 on, capped at
// until_trial, and unchanged within a trial; x0 (the origin of x) keeps its construction value.
// Exact: the scaled coefficient is one product of the built one and the factor.
TEST(SimBackend, PlantDriftScalesTheParametersAtTrialStarts) {
  sim::SimSettings s;
  s.drift.ticks_per_trial = 10;
  s.drift.force_per_trial = 4e-4;
  s.drift.spring_per_trial = -4e-4;
  s.drift.damping_per_trial = 1e-3;
  s.drift.until_trial = 3;
  sim::SimBackend b = configured_active(s);
  const core::PhysicalParams p0 = b.plant()->params();
  const double x0 = b.x0_m();
  for (std::uint64_t k = 0; k < 60; ++k) {
    b.write(static_cast<std::int64_t>(k) * kTickNs, cmd(sine_cmd(k)));
    const double n = static_cast<double>(std::min<std::uint64_t>(k / 10, 3));
    const core::PhysicalParams& p = b.plant()->params();
    ASSERT_EQ(p.force.slope, p0.force.slope * (1.0 + 4e-4 * n)) << "tick " << k;
    ASSERT_EQ(p.spring_high.offset, p0.spring_high.offset * (1.0 - 4e-4 * n)) << "tick " << k;
    ASSERT_EQ(p.spring_low.slope, p0.spring_low.slope * (1.0 - 4e-4 * n)) << "tick " << k;
    ASSERT_EQ(p.damping_deflation.offset, p0.damping_deflation.offset * (1.0 + 1e-3 * n)) << "tick " << k;
    ASSERT_EQ(p.spring_threshold_Pa, p0.spring_threshold_Pa);
  }
  EXPECT_EQ(b.x0_m(), x0);
  s.drift.force_per_trial = 0.02;  // 2 % per trial: beyond what the config accepts
  sim::SimBackend bad(s);
  std::string err;
  EXPECT_FALSE(bad.configure(&err));
  EXPECT_NE(err.find("drift"), std::string::npos) << err;
}
