#include "pmilc/pipeline/tick_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace pmilc::pipeline {

std::uint32_t estimator_max_gap_ticks(std::int64_t stale_after_ns, std::int64_t period_ns) noexcept {
  const std::int64_t gap_ticks = stale_after_ns / period_ns + 1;
  return static_cast<std::uint32_t>(std::min<std::int64_t>(gap_ticks, 1 << 30));
}

TickPipeline::TickPipeline(PipelineParts parts) : p_(std::move(parts)), N_(p_.reference.size()), trial_(p_.first_trial) {
  if (!p_.law || !p_.estimator) throw std::invalid_argument("tick pipeline: a law and an estimator are required");
  if (N_ == 0 || p_.law->memory().trial_length() != N_)
    throw std::invalid_argument("tick pipeline: the reference has " + std::to_string(N_) + " samples, the law's memory " +
                                std::to_string(p_.law->memory().trial_length()));
}

void TickPipeline::start(const hal::SensorSample& first) noexcept {
  // Bridge the sensor gaps the supervisor tolerates; a longer one has tripped sensor-stale, and the
  // estimator restarts at the next sample. The first sample is the first tick's (sim: the initial state).
  p_.estimator->set_max_gap_ticks(p_.max_gap_ticks);
  p_.estimator->reset(first.position_m);
  u_applied_ = 0.0;
}

const core::MeasuredState& TickPipeline::sense(const TickIn& in) noexcept {
  // Sanity first: a sensor trip latches before anything uses the sample (the command of this tick is
  // then the safe one). The estimator still sees the sample — it holds a repeat and rejects a
  // non-finite one itself — so the estimate, and replay of it, never depend on the trip.
  sanity_tripped_ = p_.supervisor != nullptr && p_.supervisor->check_sample(in.sample);
  // A repeat (same sequence) across a link gap is not a measurement; periods > 1: a late tick.
  const core::StateEstimate e =
      p_.estimator->update_sample(in.sample.position_m, in.sample.sequence, u_applied_, in.periods);
  x_ = {e.x1_hat, e.x2_hat};
  return x_;
}

const TickResult& TickPipeline::act(const TickIn& in) noexcept {
  TickResult& r = r_;
  const std::size_t k = k_ < N_ ? k_ : N_ - 1;  // end_trial() resets k; never past the trial
  r.k = k;
  r.trial = trial_;
  r.law_in.k = k;
  r.law_in.x = x_;
  r.law_in.ref = p_.reference[k];
  r.law = core::TickOutput{};
  p_.law->step(r.law_in, r.law);

  if (p_.supervisor) {
    supervisor::SupervisorInput si;
    si.now_ns = in.now_ns;
    si.sample = in.sample;
    si.x = x_;
    si.law = r.law;
    si.p0_Pa = p_.p0_Pa;
    si.ref = r.law_in.ref;
    si.consecutive_overruns = in.consecutive_overruns;
    r.sup = p_.supervisor->step(si);
    r.sup.newly_tripped = r.sup.newly_tripped || sanity_tripped_;
    u_applied_ = r.sup.cmd.pressure_Pa - p_.p0_Pa;
  } else {
    // No supervisor (the study): the valve gets P0 + u as the law asked (the sim's valve limits it),
    // and the estimator the law's own u (0 for a non-finite one).
    r.sup = supervisor::SupervisorOutput{};
    r.sup.cmd = hal::ValveCommand{p_.p0_Pa + r.law.u, true};
    u_applied_ = std::isfinite(r.law.u) ? r.law.u : 0.0;
  }
  r.u_applied_Pa = u_applied_;

  runtime::TickRecord& t = r.record;
  t.trial = trial_;
  t.k = static_cast<std::int32_t>(k);
  t.x_r1 = r.law_in.ref.x1;
  t.x_r2 = r.law_in.ref.x2;
  t.x1_measured = in.sample.position_m;
  t.x1 = x_.x1;
  t.x2 = x_.x2;
  t.z1 = r.law.z1;
  t.z2 = r.law.z2;
  t.u = r.law.u;
  t.u_ilc = r.law.u_ilc;
  t.u_robust = r.law.u_robust;
  t.theta_hat[0] = r.law.theta_hat(0);
  t.theta_hat[1] = r.law.theta_hat(1);
  t.valve_pressure_Pa = r.sup.cmd.pressure_Pa;
  t.barrier_margin1 = r.law.barrier_margin1;
  t.barrier_margin2 = r.law.barrier_margin2;
  t.supervisor_state = static_cast<std::int8_t>(r.sup.state);
  t.trip_reason = static_cast<std::int16_t>(r.sup.reason);
  t.sample_age_ns = in.sample.age_ns;
  t.sample_sequence = static_cast<std::int64_t>(in.sample.sequence);  // exactly update_sample's inputs (replay)
  t.sample_periods = static_cast<std::int32_t>(in.periods);
  r.last_of_trial = k + 1 == N_;
  ++k_;
  if (observer_) observer_->on_tick(r);
  return r;
}

void TickPipeline::end_trial(bool learn) noexcept {
  if (learn) p_.law->end_trial();  // O(1) pointer swap (LearningMemory::swap_trials)
  if (observer_) observer_->on_trial_end(TrialEnd{trial_, learn}, *p_.law);
  k_ = 0;
  ++trial_;
}

}  // namespace pmilc::pipeline
