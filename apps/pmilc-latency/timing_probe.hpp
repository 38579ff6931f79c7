// Per-tick timing taken from outside the daemon's loop without changing it: a Backend
// decorator notes the wake-up time the loop passes to read() (TickTiming::wake_ns), and
// the loop's TickProbe (called after the tick's work) notes the end. Lateness uses the
// loop's deadline rule (PeriodicClock: first deadline = start + period, then + period,
// skipping deadlines already passed after an overrun). Samples go to preallocated arrays:
// nothing is allocated, locked or called in the RT thread but the clock (and getrusage
// once per 1000 ticks, for the RT thread's own CPU time).
#pragma once

#include <atomic>
#include <cstdint>
#include <string_view>
#include <vector>

#include "pmilc/hal/backend.hpp"

namespace pmilc::latency {

class TimedBackend final : public hal::Backend {
 public:
  explicit TimedBackend(hal::Backend& inner) : inner_(inner) {}
  [[nodiscard]] std::string_view name() const noexcept override { return inner_.name(); }
  [[nodiscard]] hal::Lifecycle state() const noexcept override { return inner_.state(); }
  bool configure(std::string* e) override { return inner_.configure(e); }
  bool activate(std::string* e) override { return inner_.activate(e); }
  bool deactivate(std::string* e) override { return inner_.deactivate(e); }
  void close() noexcept override { inner_.close(); }
  bool read(std::int64_t now_ns, hal::SensorSample& out) noexcept override {
    if (reads_++ == 0) start_ns_ = now_ns;  // the loop's clock_.start(t0) time
    wake_ns_ = now_ns;
    return inner_.read(now_ns, out);
  }
  bool write(std::int64_t now_ns, const hal::ValveCommand& c) noexcept override { return inner_.write(now_ns, c); }
  void enter_safe_state() noexcept override { inner_.enter_safe_state(); }
  [[nodiscard]] double safe_pressure_Pa() const noexcept override { return inner_.safe_pressure_Pa(); }

  [[nodiscard]] std::int64_t start_ns() const noexcept { return start_ns_; }
  [[nodiscard]] std::int64_t wake_ns() const noexcept { return wake_ns_; }

 private:
  hal::Backend& inner_;
  std::uint64_t reads_ = 0;
  std::int64_t start_ns_ = 0;
  std::int64_t wake_ns_ = 0;
};

struct TickSamples {
  TickSamples(std::size_t capacity, std::int64_t period_ns, const TimedBackend* be)
      : lateness_ns(capacity), compute_ns(capacity), period(period_ns), backend(be) {}
  std::vector<std::int64_t> lateness_ns;  // wake − deadline [ns]
  std::vector<std::int64_t> compute_ns;   // end of the tick's work − wake [ns]
  std::size_t n = 0;                      // samples kept (≤ capacity; the rest are counted only)
  std::uint64_t ticks = 0;
  std::int64_t period;
  std::int64_t deadline = 0;
  const TimedBackend* backend;
  std::atomic<double> rt_thread_cpu_s{0.0};  // user+sys of the RT thread, updated once per 1000 ticks
  std::atomic<std::int64_t> rt_cpu_stamp_ns{0};
  std::int64_t rt_cpu_start_ns = 0;
  double rt_cpu_start_s = 0.0;
};

// The TickProbe: ctx is a TickSamples*.
void probe(std::uint64_t tick, void* ctx) noexcept;

}  // namespace pmilc::latency
