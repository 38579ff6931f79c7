#include <gtest/gtest.h>

#include "pmilc/runtime/periodic_clock.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::runtime;

TEST(OverrunCounter, CountsOverrunsAndConsecutiveRuns) {
  OverrunCounter c;
  const std::int64_t P = 1'000'000;
  // end times relative to deadline 0: within period, over, over, over, within, over.
  const std::int64_t ends[] = {900'000, 1'000'001, 2'500'000, 1'200'000, 1'000'000, 3'000'000};
  const bool expect_overrun[] = {false, true, true, true, false, true};
  const std::uint32_t expect_run[] = {0, 1, 2, 3, 0, 1};
  for (int i = 0; i < 6; ++i) {
    TickTiming t;
    t.deadline_ns = 0;
    t.end_ns = ends[i];
    c.account(t, P);
    EXPECT_EQ(t.overrun, expect_overrun[i]) << i;
    EXPECT_EQ(c.consecutive(), expect_run[i]) << i;
  }
  EXPECT_EQ(c.overruns(), 4u);
  EXPECT_EQ(c.longest_run(), 3u);
}

TEST(PeriodicClock, DeadlinesAreAbsoluteAndSkipAfterOverrun) {
  PeriodicClock clk(1'000'000);
  clk.start(10'000'000);
  EXPECT_EQ(clk.next_deadline_ns(), 11'000'000);
  TickTiming t;
  t.deadline_ns = 11'000'000;
  t.wake_ns = 11'000'100;
  t.end_ns = 11'300'000;  // 0.3 ms of work: fine
  clk.finish(t);
  EXPECT_FALSE(t.overrun);
  EXPECT_EQ(t.compute_ns, 299'900);
  EXPECT_EQ(clk.next_deadline_ns(), 12'000'000);  // grid kept, no drift from wake lateness
  t.deadline_ns = 12'000'000;
  t.wake_ns = 12'000'000;
  t.end_ns = 14'500'000;  // 2.5 ms: deadlines 13 and 14 ms already passed
  clk.finish(t);
  EXPECT_TRUE(t.overrun);
  EXPECT_EQ(clk.next_deadline_ns(), 15'000'000);
  EXPECT_EQ(clk.missed(), 2u);
  EXPECT_EQ(clk.overruns().consecutive(), 1u);
}

// Real sleeps: 200 ticks of 1 ms. The machine is shared (2 cores, other builds), so
// only robust properties are asserted: never woken before the deadline (POSIX
// guarantees TIMER_ABSTIME sleeps do not return early), and the total elapsed time
// follows the absolute grid (≥ 200 ms, and < 400 ms even on a loaded machine
// because sleep lateness does not accumulate on absolute deadlines).
TEST(PeriodicClock, RealSleepsFollowAbsoluteGrid) {
  PeriodicClock clk(1'000'000);
  const std::int64_t t0 = monotonic_now_ns();
  clk.start(t0);
  std::int64_t min_late = INT64_MAX, max_late = 0;
  pmilc::test::AllocationScope scope;
  for (int i = 0; i < 200; ++i) {
    TickTiming t = clk.wait();
    min_late = std::min(min_late, t.lateness_ns);
    max_late = std::max(max_late, t.lateness_ns);
    clk.finish(t);
  }
  const std::uint64_t allocs = scope.allocations();
  const std::int64_t elapsed = monotonic_now_ns() - t0;
  EXPECT_GE(min_late, 0);
  EXPECT_GE(elapsed, 200'000'000);
  // The grid: 200 periods plus those skipped after overruns, plus one wake-up's lateness at most (relative
  // sleeps would add every tick's). A fixed "< 400 ms" measured the host: 786 ms under stress-ng beside
  // 6 builds (issue 17), a stall the grid skipped; 200 ms of slack for the time after the last wake.
  const std::int64_t grid_ns = (200 + static_cast<std::int64_t>(clk.missed())) * 1'000'000;
  EXPECT_LT(elapsed, grid_ns + max_late + 200'000'000) << "missed " << clk.missed() << ", max lateness " << max_late;
  EXPECT_EQ(allocs, 0u);
}

TEST(PeriodicClock, RejectsNonPositivePeriod) {
  EXPECT_THROW(PeriodicClock(0), std::invalid_argument);
}
