// One trial's summary as the daemon hands it from the RT thread to the telemetry worker (by value
// through an SPSC ring): the metrics of the one accumulator (pipeline/trial_metrics.hpp, the same
// as the study's) on the state the law saw, plus the loop's timing and learning bookkeeping.
#pragma once

#include <cstdint>
#include <type_traits>

#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/pipeline/trial_metrics.hpp"

namespace pmilc::daemon {

struct TrialStats : pipeline::TrialMetrics {
  std::int64_t utime_us = 0;        // CLOCK_MONOTONIC at the trial's end [µs]
  std::int64_t trial = 0;           // 1-based trial index i
  double dt_s = 0.0;
  std::int64_t overruns = 0;        // overruns in this trial
  std::int64_t lateness_p50_ns = 0, lateness_p99_ns = 0, lateness_max_ns = 0;
  std::int64_t compute_max_ns = 0;
  bool learned = false;             // buffers swapped at the end (false: paused or tripped)
  bool tripped = false;             // the supervisor was tripped at the end of the trial
  pipeline::TrialReport theta;      // [controller.theta]: the θ̂ the next trial runs with (has_theta false: off)
};
static_assert(std::is_trivially_copyable_v<TrialStats>);

}  // namespace pmilc::daemon
