#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "pmilc/runtime/latency_histogram.hpp"
#include "test_support/alloc_counter.hpp"

using pmilc::runtime::LatencyHistogram;

// Exact quantile by the same rank definition: the ceil(q·n)-th smallest sample.
static std::int64_t exact_quantile(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  rank = std::max<std::size_t>(rank, 1);
  return v[rank - 1];
}

TEST(LatencyHistogram, HandComputedSmallCase) {
  LatencyHistogram h(10, 100);  // 10 ns bins
  for (std::int64_t v : {5, 15, 25, 35, 45, 55, 65, 75, 85, 95}) h.record(v);
  // p50: rank 5 → sample 45 lies in bin [40,50) → upper edge 50.
  EXPECT_EQ(h.p50(), 50);
  // p99: rank ceil(9.9)=10 → 95 in [90,100) → 100.
  EXPECT_EQ(h.p99(), 100);
  EXPECT_EQ(h.max(), 95);
  EXPECT_EQ(h.min(), 5);
  EXPECT_EQ(h.count(), 10u);
}

TEST(LatencyHistogram, QuantilesWithinOneBinOfExact) {
  LatencyHistogram h(1000, 5000);  // 1 µs bins up to 5 ms
  std::mt19937_64 rng(42);
  std::lognormal_distribution<double> d(std::log(20000.0), 0.8);  // ~20 µs typical lateness
  std::vector<std::int64_t> v;
  for (int i = 0; i < 200000; ++i) {
    const auto x = static_cast<std::int64_t>(d(rng));
    v.push_back(x);
    h.record(x);
  }
  for (double q : {0.5, 0.99, 0.999}) {
    const std::int64_t ex = exact_quantile(v, q);
    const std::int64_t got = h.quantile(q);
    if (ex < 5'000'000) {
      // The histogram answers the upper edge of the bin holding the exact quantile:
      // ex < got ≤ ex + bin width.
      EXPECT_GT(got, ex) << "q=" << q;
      EXPECT_LE(got, ex + h.bin_width_ns()) << "q=" << q;
    }
  }
  EXPECT_EQ(h.max(), *std::max_element(v.begin(), v.end()));
}

TEST(LatencyHistogram, OverflowReportsMaxAndNegativesCountLow) {
  LatencyHistogram h(1000, 10);  // covers [0, 10 µs)
  h.record(-500);                // a wake-up before the deadline (clock granularity)
  h.record(50'000'000);          // 50 ms: overflow
  EXPECT_EQ(h.quantile(1.0), 50'000'000);
  EXPECT_EQ(h.quantile(0.5), 1000);
  EXPECT_EQ(h.min(), -500);
  h.clear();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.p99(), 0);
}

TEST(LatencyHistogram, RecordAllocatesNothing) {
  LatencyHistogram h;
  pmilc::test::AllocationScope scope;
  for (int i = 0; i < 100000; ++i) h.record(i * 37 % 3'000'000);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(LatencyHistogram, RejectsBadShape) {
  EXPECT_THROW(LatencyHistogram(0, 10), std::invalid_argument);
  EXPECT_THROW(LatencyHistogram(10, 0), std::invalid_argument);
}
