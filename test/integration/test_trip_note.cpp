// stall_note (src/daemon/trip_note.cpp): a trip event names the stall behind it from the
// supervisor's kept ticks — the late tick with its trial/k and lateness, the periods spanned,
// the trip tick's sample age — or says there was none. Inputs are hand-made tick records.
#include <gtest/gtest.h>

#include <vector>

#include "pmilc/daemon/trip_note.hpp"

namespace {
using pmilc::daemon::stall_note;
using pmilc::runtime::TickRecord;

std::vector<TickRecord> ticks(int n) {
  std::vector<TickRecord> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    v[static_cast<std::size_t>(i)].trial = 2;
    v[static_cast<std::size_t>(i)].k = 380 + i;
    v[static_cast<std::size_t>(i)].lateness_ns = 40'000;  // 40 µs: on time at 1 ms
    v[static_cast<std::size_t>(i)].sample_age_ns = 300'000;
  }
  return v;
}
}  // namespace

TEST(TripNote, NamesTheLatestWakeUpWithItsTickAndTheSampleAge) {
  auto h = ticks(12);
  h[7].lateness_ns = 6'200'000;  // the stall: 6.2 ms late at k 387
  h[8].sample_periods = 7;
  h.back().sample_age_ns = 5'100'000;
  const std::string s = stall_note(h.data(), h.size(), 1'000'000);
  EXPECT_EQ(s, "stall: the loop woke 6.200 ms late at trial 2 k 387 (max over the 12 ticks up to the trip, period 1.000 ms), "
               "up to 7 periods per tick, sample age at the trip 5.100 ms");
}

TEST(TripNote, NoStallWhenEveryTickWokeWithinAPeriod) {
  auto h = ticks(5);
  h[2].lateness_ns = 999'000;  // late but within the period: not a stall
  const std::string s = stall_note(h.data(), h.size(), 1'000'000);
  EXPECT_EQ(s, "no stall: max wake-up lateness 0.999 ms over the 5 ticks up to the trip (period 1.000 ms), "
               "sample age at the trip 0.300 ms");
}

TEST(TripNote, ASpannedPeriodAloneIsAStall) {
  auto h = ticks(3);
  h[1].sample_periods = 3;  // the hw loop counted skipped periods with an on-time wake-up
  EXPECT_EQ(stall_note(h.data(), h.size(), 1'000'000).rfind("stall: ", 0), 0u);
}

TEST(TripNote, EmptyHistory) {
  EXPECT_EQ(stall_note(nullptr, 0, 1'000'000), "no tick history kept: stall unknown");
}
