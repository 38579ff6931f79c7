#include "pmilc/daemon/trip_note.hpp"

#include <cstdio>

namespace pmilc::daemon {
namespace {
std::string ms(std::int64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f ms", static_cast<double>(ns) * 1e-6);
  return b;
}
}  // namespace

std::string stall_note(const runtime::TickRecord* h, std::size_t n, std::int64_t period_ns) {
  if (h == nullptr || n == 0) return "no tick history kept: stall unknown";
  std::size_t worst = 0;
  std::int32_t most_periods = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (h[i].lateness_ns > h[worst].lateness_ns) worst = i;
    if (h[i].sample_periods > most_periods) most_periods = h[i].sample_periods;
  }
  const runtime::TickRecord& w = h[worst];
  const runtime::TickRecord& last = h[n - 1];
  const std::string window = "over the " + std::to_string(n) + " ticks up to the trip";
  const std::string age = "sample age at the trip " + ms(last.sample_age_ns);
  if (w.lateness_ns <= period_ns && most_periods <= 1)
    return "no stall: max wake-up lateness " + ms(w.lateness_ns) + " " + window + " (period " + ms(period_ns) + "), " +
           age;
  return "stall: the loop woke " + ms(w.lateness_ns) + " late at trial " + std::to_string(w.trial) + " k " +
         std::to_string(w.k) + " (max " + window + ", period " + ms(period_ns) + "), up to " +
         std::to_string(most_periods) + " periods per tick, " + age;
}

}  // namespace pmilc::daemon
