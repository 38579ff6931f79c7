#include "pmilc/hw/io_codec.hpp"

namespace pmilc::hw {
namespace {

// Bits no DBC signal covers (must be 0), per message, over the 64-bit little-endian word.
constexpr std::uint64_t kSetpointReserved = 0x0000'FFFF'FFFE'0000ULL;  // bits 17..47
constexpr std::uint64_t kSensorReserved = 0x0000'00E0'0000'0000ULL;    // bits 37..39
constexpr std::uint64_t kHeartbeatReserved = 0x0000'FF00'0000'0000ULL; // bits 40..47

std::uint64_t word_of(const std::array<std::uint8_t, 8>& d) noexcept {
  std::uint64_t w = 0;
  for (int i = 7; i >= 0; --i) w = (w << 8) | d[static_cast<std::size_t>(i)];
  return w;
}

void put_word(std::uint64_t w, Frame& f) noexcept {
  for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(w >> (8 * i));
  f.data[7] = crc8_sae_j1850(f.data.data(), 7);
  f.dlc = kFrameDlc;
}

std::uint64_t bits(std::uint64_t w, unsigned start, unsigned len) noexcept {
  return (w >> start) & ((std::uint64_t{1} << len) - 1);
}

}  // namespace

std::string_view to_string(Reject r) noexcept {
  switch (r) {
    case Reject::none: return "none";
    case Reject::unknown_id: return "unknown_id";
    case Reject::wrong_dlc: return "wrong_dlc";
    case Reject::bad_checksum: return "bad_checksum";
    case Reject::reserved_bits_set: return "reserved_bits_set";
    case Reject::out_of_range: return "out_of_range";
    case Reject::sequence_repeat: return "sequence_repeat";
    case Reject::sequence_gap: return "sequence_gap";
    case Reject::sequence_old: return "sequence_old";
  }
  return "unknown";
}

std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t n) noexcept {
  std::uint8_t crc = 0xFF;
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint8_t>(crc ^ data[i]);
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x80) ? static_cast<std::uint8_t>((crc << 1) ^ 0x1D) : static_cast<std::uint8_t>(crc << 1);
  }
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

SeqVerdict SequenceTracker::check_and_accept(MessageKind kind, std::uint8_t seq) noexcept {
  const auto k = static_cast<std::size_t>(kind);
  SeqVerdict v;
  if (have_[k]) {
    const auto ahead = static_cast<std::uint8_t>(seq - last_[k]);  // mod 256
    if (ahead == 0) return {Reject::sequence_repeat, 0, false};   // tracker unchanged
    if (ahead > 128 && 256 - ahead > kSeqReorderDepth) {
      v.restart = true;  // far behind: the node's SEQ started again (a reboot), not a late frame
    } else if (ahead > 128) {  // behind by 1..kSeqReorderDepth: late, never the newest sample
      const bool extends = run_[k] > 0 && seq == static_cast<std::uint8_t>(run_last_[k] + 1);
      run_[k] = extends ? static_cast<std::uint8_t>(run_[k] + 1) : std::uint8_t{1};
      run_last_[k] = seq;
      if (run_[k] < kSeqRestartRun) return {Reject::sequence_old, 0, false};
      v.restart = true;  // the node restarted its SEQ: follow it
    } else {
      v.missed = static_cast<std::uint8_t>(ahead - 1);
    }
  }
  have_[k] = true;
  last_[k] = seq;
  run_[k] = 0;
  return v;
}

void SequenceTracker::prime(MessageKind kind, std::uint8_t last_seq) noexcept {
  const auto k = static_cast<std::size_t>(kind);
  have_[k] = true;
  last_[k] = last_seq;
  run_[k] = 0;
}

Reject decode(const Frame& f, Decoded& out) noexcept {
  MessageKind kind{};
  std::uint64_t reserved = 0;
  switch (f.id) {
    case kValveSetpointId: kind = MessageKind::valve_setpoint; reserved = kSetpointReserved; break;
    case kSensorId: kind = MessageKind::sensor; reserved = kSensorReserved; break;
    case kHeartbeatId: kind = MessageKind::heartbeat; reserved = kHeartbeatReserved; break;
    default: return Reject::unknown_id;
  }
  if (f.dlc != kFrameDlc) return Reject::wrong_dlc;
  if (f.data[7] != crc8_sae_j1850(f.data.data(), 7)) return Reject::bad_checksum;
  const std::uint64_t w = word_of(f.data);
  if (w & reserved) return Reject::reserved_bits_set;
  Decoded d{};
  d.kind = kind;
  d.seq = static_cast<std::uint8_t>(bits(w, 48, 8));
  d.crc = f.data[7];
  switch (kind) {
    case MessageKind::valve_setpoint:
      d.setpoint.setpoint_mV = static_cast<std::uint16_t>(bits(w, 0, 16));
      if (d.setpoint.setpoint_mV > kSetpointMaxRaw) return Reject::out_of_range;
      d.setpoint.enable = bits(w, 16, 1) != 0;
      d.setpoint.seq = d.seq;
      break;
    case MessageKind::sensor:
      d.sensor.position_adc = static_cast<std::uint16_t>(bits(w, 0, 16));
      d.sensor.pressure_adc = static_cast<std::uint16_t>(bits(w, 16, 16));
      d.sensor.pressure_valid = bits(w, 32, 1) != 0;
      d.sensor.adc_fault = bits(w, 33, 1) != 0;
      d.sensor.valve_fault = bits(w, 34, 1) != 0;
      d.sensor.setpoint_rejected = bits(w, 35, 1) != 0;
      d.sensor.valve_enabled = bits(w, 36, 1) != 0;
      d.sensor.setpoint_seq_echo = static_cast<std::uint8_t>(bits(w, 40, 8));
      d.sensor.seq = d.seq;
      break;
    case MessageKind::heartbeat:
      d.heartbeat.node_state = static_cast<std::uint8_t>(bits(w, 0, 8));
      if (d.heartbeat.node_state > kNodeStateMax) return Reject::out_of_range;
      d.heartbeat.uptime_ms = static_cast<std::uint32_t>(bits(w, 8, 32));
      d.heartbeat.seq = d.seq;
      break;
  }
  out = d;
  return Reject::none;
}

Reject decode(const Frame& f, Decoded& out, SequenceTracker& seq) noexcept {
  Decoded d{};
  const Reject r = decode(f, d);
  if (r != Reject::none) return r;
  const SeqVerdict v = seq.check_and_accept(d.kind, d.seq);
  if (v.reject != Reject::none) return v.reject;
  d.seq_missed = v.missed;
  d.seq_restart = v.restart;
  out = d;
  return Reject::none;
}

bool encode(const ValveSetpoint& m, Frame& f) noexcept {
  if (m.setpoint_mV > kSetpointMaxRaw) return false;
  Frame g{};
  g.id = kValveSetpointId;
  put_word(std::uint64_t{m.setpoint_mV} | (std::uint64_t{m.enable} << 16) | (std::uint64_t{m.seq} << 48), g);
  f = g;
  return true;
}

bool encode(const SensorFrame& m, Frame& f) noexcept {
  Frame g{};
  g.id = kSensorId;
  put_word(std::uint64_t{m.position_adc} | (std::uint64_t{m.pressure_adc} << 16) |
               (std::uint64_t{m.pressure_valid} << 32) | (std::uint64_t{m.adc_fault} << 33) |
               (std::uint64_t{m.valve_fault} << 34) | (std::uint64_t{m.setpoint_rejected} << 35) |
               (std::uint64_t{m.valve_enabled} << 36) | (std::uint64_t{m.setpoint_seq_echo} << 40) |
               (std::uint64_t{m.seq} << 48),
           g);
  f = g;
  return true;
}

bool encode(const Heartbeat& m, Frame& f) noexcept {
  if (m.node_state > kNodeStateMax) return false;
  Frame g{};
  g.id = kHeartbeatId;
  put_word(std::uint64_t{m.node_state} | (std::uint64_t{m.uptime_ms} << 8) | (std::uint64_t{m.seq} << 48), g);
  f = g;
  return true;
}

}  // namespace pmilc::hw
