// Sensor: quantisation grid, noise statistics, exact delay, determinism of the seeded noise.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pmilc/sim/rng.hpp"
#include "pmilc/sim/sensor.hpp"

using namespace pmilc::sim;

namespace {
constexpr double kX0 = 0.0373758;  // any offset: the sensor only subtracts it
}

// Quantisation acts on the absolute x_s: reported + x0 lies on the grid q·ℤ, and the error is ≤ q/2.
TEST(SimSensor, QuantisesAbsolutePositionToItsStep) {
  SensorSettings s;
  s.quantisation_m = 1e-4;
  Sensor sensor(s, kX0, 0, kX0, 0.0);
  for (int k = 0; k < 1000; ++k) {
    const double xs = kX0 + 3.1e-6 * k;
    const double rep = sensor.sample(xs, 0.0, 0).position_m;
    const double steps = (rep + kX0) / s.quantisation_m;
    ASSERT_NEAR(steps, std::round(steps), 1e-9);  // on the grid, up to rounding of x0 subtraction
    ASSERT_LE(std::abs(rep + kX0 - xs), 0.5 * s.quantisation_m * (1.0 + 1e-9));
  }
}

// N = 200 000 draws, σ = 1e-4 m: the sample mean has standard error σ/√N = 2.2e-7 m, the sample
// std a standard error ≈ σ/√(2N) = 1.6e-7 m. 5 standard errors: false-failure odds < 1e-6 (and
// the seed is fixed, so the test is deterministic anyway).
TEST(SimSensor, GaussianNoiseHasTheConfiguredMeanAndStd) {
  SensorSettings s;
  s.noise_std_m = 1e-4;
  s.seed = 12345;
  Sensor sensor(s, 0.0, 0, 0.0, 0.0);
  constexpr int N = 200000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  for (int k = 0; k < N; ++k) {
    const double e = sensor.sample(0.0, 0.0, 0).position_m;
    sum += e;
    sum2 += e * e;
    sum4 += e * e * e * e;
  }
  const double mean = sum / N, var = sum2 / N - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 * 1e-4 / std::sqrt(N));
  EXPECT_NEAR(std::sqrt(var), 1e-4, 5.0 * 1e-4 / std::sqrt(2.0 * N));
  // Gaussian, not just any distribution with that std: kurtosis 3 (standard error √(24/N) ≈ 0.011).
  EXPECT_NEAR(sum4 / N / (var * var), 3.0, 5.0 * std::sqrt(24.0 / N));
}

TEST(SimSensor, DelayIsExactInTicks) {
  SensorSettings s;
  s.delay_ticks = 5;
  Sensor sensor(s, kX0, 3, kX0, 0.0);
  std::vector<double> truth;
  for (int k = 0; k < 40; ++k) {
    const double xs = kX0 + 1e-3 * k;
    truth.push_back(xs - kX0);
    const double rep = sensor.sample(xs, 0.0, k >= 20 ? 3u : 0u).position_m;
    const int d = k >= 20 ? 8 : 5;  // base delay plus an added-delay fault from tick 20
    const double expect = k >= d ? truth[static_cast<std::size_t>(k - d)] : 0.0;  // before: the initial x = 0
    ASSERT_NEAR(rep, expect, 1e-15) << "tick " << k;
  }
}

TEST(SimSensor, SameSeedSameSequenceDifferentSeedDifferent) {
  auto seq = [](std::uint64_t seed) {
    SensorSettings s;
    s.noise_std_m = 1e-4;
    s.seed = seed;
    s.pressure_sensor = true;
    s.pressure_noise_std_Pa = 100.0;
    Sensor sensor(s, 0.0, 0, 0.0, 1.8e5);
    std::vector<double> v;
    for (int k = 0; k < 1000; ++k) {
      const Measurement m = sensor.sample(0.0, 1.8e5, 0);
      v.push_back(m.position_m);
      v.push_back(m.pressure_Pa);
    }
    return v;
  };
  EXPECT_EQ(seq(1), seq(1));  // bit-identical
  const std::vector<double> a = seq(1), b = seq(2);
  int same = 0;
  for (std::size_t k = 0; k < a.size(); ++k) same += a[k] == b[k];
  EXPECT_EQ(same, 0);
}

// mt19937_64 is specified by the standard: its 10000th output from the default seed is
// 9981545732273789042 (C++ standard [rand.predef]). Our Box–Muller is then fully determined;
// pin its first value from seed 5489 against the formula computed here independently.
TEST(SimSensor, BoxMullerIsBuiltOnTheStandardisedEngine) {
  std::mt19937_64 e(5489);
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ull);
  std::mt19937_64 f(5489);
  const double u1 = (static_cast<double>(f() >> 11) + 0.5) / 9007199254740992.0;
  const double u2 = (static_cast<double>(f() >> 11) + 0.5) / 9007199254740992.0;
  GaussianRng g(5489);
  EXPECT_EQ(g.standard_normal(), std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2));
  EXPECT_EQ(g.standard_normal(), std::sqrt(-2.0 * std::log(u1)) * std::sin(2.0 * std::numbers::pi * u2));
}
