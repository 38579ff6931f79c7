#include "pmilc/hw/hw_backend.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <exception>
#include <string_view>

#include "pmilc/hw/calibration.hpp"

namespace pmilc::hw {
namespace {

std::int64_t mono_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool set_error(std::string* error, const std::string& what) {
  if (error) *error = what;
  return false;
}

}  // namespace

std::string summary(const HwCounters& c) {
  std::string out = "hw link:";
  // append() one piece at a time: gcc 12's -Wrestrict misfires on chained operator+ here.
  const auto kv = [&out](std::string_view key, std::uint64_t v) {
    out.append(" ").append(key).append("=").append(std::to_string(v));
  };
  kv("samples", c.samples);
  kv("heartbeats", c.heartbeats);
  for (std::size_t r = 1; r < kRejectKinds; ++r) {
    const auto why = static_cast<Reject>(r);  // sequence_gap: the gap events (no rejection since #7)
    kv(to_string(why), why == Reject::sequence_gap ? c.sequence_gaps : c.rejected[r]);
  }
  kv("frames_missed", c.frames_missed);
  kv("sequence_restarts", c.sequence_restarts);
  kv("link_errors", c.link_errors);
  kv("reads_no_new", c.reads_no_new);
  kv("reads_too_old", c.reads_too_old);
  kv("reads_heartbeat_lost", c.reads_heartbeat_lost);
  kv("tx_frames", c.tx_frames);
  kv("tx_failures", c.tx_failures);
  kv("reconnects", c.reconnects);
  kv("frames_too_old", c.frames_too_old);
  kv("valve_disabled", c.valve_disabled);
  kv("setpoint_not_applied", c.setpoint_not_applied);
  kv("node_not_running", c.node_not_running);
  kv("implausible_strides", c.implausible_strides);
  return out;
}

HwBackend::HwBackend(HwSettings s) : s_(std::move(s)) {}
HwBackend::HwBackend(HwSettings s, std::unique_ptr<FrameTransport> transport)
    : s_(std::move(s)), t_(std::move(transport)) {}
HwBackend::~HwBackend() { close(); }

bool HwBackend::configure(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::unconfigured) return set_error(error, "hw: configure(): backend is not unconfigured");
  if (const std::string bad = validate(s_); !bad.empty()) return set_error(error, "hw: " + bad);
  try {
    if (!t_) {
      t_ = open_transport(s_.transport);
      if (s_.transport.link.rfind("unix:", 0) == 0) relinker_ = std::make_unique<Relinker>(s_.transport);
    }
  } catch (const std::exception& e) {
    return set_error(error, e.what());
  }
  rx_seq_.reset();
  last_heartbeat_ns_ = mono_now_ns();  // the heartbeat timeout counts from here
  // Do not report configured before the node has spoken: the first read must have a sample.
  const std::int64_t deadline = mono_now_ns() + s_.startup_timeout_ns;
  const std::atomic<bool>* cancel = s_.transport.cancel;
  while ((!have_sample_ || node_state_ == 0) && mono_now_ns() < deadline && t_->up()) {  // INIT is not running
    if (cancel && cancel->load(std::memory_order_relaxed))  // a stop: nothing sent, not even the safe setpoint
      return set_error(error, "hw: stopped during the wait for the node's first sample");
    t_->wait_readable(10'000'000);
    drain();
  }
  pending_ &= ~static_cast<std::uint32_t>(hal::kNodeNotRunning);  // an INIT before the wait ended is history
  // Continue the node's setpoint SEQ (its echo: the last one it accepted, maybe from a previous
  // host run): a restart at 0 could be 1..127 behind it, kSeqRestartRun − 1 setpoints sequence_old.
  if (have_sample_) tx_seq_ = static_cast<std::uint8_t>(c_.last_seq_echo + 1);
  send_safe();
  if (!have_sample_) {
    return set_error(error, "hw: no SENSOR frame from the I/O node within " +
                                std::to_string(static_cast<double>(s_.startup_timeout_ns) * 1e-9) + " s on " +
                                s_.transport.link);
  }
  // Until the first heartbeat, the timeout counts from the node's first sign of life (its
  // first sample), not from when configure() started waiting for it.
  if (c_.heartbeats == 0) last_heartbeat_ns_ = newest_.stamp_ns;
  new_since_read_ = true;
  lifecycle_ = hal::Lifecycle::configured;
  return true;
}

bool HwBackend::activate(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::configured && lifecycle_ != hal::Lifecycle::inactive)
    return set_error(error, std::string("hw: activate(): not allowed from ") + std::string(hal::to_string(lifecycle_)));
  safe_latched_ = false;
  lifecycle_ = hal::Lifecycle::active;
  return true;
}

bool HwBackend::deactivate(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::active) return set_error(error, "hw: deactivate(): backend is not active");
  lifecycle_ = hal::Lifecycle::inactive;
  send_safe();
  return true;
}

void HwBackend::close() noexcept {
  if (lifecycle_ == hal::Lifecycle::closed) return;
  if (t_) send_safe();
  relinker_.reset();
  t_.reset();
  lifecycle_ = hal::Lifecycle::closed;
}

void HwBackend::enter_safe_state() noexcept {
  safe_latched_ = true;
  if (t_) send_safe();
}

void HwBackend::drain() noexcept {
  Frame f;
  std::int64_t rx_ns = 0;
  for (std::size_t i = 0; i < s_.max_frames_per_read && t_->receive(f, &rx_ns); ++i) {
    Decoded d;
    const Reject r = decode(f, d, rx_seq_);
    if (r != Reject::none) {
      ++c_.rejected[static_cast<std::size_t>(r)];
      pending_ |= r == Reject::sequence_old ? hal::kSensorSequenceGap : hal::kSensorMalformed;
      continue;
    }
    if (d.seq_missed > 0 || d.seq_restart) {  // accepted, but frames were lost, late or the node restarted
      c_.sequence_gaps += d.seq_missed > 0 ? 1u : 0u;
      c_.frames_missed += d.seq_missed;
      c_.sequence_restarts += d.seq_restart ? 1u : 0u;
      pending_ |= hal::kSensorSequenceGap | (d.seq_restart ? hal::kNodeRestart : 0u);
    }
    const std::int64_t now = rx_ns > 0 ? rx_ns : mono_now_ns();  // receive time of this frame
    // Received longer ago than the stale window (the host was stopped, e.g. SIGSTOP, while the node went
    // on): no measurement of now. Dropped, never the newest sample (issue 19 item 10); its SEQ counted.
    if (rx_ns > 0 && mono_now_ns() - rx_ns > s_.max_sample_age_ns) {
      ++c_.frames_too_old;
      continue;
    }
    if (d.kind == MessageKind::heartbeat) {
      ++c_.heartbeats;
      last_heartbeat_ns_ = now;
      node_state_ = d.heartbeat.node_state;
      if (c_.heartbeats > 1 && d.heartbeat.uptime_ms < last_uptime_ms_) pending_ |= hal::kNodeRestart;  // it rebooted
      last_uptime_ms_ = d.heartbeat.uptime_ms;
      node_state_fault_ = node_state_ == 3;  // FAULT (latched on the node)
      // INIT is never running; READY (valve disabled) is not, once the host has commanded a while.
      if (node_state_ == 0 || (node_state_ != 2 && commanding_since_ns_ != 0 && now - commanding_since_ns_ > s_.node_response_ns)) {
        pending_ |= hal::kNodeNotRunning;
        ++c_.node_not_running;
      }
      continue;
    }
    if (d.kind != MessageKind::sensor) continue;  // a VALVE_SETPOINT echoed back: not for us
    const SensorFrame& sf = d.sensor;
    // A stride of k frames takes ≈ k node periods; under half of that (plus two periods of jitter) the
    // node cannot have sent them: a corrupted or foreign SEQ, not lost frames.
    if (d.seq_missed >= 2 && last_sensor_rx_ns_ > 0 &&
        (static_cast<std::int64_t>(d.seq_missed) + 1) * s_.node_period_ns > 2 * (now - last_sensor_rx_ns_) + 2 * s_.node_period_ns) {
      pending_ |= hal::kSequenceImplausible;
      ++c_.implausible_strides;
    }
    last_sensor_rx_ns_ = now;
    check_node_word(sf, now);
    const Calibration& cal = s_.calibration;
    hal::SensorSample smp;
    smp.sequence = ++c_.samples;
    smp.stamp_ns = now;
    smp.position_m = counts_to_position_m(cal.position, sf.position_adc);
    smp.has_pressure = cal.pressure.fitted && sf.pressure_valid;
    smp.pressure_Pa = smp.has_pressure ? counts_to_pressure_Pa(cal.pressure, sf.pressure_adc) : 0.0;
    std::uint32_t st = hal::kSensorOk;
    if (!position_in_range(cal.position, sf.position_adc)) st |= hal::kSensorOutOfRange;
    if (sf.adc_fault || sf.valve_fault) st |= hal::kNodeFault;
    if (sf.setpoint_rejected) st |= hal::kValveRejected;
    smp.status = st;
    c_.last_seq_echo = sf.setpoint_seq_echo;
    newest_ = smp;
    have_sample_ = true;
    new_since_read_ = true;
  }
  if (t_->link_errors() != link_errors_seen_) {
    c_.link_errors += t_->link_errors() - link_errors_seen_;
    link_errors_seen_ = t_->link_errors();
    pending_ |= hal::kSensorMalformed;
  }
}

// The SENSOR frame's word on the host's setpoints, once the host has commanded the valve for node_response.
void HwBackend::check_node_word(const SensorFrame& sf, std::int64_t stamp_ns) noexcept {
  if (commanding_since_ns_ == 0 || stamp_ns - commanding_since_ns_ <= s_.node_response_ns) return;
  if (!sf.valve_enabled) {  // the node holds its safe setpoint, whatever the host sends
    pending_ |= hal::kValveDisabled;
    ++c_.valve_disabled;
  }
  // The echo is the last setpoint the node applied: one the host sent before this sample, and the one
  // after it (if sent) was sent at most node_response before the sample.
  const std::int64_t echoed = sent_ns_[sf.setpoint_seq_echo];
  const std::int64_t next = sent_ns_[static_cast<std::uint8_t>(sf.setpoint_seq_echo + 1)];
  const bool never_sent = echoed == 0 || echoed > stamp_ns;
  const bool not_applied = next != 0 && next > echoed && stamp_ns - next > s_.node_response_ns;
  if (never_sent || not_applied) {
    pending_ |= hal::kSetpointNotApplied;
    ++c_.setpoint_not_applied;
  }
}

// RT: a dead unix link is handed to the Relinker; a new one, once ready, replaces it (pointer swaps only).
void HwBackend::relink(std::int64_t now_ns) noexcept {
  if (!relinker_) return;
  if (FrameTransport* fresh = relinker_->take()) {
    relinker_->retire(t_.release());
    t_.reset(fresh);
    rx_seq_.reset();               // a new node (or a restarted one): a new SEQ history
    last_heartbeat_ns_ = now_ns;   // its heartbeat timeout counts from now
    node_state_fault_ = false;
    node_state_ = 2;
    last_uptime_ms_ = 0;
    last_sensor_rx_ns_ = 0;
    link_errors_seen_ = 0;
    ++c_.reconnects;
    send_safe();                   // the new node hears the safe setpoint first
  } else if (!t_->up()) {
    relinker_->request();
  }
}

bool HwBackend::read(std::int64_t now_ns, hal::SensorSample& out) noexcept {
  if (!t_ || lifecycle_ == hal::Lifecycle::unconfigured || lifecycle_ == hal::Lifecycle::closed) return false;
  relink(now_ns);
  drain();
  if (s_.sync == SyncPolicy::wait && !new_since_read_) {
    const std::int64_t deadline = mono_now_ns() + s_.wait_timeout_ns;
    for (std::int64_t left = s_.wait_timeout_ns; !new_since_read_ && left > 0; left = deadline - mono_now_ns()) {
      if (!t_->wait_readable(left)) break;
      drain();
    }
    if (!new_since_read_) ++c_.wait_timeouts;
  }
  out = newest_;
  std::uint32_t st = newest_.status | pending_;
  out.age_ns = std::max<std::int64_t>(0, now_ns - newest_.stamp_ns);
  if (!new_since_read_) {
    st |= hal::kSensorStale;
    ++c_.reads_no_new;
  }
  if (out.age_ns > s_.max_sample_age_ns) {
    st |= hal::kSensorStale;
    ++c_.reads_too_old;
  }
  if (now_ns - last_heartbeat_ns_ > s_.heartbeat_timeout_ns) {
    st |= hal::kSensorHeartbeatLost;
    ++c_.reads_heartbeat_lost;
  }
  if (node_state_fault_ || !t_->up()) st |= hal::kNodeFault;
  if (st & hal::kSensorOutOfRange) ++c_.reads_out_of_range;
  out.status = st;
  pending_ = hal::kSensorOk;
  new_since_read_ = false;
  return true;
}

bool HwBackend::send_setpoint(double pressure_Pa, bool enable) noexcept {
  const std::uint16_t mV = pressure_to_setpoint_mV(s_.calibration.valve, pressure_Pa);
  Frame f;
  if (!encode(ValveSetpoint{mV, enable, tx_seq_}, f)) return false;  // cannot happen: mV is clamped
  // Stamped BEFORE the send: the node may receive it, echo it and its sample be kernel-stamped on
  // arrival before send() returns here (a host thread preempted after the syscall: measured, 1 false
  // setpoint-not-applied trip in 4 pmilcd_link_run runs on a loaded host with the stamp taken after).
  const std::int64_t sent_ns = mono_now_ns();
  if (!t_->send(f)) {
    ++c_.tx_failures;  // the node's watchdog drives its safe setpoint if this persists
    return false;
  }
  c_.last_setpoint_seq = tx_seq_;
  sent_ns_[tx_seq_] = sent_ns;
  ++tx_seq_;  // +1 mod 256 per frame sent (the node checks it)
  ++c_.tx_frames;
  last_sent_Pa_ = setpoint_mV_to_pressure(s_.calibration.valve, mV);
  last_sent_enable_ = enable;
  return true;
}

bool HwBackend::send_safe() noexcept {
  return send_setpoint(s_.safe_pressure_Pa, s_.safe_output == SafeOutput::hold);
}

bool HwBackend::write(std::int64_t /*now_ns*/, const hal::ValveCommand& cmd) noexcept {
  if (!t_ || lifecycle_ == hal::Lifecycle::unconfigured || lifecycle_ == hal::Lifecycle::closed) return false;
  if (lifecycle_ != hal::Lifecycle::active || safe_latched_ || !cmd.enable || !std::isfinite(cmd.pressure_Pa)) {
    commanding_since_ns_ = 0;  // the node's word is judged again node_response after commanding resumes
    return send_safe();
  }
  if (commanding_since_ns_ == 0) commanding_since_ns_ = mono_now_ns();
  return send_setpoint(std::clamp(cmd.pressure_Pa, s_.valve_min_Pa, s_.valve_max_Pa), true);
}

}  // namespace pmilc::hw
