#include "pmilc/telemetry/convert.hpp"

#include <ctime>

namespace pmilc::telemetry {

namespace {
std::int64_t clock_us(clockid_t c) noexcept {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}
}  // namespace

std::int64_t epoch_now_us() noexcept { return clock_us(CLOCK_REALTIME); }

std::int64_t epoch_us_of_mono_us(std::int64_t mono_us) noexcept {
  const std::int64_t rt = clock_us(CLOCK_REALTIME);
  return mono_us + (rt - clock_us(CLOCK_MONOTONIC));
}

pmilc_lcm::pmilc_state_t to_lcm(const runtime::TickRecord& r) {
  pmilc_lcm::pmilc_state_t m;
  m.utime = epoch_us_of_mono_us(r.utime_us);
  m.wake_mono_us = r.utime_us;
  m.trial = r.trial;
  m.k = r.k;
  m.x_r1 = r.x_r1;
  m.x_r2 = r.x_r2;
  m.x1_measured = r.x1_measured;
  m.x1 = r.x1;
  m.x2 = r.x2;
  m.z1 = r.z1;
  m.z2 = r.z2;
  m.u = r.u;
  m.u_ilc = r.u_ilc;
  m.u_robust = r.u_robust;
  m.theta_hat[0] = r.theta_hat[0];
  m.theta_hat[1] = r.theta_hat[1];
  m.valve_pressure = r.valve_pressure_Pa;
  m.barrier_margin1 = r.barrier_margin1;
  m.barrier_margin2 = r.barrier_margin2;
  m.supervisor_state = r.supervisor_state;
  m.trip_reason = r.trip_reason;
  m.lateness_ns = r.lateness_ns;
  m.compute_ns = r.compute_ns;
  m.sample_age_ns = r.sample_age_ns;
  m.sample_sequence = r.sample_sequence;
  m.sample_periods = r.sample_periods;
  return m;
}

runtime::TickRecord from_lcm(const pmilc_lcm::pmilc_state_t& m) {
  runtime::TickRecord r;
  r.utime_us = m.wake_mono_us;
  r.trial = m.trial;
  r.k = m.k;
  r.x_r1 = m.x_r1;
  r.x_r2 = m.x_r2;
  r.x1_measured = m.x1_measured;
  r.x1 = m.x1;
  r.x2 = m.x2;
  r.z1 = m.z1;
  r.z2 = m.z2;
  r.u = m.u;
  r.u_ilc = m.u_ilc;
  r.u_robust = m.u_robust;
  r.theta_hat[0] = m.theta_hat[0];
  r.theta_hat[1] = m.theta_hat[1];
  r.valve_pressure_Pa = m.valve_pressure;
  r.barrier_margin1 = m.barrier_margin1;
  r.barrier_margin2 = m.barrier_margin2;
  r.supervisor_state = m.supervisor_state;
  r.trip_reason = m.trip_reason;
  r.lateness_ns = m.lateness_ns;
  r.compute_ns = m.compute_ns;
  r.sample_age_ns = m.sample_age_ns;
  r.sample_sequence = m.sample_sequence;
  r.sample_periods = m.sample_periods;
  return r;
}

pmilc_lcm::pmilc_event_t make_event(std::int64_t mono_us, std::int64_t trial, std::int32_t k, std::int8_t severity,
                                    std::int16_t reason, std::string text, const runtime::TickRecord* history,
                                    std::size_t history_size) {
  pmilc_lcm::pmilc_event_t e;
  e.utime = epoch_us_of_mono_us(mono_us);
  e.mono_us = mono_us;
  e.trial = trial;
  e.k = k;
  e.severity = severity;
  e.reason = reason;
  e.text = std::move(text);
  e.states.reserve(history_size);
  for (std::size_t i = 0; i < history_size; ++i) e.states.push_back(to_lcm(history[i]));
  e.n_states = static_cast<std::int32_t>(e.states.size());
  return e;
}

}  // namespace pmilc::telemetry
