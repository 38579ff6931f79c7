#include "timing_probe.hpp"

#include <sys/resource.h>

#include "pmilc/runtime/periodic_clock.hpp"

namespace pmilc::latency {

namespace {
double thread_cpu_s() noexcept {
  rusage ru{};
  getrusage(RUSAGE_THREAD, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}
}  // namespace

void probe(std::uint64_t tick, void* ctx) noexcept {
  auto& s = *static_cast<TickSamples*>(ctx);
  const std::int64_t end = runtime::monotonic_now_ns();
  const std::int64_t wake = s.backend->wake_ns();
  if (tick == 0) s.deadline = s.backend->start_ns() + s.period;  // PeriodicClock::start
  if (s.n < s.lateness_ns.size()) {
    s.lateness_ns[s.n] = wake - s.deadline;
    s.compute_ns[s.n] = end - wake;
    ++s.n;
  }
  ++s.ticks;
  // PeriodicClock::finish: next deadline, skipping those already behind us.
  s.deadline += s.period;
  if (end > s.deadline) s.deadline += ((end - s.deadline) / s.period + 1) * s.period;
  if (tick == 0) {
    s.rt_cpu_start_s = thread_cpu_s();
    s.rt_cpu_start_ns = end;
  } else if (tick % 1000 == 0) {
    s.rt_thread_cpu_s.store(thread_cpu_s() - s.rt_cpu_start_s, std::memory_order_relaxed);
    s.rt_cpu_stamp_ns.store(end - s.rt_cpu_start_ns, std::memory_order_relaxed);
  }
}

}  // namespace pmilc::latency
