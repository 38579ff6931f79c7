#include "pmilc/runtime/periodic_clock.hpp"

#include <algorithm>
#include <cerrno>
#include <ctime>
#include <stdexcept>
#include <string>

namespace pmilc::runtime {
namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;
timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}
}  // namespace

std::int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void OverrunCounter::account(TickTiming& t, std::int64_t period_ns) noexcept {
  t.overrun = t.end_ns > t.deadline_ns + period_ns;
  if (t.overrun) {
    ++overruns_;
    ++consecutive_;
    longest_ = std::max(longest_, consecutive_);
  } else {
    consecutive_ = 0;
  }
}

PeriodicClock::PeriodicClock(std::int64_t period_ns) : period_(period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("PeriodicClock period must be > 0 ns, got " + std::to_string(period_ns));
}

void PeriodicClock::start(std::int64_t start_ns) noexcept {
  deadline_ = start_ns + period_;
  counter_.reset();
  missed_ = 0;
}

TickTiming PeriodicClock::wait() noexcept {
  const timespec ts = to_timespec(deadline_);
  // EINTR (a signal) just means sleep again until the same absolute deadline.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  TickTiming t;
  t.deadline_ns = deadline_;
  t.wake_ns = monotonic_now_ns();
  t.lateness_ns = t.wake_ns - t.deadline_ns;
  return t;
}

void PeriodicClock::finish(TickTiming& t) noexcept {
  if (t.end_ns == 0) t.end_ns = monotonic_now_ns();
  t.compute_ns = t.end_ns - t.wake_ns;
  counter_.account(t, period_);
  deadline_ = t.deadline_ns + period_;
  if (t.end_ns > deadline_) {  // skip the deadlines already behind us
    const std::int64_t behind = (t.end_ns - deadline_) / period_ + 1;
    deadline_ += behind * period_;
    missed_ += static_cast<std::uint64_t>(behind);
  }
}

}  // namespace pmilc::runtime
