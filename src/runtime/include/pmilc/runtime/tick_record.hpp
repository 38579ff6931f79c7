// One tick's state as it leaves the loop: trivially copyable, fixed size, so it can go
// through the SPSC telemetry ring and the supervisor's history ring by plain copy.
// Field-for-field the LCM type pmilc_lcm.pmilc_state_t (see src/telemetry/lcmtypes), but for its
// Unix-epoch utime, which the non-RT publisher derives from utime_us.
#pragma once

#include <cstdint>
#include <type_traits>

namespace pmilc::runtime {

struct TickRecord {
  std::int64_t utime_us = 0;     // CLOCK_MONOTONIC at the tick's wake-up [µs] (pmilc_state_t.wake_mono_us;
                                 // its utime is Unix epoch, converted at publish: telemetry::to_lcm)
  std::int64_t trial = 0;        // trial index i
  std::int32_t k = 0;            // phase index 0..N−1
  double x_r1 = 0.0;             // reference position [m]
  double x_r2 = 0.0;             // reference velocity [m/s]
  double x1_measured = 0.0;      // sensor position [m]
  double x1 = 0.0;               // estimated position [m]
  double x2 = 0.0;               // estimated velocity [m/s]
  double z1 = 0.0;               // x1 − x_r1 [m]
  double z2 = 0.0;               // x2 − σ [m/s]
  double u = 0.0;                // u = P − P0 [Pa], (16)
  double u_ilc = 0.0;            // (16b) [Pa]
  double u_robust = 0.0;         // (16a) [Pa]
  double theta_hat[2] = {0.0, 0.0};  // θ̂ (16c)
  double valve_pressure_Pa = 0.0;    // P actually commanded after the supervisor [Pa]
  double barrier_margin1 = 1.0;  // 1 − |z1|/kb1
  double barrier_margin2 = 1.0;  // 1 − |z2|/kb2
  std::int8_t supervisor_state = 0;  // pmilc_state_t::SUPERVISOR_* (0 ok, 1 tripped)
  std::int16_t trip_reason = 0;      // supervisor::TripReason code
  std::int64_t lateness_ns = 0;  // wake-up lateness [ns]
  std::int64_t compute_ns = 0;   // compute time of the previous tick [ns]
  std::int64_t sample_age_ns = 0;  // sensor sample age at read [ns]
  // What the estimator got besides x1_measured (update_sample), for pmilc-replay --verify:
  std::int64_t sample_sequence = 0;  // the sample's sequence number (same as the last tick's: a repeat) [1]
  std::int32_t sample_periods = 1;   // control periods this tick spans (≥ 1; 1 on the sim) [1]
};

static_assert(std::is_trivially_copyable_v<TickRecord>);

}  // namespace pmilc::runtime
