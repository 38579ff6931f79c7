// Frame codec of the rig's I/O node CAN protocol (docs/pmilc_io.dbc), the C++ twin of
// python/pmilc_tools/io_codec.py: same layout, same rejection reasons, same check order
//   unknown_id, wrong_dlc, bad_checksum, reserved_bits_set, out_of_range,
//   sequence_repeat, sequence_old
// (sequence_gap keeps its code but is no rejection since issue #7: see SequenceTracker).
// Pure: no sockets, no allocation, noexcept. Raw values only (calibration is calibration.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace pmilc::hw {

inline constexpr std::uint32_t kValveSetpointId = 0x100;  // host → node
inline constexpr std::uint32_t kSensorId = 0x101;         // node → host
inline constexpr std::uint32_t kHeartbeatId = 0x701;      // node → host (0x700 + node id 1)
inline constexpr std::uint8_t kFrameDlc = 8;
inline constexpr std::uint16_t kSetpointMaxRaw = 10000;   // 10 V at 0.001 V/bit
inline constexpr std::uint8_t kNodeStateMax = 3;          // 0 INIT, 1 READY, 2 ACTIVE, 3 FAULT

enum class Reject : std::uint8_t {
  none = 0,
  unknown_id,
  wrong_dlc,
  bad_checksum,
  reserved_bits_set,
  out_of_range,
  sequence_repeat,
  sequence_gap,  // never returned since issue #7 (a gap is accepted, Decoded::seq_missed); code kept
  sequence_old,  // SEQ 1..127 behind the last accepted one: a reordered (late) frame
};
inline constexpr std::size_t kRejectKinds = 9;  // including none (append-only)
// The Python codec's reason strings ("none" for an accepted frame).
[[nodiscard]] std::string_view to_string(Reject r) noexcept;

// A classic CAN frame as the transports move it (11-bit ID, payload bytes 0..dlc-1).
struct Frame {
  std::uint32_t id = 0;
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, 8> data{};
};

enum class MessageKind : std::uint8_t { valve_setpoint = 0, sensor = 1, heartbeat = 2 };
inline constexpr std::size_t kMessageKinds = 3;

struct ValveSetpoint {
  std::uint16_t setpoint_mV = 0;  // SETPOINT_V raw, 0..10000 [mV]
  bool enable = false;
  std::uint8_t seq = 0;
};

struct SensorFrame {
  std::uint16_t position_adc = 0;  // [counts]
  std::uint16_t pressure_adc = 0;  // [counts], meaningful when pressure_valid
  bool pressure_valid = false;
  bool adc_fault = false;
  bool valve_fault = false;
  bool setpoint_rejected = false;
  bool valve_enabled = false;
  std::uint8_t setpoint_seq_echo = 0;
  std::uint8_t seq = 0;
};

struct Heartbeat {
  std::uint8_t node_state = 0;   // 0..3
  std::uint32_t uptime_ms = 0;   // [ms]
  std::uint8_t seq = 0;
};

struct Decoded {
  MessageKind kind = MessageKind::sensor;
  ValveSetpoint setpoint{};  // valid when kind == valve_setpoint
  SensorFrame sensor{};      // valid when kind == sensor
  Heartbeat heartbeat{};     // valid when kind == heartbeat
  std::uint8_t seq = 0;      // SEQ of whichever message
  std::uint8_t crc = 0;      // byte 7
  // Set by the tracking decode(): frames skipped before this one (SEQ ahead by seq_missed + 1),
  // and whether it was accepted as a node restart (see SequenceTracker).
  std::uint8_t seq_missed = 0;
  bool seq_restart = false;
};

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF (check("123456789") = 0x4B).
[[nodiscard]] std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t n) noexcept;

// A restart (node reboot: its SEQ starts again) is told from reordering by this many consecutive
// frames behind the last accepted one, each SEQ one above the previous: the last of them is
// accepted and the tracker resyncs to it. Reordering never produces such a run unless a block of
// this many frames is overtaken as a whole (at 1 kHz: 8 ms late); a restart costs 7 samples.
inline constexpr std::uint8_t kSeqRestartRun = 8;
// Reordering displaces a frame by a few positions; a frame more than this many behind the last accepted
// one is not late but a node that started its SEQ again (a reboot): accepted at once as a restart
// (issue 19 item 2: the run above cost 7 samples, 7 ms against a 5 ms stale window).
inline constexpr std::uint8_t kSeqReorderDepth = 16;

struct SeqVerdict {
  Reject reject = Reject::none;  // none, sequence_repeat or sequence_old
  std::uint8_t missed = 0;       // accepted after a gap: frames skipped
  bool restart = false;          // accepted as the end of a restart run
};

// Per-message SEQ tracking, as the Python SequenceTracker. With d = (seq − last) mod 256:
//   d == 0        sequence_repeat (duplicate or frozen frame), tracker unchanged;
//   d == 1        in order, accepted;
//   2 ≤ d ≤ 128   gap: accepted (it is the newest data), d − 1 frames missed;
//   d ≥ 240       sequence_old (1..kSeqReorderDepth behind: a late frame), tracker NOT resynced, so
//                 an old sample never becomes the newest; kSeqRestartRun of them in a row, SEQ +1
//                 each, are a restart: the last one is accepted and the tracker resyncs;
//   129 ≤ d < 240 (17..127 behind): a restart, accepted at once and the tracker resyncs.
// The first frame of a message (or after reset()) is accepted with any SEQ.
class SequenceTracker {
 public:
  [[nodiscard]] SeqVerdict check_and_accept(MessageKind kind, std::uint8_t seq) noexcept;
  void prime(MessageKind kind, std::uint8_t last_seq) noexcept;
  void reset() noexcept {
    have_ = {};
    run_ = {};
  }

 private:
  std::array<bool, kMessageKinds> have_{};
  std::array<std::uint8_t, kMessageKinds> last_{};
  std::array<std::uint8_t, kMessageKinds> run_{};       // length of the current run of old frames
  std::array<std::uint8_t, kMessageKinds> run_last_{};  // SEQ of that run's latest frame
};

// Validates and decodes one frame; out is filled only when Reject::none is returned.
[[nodiscard]] Reject decode(const Frame& f, Decoded& out) noexcept;
// The same, then the SEQ check against (and update of) the tracker; fills out.seq_missed/seq_restart.
[[nodiscard]] Reject decode(const Frame& f, Decoded& out, SequenceTracker& seq) noexcept;

// Encoders fill the CRC; they return false (and leave f untouched) for an out-of-range value.
[[nodiscard]] bool encode(const ValveSetpoint& m, Frame& f) noexcept;
[[nodiscard]] bool encode(const SensorFrame& m, Frame& f) noexcept;
[[nodiscard]] bool encode(const Heartbeat& m, Frame& f) noexcept;

}  // namespace pmilc::hw
