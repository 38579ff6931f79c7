#include "pmilc/supervisor/supervisor.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pmilc::supervisor {

std::string_view to_string(TripReason r) noexcept {
  switch (r) {
    case TripReason::none: return "none";
    case TripReason::position_limit: return "position-limit";
    case TripReason::velocity_limit: return "velocity-limit";
    case TripReason::barrier_breach: return "barrier-breach";
    case TripReason::sensor_non_finite: return "sensor-non-finite";
    case TripReason::sensor_out_of_range: return "sensor-out-of-range";
    case TripReason::sensor_stale: return "sensor-stale";
    case TripReason::sensor_fault: return "sensor-fault";
    case TripReason::command_out_of_range: return "command-out-of-range";
    case TripReason::command_non_finite: return "command-non-finite";
    case TripReason::overrun_run: return "overrun-run";
    case TripReason::external: return "external";
    case TripReason::sensor_stuck: return "sensor-stuck";
    case TripReason::tracking_error: return "tracking-error";
    case TripReason::valve_not_following: return "valve-not-following";
    case TripReason::valve_disabled: return "valve-disabled";
    case TripReason::setpoint_not_applied: return "setpoint-not-applied";
    case TripReason::node_not_running: return "node-not-running";
    case TripReason::sequence_implausible: return "sequence-implausible";
    case TripReason::node_restart: return "node-restart";
  }
  return "unknown";
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("supervisor: " + what);
}
}  // namespace

Supervisor::Supervisor(const SupervisorConfig& cfg) : cfg_(cfg) {
  require(cfg.ks1_m > 0 && std::isfinite(cfg.ks1_m), "ks1_m must be > 0, got " + std::to_string(cfg.ks1_m));
  require(cfg.ks2_mps > 0 && std::isfinite(cfg.ks2_mps), "ks2_mps must be > 0, got " + std::to_string(cfg.ks2_mps));
  require(cfg.margin1_m >= 0 && cfg.margin1_m < cfg.ks1_m, "margin1_m must be in [0, ks1_m), got " + std::to_string(cfg.margin1_m));
  require(cfg.margin2_mps >= 0 && cfg.margin2_mps < cfg.ks2_mps, "margin2_mps must be in [0, ks2_mps), got " + std::to_string(cfg.margin2_mps));
  require(cfg.position_min_m < cfg.position_max_m, "position_min_m must be < position_max_m");
  require(cfg.stale_after_ns > 0, "stale_after_ns must be > 0, got " + std::to_string(cfg.stale_after_ns));
  require(cfg.valve_min_Pa < cfg.valve_max_Pa, "valve_min_Pa must be < valve_max_Pa");
  require(cfg.safe_pressure_Pa >= cfg.valve_min_Pa && cfg.safe_pressure_Pa <= cfg.valve_max_Pa,
          "safe_pressure_Pa " + std::to_string(cfg.safe_pressure_Pa) + " is outside the valve range");
  require(cfg.overrun_run_limit >= 1, "overrun_run_limit must be >= 1");
  require(cfg.stuck_after_ns > 0, "stuck_after_ns must be > 0, got " + std::to_string(cfg.stuck_after_ns));
  require(cfg.stuck_command_span_Pa >= 0 && std::isfinite(cfg.stuck_command_span_Pa),
          "stuck_command_span_Pa must be >= 0, got " + std::to_string(cfg.stuck_command_span_Pa));
  require(cfg.stuck_reference_span_m >= 0 && std::isfinite(cfg.stuck_reference_span_m),
          "stuck_reference_span_m must be >= 0, got " + std::to_string(cfg.stuck_reference_span_m));
  require(cfg.tracking_error_max_m >= 0 && std::isfinite(cfg.tracking_error_max_m),
          "tracking_error_max_m must be >= 0 (0: off), got " + std::to_string(cfg.tracking_error_max_m));
  require(cfg.tracking_window_ns > 0, "tracking_window_ns must be > 0, got " + std::to_string(cfg.tracking_window_ns));
  require(cfg.valve_follow_error_Pa >= 0 && std::isfinite(cfg.valve_follow_error_Pa),
          "valve_follow_error_Pa must be >= 0 (0: off), got " + std::to_string(cfg.valve_follow_error_Pa));
  require(cfg.valve_follow_window_ns > 0,
          "valve_follow_window_ns must be > 0, got " + std::to_string(cfg.valve_follow_window_ns));
  require(cfg.history_capacity >= 1, "history_capacity must be >= 1");
  ring_.resize(cfg.history_capacity);
}

SupervisorOutput Supervisor::latch(TripReason r) noexcept {
  SupervisorOutput o;
  o.newly_tripped = state_ != SupervisorState::tripped;
  if (o.newly_tripped) {
    state_ = SupervisorState::tripped;
    reason_ = r;
    ++trips_;
  }
  o.state = state_;
  o.reason = reason_;
  o.cmd.pressure_Pa = cfg_.safe_pressure_Pa;
  o.cmd.enable = false;  // the backend/node holds its safe output
  return o;
}

void Supervisor::trip(TripReason r) noexcept { (void)latch(r); }

void Supervisor::reset() noexcept {
  state_ = SupervisorState::ok;
  reason_ = TripReason::none;
  frozen_ = false;
  have_sample_ = false;
  stuck_samples_ = 0;
  tracking_out_ = false;
  have_cmd_ = false;
  valve_out_ = false;
}

TripReason Supervisor::reset_blocker(const hal::SensorSample& s, const core::MeasuredState& x,
                                     const core::RefSample& ref) const noexcept {
  if (!std::isfinite(s.position_m) || !std::isfinite(x.x1) || !std::isfinite(x.x2)) return TripReason::sensor_non_finite;
  if (const TripReason r = sample_problem(s); r != TripReason::none) return r;
  if (s.age_ns > cfg_.stale_after_ns) return TripReason::sensor_stale;
  if (std::fabs(x.x1) >= cfg_.ks1_m - cfg_.margin1_m) return TripReason::position_limit;
  if (std::fabs(x.x2) >= cfg_.ks2_mps - cfg_.margin2_mps) return TripReason::velocity_limit;
  if (cfg_.tracking_error_max_m > 0 && !(std::fabs(x.x1 - ref.x1) <= cfg_.tracking_error_max_m)) return TripReason::tracking_error;
  return TripReason::none;
}

// Stuck sensor. Only new samples are evidence (no new sample at all is sensor_stale's case).
bool Supervisor::stuck(const SupervisorInput& in, double p_Pa) noexcept {
  const bool is_new = !have_sample_ || in.sample.sequence != last_seq_;
  if (!is_new) return false;
  const auto bits = std::bit_cast<std::uint64_t>(in.sample.position_m);
  if (stuck_samples_ == 0 || bits != stuck_bits_) {  // moved: restart the interval here
    stuck_bits_ = bits;
    stuck_samples_ = 1;
    stuck_since_ns_ = in.now_ns;
    p_lo_ = p_hi_ = p_Pa;
    r_lo_ = r_hi_ = in.ref.x1;
    return false;
  }
  ++stuck_samples_;
  if (std::isfinite(p_Pa)) {
    p_lo_ = std::fmin(p_lo_, p_Pa);
    p_hi_ = std::fmax(p_hi_, p_Pa);
  }
  r_lo_ = std::fmin(r_lo_, in.ref.x1);
  r_hi_ = std::fmax(r_hi_, in.ref.x1);
  const bool moved = (cfg_.stuck_command_span_Pa > 0 && p_hi_ - p_lo_ > cfg_.stuck_command_span_Pa) ||
                     (cfg_.stuck_reference_span_m > 0 && r_hi_ - r_lo_ > cfg_.stuck_reference_span_m);
  return moved && in.now_ns - stuck_since_ns_ > cfg_.stuck_after_ns;
}

// A window timer shared by the tracking and valve checks: true once `out` has held
// continuously for longer than window_ns.
namespace {
bool held_longer(bool out, bool& was_out, std::int64_t& since_ns, std::int64_t now_ns, std::int64_t window_ns) noexcept {
  if (!out) {
    was_out = false;
    return false;
  }
  if (!was_out) {
    was_out = true;
    since_ns = now_ns;
  }
  return now_ns - since_ns > window_ns;
}
}  // namespace

bool Supervisor::valve_lost(const SupervisorInput& in) noexcept {
  if (!(cfg_.valve_follow_error_Pa > 0) || !in.sample.has_pressure || !have_cmd_) return false;
  if (have_sample_ && in.sample.sequence == last_seq_) return false;  // old sample: no new evidence
  const bool out = !(std::fabs(in.sample.pressure_Pa - last_cmd_Pa_) <= cfg_.valve_follow_error_Pa);
  return held_longer(out, valve_out_, valve_out_since_ns_, in.now_ns, cfg_.valve_follow_window_ns);
}

bool Supervisor::tracking_lost(const SupervisorInput& in) noexcept {
  if (!(cfg_.tracking_error_max_m > 0)) return false;
  const bool out = std::fabs(in.x.x1 - in.ref.x1) > cfg_.tracking_error_max_m;
  return held_longer(out, tracking_out_, tracking_out_since_ns_, in.now_ns, cfg_.tracking_window_ns);
}

TripReason Supervisor::sample_problem(const hal::SensorSample& s) const noexcept {
  if (!std::isfinite(s.position_m)) return TripReason::sensor_non_finite;
  if (s.position_m < cfg_.position_min_m || s.position_m > cfg_.position_max_m || (s.status & hal::kSensorOutOfRange))
    return TripReason::sensor_out_of_range;
  // The node's own word, each with its reason (before the generic fault: a restarted node also times out).
  if (s.status & hal::kNodeRestart) return TripReason::node_restart;
  if (s.status & hal::kSequenceImplausible) return TripReason::sequence_implausible;
  if (s.status & hal::kNodeNotRunning) return TripReason::node_not_running;
  if (s.status & hal::kValveDisabled) return TripReason::valve_disabled;
  if (s.status & hal::kSetpointNotApplied) return TripReason::setpoint_not_applied;
  if (s.status & (hal::kSensorHeartbeatLost | hal::kNodeFault | hal::kValveRejected)) return TripReason::sensor_fault;
  return TripReason::none;
}

bool Supervisor::check_sample(const hal::SensorSample& s) noexcept {
  if (state_ == SupervisorState::tripped) return false;
  const TripReason r = sample_problem(s);
  return r != TripReason::none && latch(r).newly_tripped;
}

SupervisorOutput Supervisor::step(const SupervisorInput& in) noexcept {
  if (state_ == SupervisorState::tripped) return latch(reason_);
  const hal::SensorSample& s = in.sample;

  // Sensor sanity first: nothing downstream means anything without it (the tick pipeline runs
  // check_sample() before the estimator; repeated here for a caller of step() alone).
  if (!std::isfinite(s.position_m) || !std::isfinite(in.x.x1) || !std::isfinite(in.x.x2))
    return latch(TripReason::sensor_non_finite);
  if (const TripReason r = sample_problem(s); r != TripReason::none) return latch(r);
  // Command: P = P0 + u (3); checked below, needed here for the stuck-sensor spans.
  const double p = in.p0_Pa + in.law.u;
  if (stuck(in, p)) return latch(TripReason::sensor_stuck);
  if (valve_lost(in)) return latch(TripReason::valve_not_following);
  if (!have_sample_ || s.sequence != last_seq_) {
    have_sample_ = true;
    last_seq_ = s.sequence;
    last_new_ns_ = in.now_ns;
  }
  if (in.now_ns - last_new_ns_ > cfg_.stale_after_ns || s.age_ns > cfg_.stale_after_ns)
    return latch(TripReason::sensor_stale);

  // State constraints (9) with margin.
  if (std::fabs(in.x.x1) >= cfg_.ks1_m - cfg_.margin1_m) return latch(TripReason::position_limit);
  if (std::fabs(in.x.x2) >= cfg_.ks2_mps - cfg_.margin2_mps) return latch(TripReason::velocity_limit);
  if (tracking_lost(in)) return latch(TripReason::tracking_error);

  // Error constraints (14): the law reports its barrier margins 1 − |z|/kb.
  const bool breach = in.law.barrier_breached || !(in.law.barrier_margin1 > 0.0) || !(in.law.barrier_margin2 > 0.0);
  if (breach) {
    ++breaches_;
    if (cfg_.barrier_policy == BreachPolicy::trip) return latch(TripReason::barrier_breach);
  }

  if (in.consecutive_overruns >= cfg_.overrun_run_limit) return latch(TripReason::overrun_run);

  if (!std::isfinite(p)) return latch(TripReason::command_non_finite);
  SupervisorOutput o;
  o.cmd.enable = true;
  o.cmd.pressure_Pa = p;
  if (p < cfg_.valve_min_Pa || p > cfg_.valve_max_Pa) {
    if (cfg_.command_policy == RangePolicy::trip) return latch(TripReason::command_out_of_range);
    o.cmd.pressure_Pa = p < cfg_.valve_min_Pa ? cfg_.valve_min_Pa : cfg_.valve_max_Pa;
    o.clamped = true;
    ++clamps_;
  }
  have_cmd_ = true;
  last_cmd_Pa_ = o.cmd.pressure_Pa;  // what the valve is asked for until the next tick
  return o;
}

void Supervisor::record(const runtime::TickRecord& r) noexcept {
  if (frozen_) return;
  ring_[head_] = r;
  head_ = (head_ + 1) % ring_.size();
  if (size_ < ring_.size()) ++size_;
  if (state_ == SupervisorState::tripped) frozen_ = true;  // keep the tripping tick, then freeze
}

const runtime::TickRecord& Supervisor::history(std::size_t i) const noexcept {
  const std::size_t oldest = (head_ + ring_.size() - size_) % ring_.size();
  return ring_[(oldest + i) % ring_.size()];
}

}  // namespace pmilc::supervisor
