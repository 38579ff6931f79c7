// Real-time contract: stepping the sim backend (every stage and a fault schedule enabled)
// allocates nothing. Also reports the simulated ticks per second.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "pmilc/sim/sim_backend.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc;

namespace {
double ticks_per_second(sim::SimSettings s, std::uint64_t n, std::uint64_t* allocations, int* substeps) {
  sim::SimBackend b(std::move(s));
  std::string err;
  EXPECT_TRUE(b.configure(&err)) << err;
  EXPECT_TRUE(b.activate(&err)) << err;
  *substeps = b.plant()->substeps_per_tick();
  hal::SensorSample smp;
  double sink = 0.0;
  const pmilc::test::AllocationScope scope;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t k = 0; k < n; ++k) {
    const auto now = static_cast<std::int64_t>(k) * 1000000;
    b.read(now, smp);
    sink += smp.position_m;
    b.write(now, {1.8e5 + 1e5 * std::sin(6.283185307179586e-3 * static_cast<double>(k % 1000)), true});
  }
  const auto t1 = std::chrono::steady_clock::now();
  *allocations = scope.allocations();
  if (std::isnan(sink)) std::printf("(NaN samples were injected)\n");  // keeps `sink` observable
  return static_cast<double>(n) / std::chrono::duration<double>(t1 - t0).count();
}
sim::SimSettings everything_on() {
  sim::SimSettings s;
  s.valve.lag_time_constant_s = 0.005;
  s.valve.rate_limit_Pa_per_s = 5e6;
  s.valve.dead_time_ticks = 3;
  s.sensor.noise_std_m = 5e-5;
  s.sensor.quantisation_m = 1e-5;
  s.sensor.delay_ticks = 2;
  s.sensor.pressure_sensor = true;
  s.sensor.pressure_noise_std_Pa = 200.0;
  s.faults = {{sim::FaultKind::dropout, 1000, 1010, 0.0},   {sim::FaultKind::sensor_nan, 2000, 2003, 0.0},
              {sim::FaultKind::spike, 3000, 3005, 1e-3},    {sim::FaultKind::sensor_stuck, 4000, 4100, 0.0},
              {sim::FaultKind::valve_stuck, 5000, 5100, 0.0}, {sim::FaultKind::added_delay, 6000, 7000, 20.0}};
  return s;
}
}  // namespace

TEST(SimAlloc, HundredThousandTicksAllocateNothing) {
  std::uint64_t allocs = 0;
  int S = 0;
  const double rate = ticks_per_second(everything_on(), 100000, &allocs, &S);
  EXPECT_EQ(allocs, 0u);
  std::printf("[measure] 49 N, S = %d, all stages + faults: %.3g simulated ticks/s\n", S, rate);
  RecordProperty("ticks_per_second_49N", std::to_string(rate));
  sim::SimSettings light = everything_on();
  light.plant.mass_override_kg = 0.1;
  const double rate2 = ticks_per_second(light, 100000, &allocs, &S);
  EXPECT_EQ(allocs, 0u);
  std::printf("[measure] 0.1 kg, S = %d: %.3g simulated ticks/s\n", S, rate2);
}
