// Frame codec of the rig's I/O node CAN protocol (docs/pmilc_io.dbc), the C++ twin of
// python/pmilc_tools/io_codec.py: same layout, same rejection reasons, same check order
//   unknown_id, wrong_dlc, bad_checksum, reserved_bits_set, out_of_range,
//   sequence_repeat, sequence_gap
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
  sequence_gap,
};
inline constexpr std::size_t kRejectKinds = 8;  // including none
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
};

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF (check("123456789") = 0x4B).
[[nodiscard]] std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t n) noexcept;

// Per-message SEQ tracking, as the Python SequenceTracker: a repeat is rejected and leaves
// the tracker unchanged; a gap is rejected and resynchronises to the new SEQ.
class SequenceTracker {
 public:
  [[nodiscard]] Reject check_and_accept(MessageKind kind, std::uint8_t seq) noexcept;
  void prime(MessageKind kind, std::uint8_t last_seq) noexcept;
  void reset() noexcept { have_ = {}; }

 private:
  std::array<bool, kMessageKinds> have_{};
  std::array<std::uint8_t, kMessageKinds> last_{};
};

// Validates and decodes one frame; out is filled only when Reject::none is returned.
[[nodiscard]] Reject decode(const Frame& f, Decoded& out) noexcept;
// The same, then the SEQ check against (and update of) the tracker.
[[nodiscard]] Reject decode(const Frame& f, Decoded& out, SequenceTracker& seq) noexcept;

// Encoders fill the CRC; they return false (and leave f untouched) for an out-of-range value.
[[nodiscard]] bool encode(const ValveSetpoint& m, Frame& f) noexcept;
[[nodiscard]] bool encode(const SensorFrame& m, Frame& f) noexcept;
[[nodiscard]] bool encode(const Heartbeat& m, Frame& f) noexcept;

}  // namespace pmilc::hw
