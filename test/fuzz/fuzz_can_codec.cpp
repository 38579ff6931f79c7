// Fuzz target: the I/O-node CAN frame codec (src/hw io_codec.hpp).
// Input: a stream of 11-byte records, each one frame fed to decode() with a shared
// SequenceTracker. Properties checked on every frame:
//  - decode never reads outside Frame::data whatever the dlc (ASan), never crashes;
//  - an accepted frame re-encodes to exactly the same id, dlc and 8 bytes (the codec
//    is a bijection on valid frames, so nothing "accepted" was silently altered);
//  - the tracker rejects a frame it just accepted when it is replayed (sequence_repeat);
//  - a frame the tracker rejects as old leaves the last accepted SEQ where it was (the next
//    replay of the last accepted frame is still a repeat).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "pmilc/hw/io_codec.hpp"

namespace {
using namespace pmilc::hw;

bool same(const Frame& a, const Frame& b) {
  return a.id == b.id && a.dlc == b.dlc && std::memcmp(a.data.data(), b.data.data(), 8) == 0;
}

Frame reencode(const Decoded& d, bool& ok) {
  Frame f;
  switch (d.kind) {
    case MessageKind::valve_setpoint: ok = encode(d.setpoint, f); break;
    case MessageKind::sensor: ok = encode(d.sensor, f); break;
    case MessageKind::heartbeat: ok = encode(d.heartbeat, f); break;
  }
  return f;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kRecord = 11;  // 1 id selector, 1 id byte, 1 dlc, 8 payload
  SequenceTracker tracker;
  Frame last_accepted[kMessageKinds];
  bool have_accepted[kMessageKinds] = {};
  for (std::size_t off = 0; off + kRecord <= size; off += kRecord) {
    const std::uint8_t* r = data + off;
    Frame f;
    // Mostly the three known ids (to get past unknown_id), sometimes any 11-bit id.
    constexpr std::uint32_t known[3] = {kValveSetpointId, kSensorId, kHeartbeatId};
    f.id = (r[0] % 4 < 3) ? known[r[0] % 4] : ((std::uint32_t{r[0]} << 8 | r[1]) & 0x7FFu);
    f.dlc = r[2];  // any value 0..255: dlc > 8 must be rejected, not read past data[7]
    std::memcpy(f.data.data(), r + 3, 8);

    Decoded d;
    const Reject plain = decode(f, d);
    Decoded d2;
    const Reject tracked = decode(f, d2, tracker);
    if (plain != Reject::none) {
      if (tracked != plain) std::abort();  // the tracker only adds SEQ checks after the frame checks
      continue;
    }
    if (f.dlc != kFrameDlc) std::abort();
    bool ok = false;
    const Frame back = reencode(d, ok);
    if (!ok || !same(back, f)) std::abort();
    const auto k = static_cast<std::size_t>(d.kind);
    Decoded d3;
    if (tracked == Reject::none) {
      if (decode(f, d3, tracker) != Reject::sequence_repeat) std::abort();
      last_accepted[k] = f;
      have_accepted[k] = true;
    } else if (tracked == Reject::sequence_old && have_accepted[k]) {
      if (decode(last_accepted[k], d3, tracker) != Reject::sequence_repeat) std::abort();
    }
  }
  return 0;
}
