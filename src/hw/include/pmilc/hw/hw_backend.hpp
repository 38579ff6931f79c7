// The hardware backend: the rig's I/O node behind the HAL interface (hal/backend.hpp),
// over a FrameTransport (SocketCAN, unix seqpacket link to the emulator, or LCM).
//
// read(now): drains at most max_frames_per_read frames, decodes each (io_codec.hpp; a
// rejected frame never reaches the sample), keeps the newest sensor sample, stamped with
// CLOCK_MONOTONIC at its receipt (the kernel receive timestamp, SO_TIMESTAMPNS, where
// the link has one, so the age includes the time the frame waited in the socket); reports (hal::SensorStatus):
//   kSensorStale          no new sample since the last read, or age > max_sample_age
//   kSensorSequenceGap    a SENSOR/heartbeat SEQ gap (frame still taken), a late frame dropped
//                         (sequence_old) or a node SEQ restart, since the last read
//   kSensorMalformed      a frame rejected for wrong DLC, CRC, reserved bits, range, repeat,
//                         or a link-level bad frame, since the last read
//   kSensorOutOfRange     position counts outside the calibrated [adc_min, adc_max]
//   kSensorHeartbeatLost  no heartbeat for heartbeat_timeout (counted from configure())
//   kValveRejected        the node's SETPOINT_REJECTED flag
//   kValveDisabled        VALVE_ENABLED = 0 in a sample taken node_response after the host began commanding
//   kSetpointNotApplied   that sample's SETPOINT_SEQ_ECHO names a setpoint never sent (by its stamp), or the
//                         setpoint after it was sent more than node_response before the sample (not applied)
//   kNodeNotRunning       a heartbeat with NODE_STATE INIT, or not ACTIVE node_response into commanding
//   kSequenceImplausible  a SENSOR SEQ stride of k frames within less than about k/2 node periods
//   kNodeRestart          the node's SEQ restarted (SequenceTracker: far behind, or a run of kSeqRestartRun), or
//                         a heartbeat's UPTIME_MS went back: a reboot, recognised as such
//   kNodeFault            ADC_FAULT or VALVE_FAULT, or heartbeat NODE_STATE = FAULT, or the unix link went down
//                         (then a Relinker re-opens it with back-off, relink.hpp; the new link starts a new
//                         SEQ history and heartbeat timeout; the last sample ages meanwhile)
// write(now, cmd): one VALVE_SETPOINT per call (limits, then calibration); the safe output
// while not active, after enter_safe_state(), for cmd.enable = false or a non-finite command.
// read()/write() allocate nothing (test/unit/hw/test_hw_backend.cpp proves it for CanPort).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "pmilc/hal/backend.hpp"
#include "pmilc/hw/hw_settings.hpp"
#include "pmilc/hw/io_codec.hpp"
#include "pmilc/hw/relink.hpp"
#include "pmilc/hw/transport.hpp"

namespace pmilc::hw {

struct HwCounters {
  std::array<std::uint64_t, kRejectKinds> rejected{};  // by Reject (index 0 unused; sequence_gap stays 0)
  std::uint64_t sequence_gaps = 0;      // accepted frames whose SEQ skipped ahead (summary: sequence_gap)
  std::uint64_t frames_missed = 0;      // SEQs skipped by those gaps (late frames among them: sequence_old)
  std::uint64_t sequence_restarts = 0;  // node SEQ restarts followed (SequenceTracker, kSeqRestartRun)
  std::uint64_t link_errors = 0;        // transport-level bad frames
  std::uint64_t samples = 0;            // accepted SENSOR frames
  std::uint64_t heartbeats = 0;         // accepted heartbeats
  std::uint64_t reads_no_new = 0;       // reads without a new sample
  std::uint64_t reads_too_old = 0;      // reads whose sample was older than max_sample_age
  std::uint64_t reads_heartbeat_lost = 0;
  std::uint64_t reads_out_of_range = 0;
  std::uint64_t wait_timeouts = 0;      // wait policy: no fresh sample within wait_timeout
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_failures = 0;
  std::uint64_t reconnects = 0;         // unix link re-opened after a loss (Relinker)
  std::uint64_t frames_too_old = 0;     // received longer than max_sample_age before the read: dropped
  // The node's own word while the host commands the valve (issue 19 item 2), in frames:
  std::uint64_t valve_disabled = 0;     // SENSOR with VALVE_ENABLED = 0
  std::uint64_t setpoint_not_applied = 0;  // SENSOR whose SETPOINT_SEQ_ECHO lags or names a setpoint never sent
  std::uint64_t node_not_running = 0;   // heartbeats with NODE_STATE INIT, or not ACTIVE
  std::uint64_t implausible_strides = 0;  // SENSOR SEQ strides the node period cannot produce
  std::uint8_t last_setpoint_seq = 0;   // SEQ of the last VALVE_SETPOINT sent
  std::uint8_t last_seq_echo = 0;       // SETPOINT_SEQ_ECHO of the newest sample
};

// One line "hw link: samples=… heartbeats=… <reason>=… link_errors=… …" (every reason, also 0s),
// for the daemon's stop event and stderr; not for the RT path (it allocates).
[[nodiscard]] std::string summary(const HwCounters& c);

class HwBackend final : public hal::Backend {
 public:
  explicit HwBackend(HwSettings s);
  // For tests: a transport made by the caller (configure() then does not open one).
  HwBackend(HwSettings s, std::unique_ptr<FrameTransport> transport);
  ~HwBackend() override;

  [[nodiscard]] std::string_view name() const noexcept override { return "hw"; }
  [[nodiscard]] hal::Lifecycle state() const noexcept override { return lifecycle_; }
  bool configure(std::string* error) override;
  bool activate(std::string* error) override;
  bool deactivate(std::string* error) override;
  void close() noexcept override;
  bool read(std::int64_t now_ns, hal::SensorSample& out) noexcept override;
  bool write(std::int64_t now_ns, const hal::ValveCommand& cmd) noexcept override;
  void enter_safe_state() noexcept override;
  [[nodiscard]] double safe_pressure_Pa() const noexcept override { return s_.safe_pressure_Pa; }

  [[nodiscard]] const HwCounters& counters() const noexcept { return c_; }
  [[nodiscard]] const HwSettings& settings() const noexcept { return s_; }
  // The pressure the last VALVE_SETPOINT asked for, after limits and mV rounding [Pa].
  [[nodiscard]] double last_sent_pressure_Pa() const noexcept { return last_sent_Pa_; }
  [[nodiscard]] bool last_sent_enable() const noexcept { return last_sent_enable_; }

 private:
  void drain() noexcept;
  void relink(std::int64_t now_ns) noexcept;
  void check_node_word(const SensorFrame& sf, std::int64_t stamp_ns) noexcept;
  bool send_setpoint(double pressure_Pa, bool enable) noexcept;
  bool send_safe() noexcept;

  HwSettings s_;
  std::unique_ptr<FrameTransport> t_;
  std::unique_ptr<Relinker> relinker_;  // unix links the backend opened itself
  hal::Lifecycle lifecycle_ = hal::Lifecycle::unconfigured;
  SequenceTracker rx_seq_{};
  HwCounters c_{};
  hal::SensorSample newest_{};
  bool have_sample_ = false;
  bool new_since_read_ = false;
  std::uint32_t pending_ = hal::kSensorOk;  // transport events since the last read
  std::uint64_t link_errors_seen_ = 0;
  std::int64_t last_heartbeat_ns_ = 0;      // CLOCK_MONOTONIC of the last heartbeat (or configure)
  bool node_state_fault_ = false;
  std::uint8_t node_state_ = 2;
  std::uint32_t last_uptime_ms_ = 0;        // UPTIME_MS of the last heartbeat (going back: a reboot)             // NODE_STATE of the last heartbeat (ACTIVE until one says otherwise)
  bool safe_latched_ = false;
  std::uint8_t tx_seq_ = 0;
  std::int64_t commanding_since_ns_ = 0;    // first live (enabled, not safe) setpoint of this stretch (0: none)
  std::array<std::int64_t, 256> sent_ns_{};  // CLOCK_MONOTONIC send time of each setpoint SEQ (0: never)
  std::int64_t last_sensor_rx_ns_ = 0;      // receipt of the last accepted SENSOR frame
  double last_sent_Pa_ = 0.0;
  bool last_sent_enable_ = false;
};

}  // namespace pmilc::hw
