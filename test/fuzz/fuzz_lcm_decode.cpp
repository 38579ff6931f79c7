// Fuzz target: the lcm-gen decoders of every message pmilc subscribes to:
//   pmilc_lcm::pmilc_command_t    (daemon, channel <prefix>COMMAND), through the daemon's
//                                  own pmilc::daemon::decode_command (src/daemon/command_auth)
//   pmilc_io::pmilc_io_sensor_t   (hw LCM transport, PMILC_IO_SENSOR)
//   pmilc_io::pmilc_io_heartbeat_t (hw LCM transport, PMILC_IO_HEARTBEAT)
// Byte 0 picks the type, the rest is the message as it arrives on the channel
// (with or without a correct type hash: the fuzzer finds the hash from the seeds).
// Properties: decode never reads past maxlen (ASan), throws or crashes; a successful decode
// consumed at most the bytes given, and decode∘encode is a fixed point (the decoded
// value re-encodes to bytes that decode to the same encoding again).
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "pmilc/daemon/command_auth.hpp"
#include "pmilc_io/pmilc_io_heartbeat_t.hpp"
#include "pmilc_io/pmilc_io_sensor_t.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"

namespace {
// The re-encode checks of a decoded message m that used `used` bytes.
template <class Msg>
void roundtrip(const Msg& m, int used) {
  // Re-encoding takes as many bytes as were consumed (a boolean decodes any non-zero
  // byte as true and re-encodes it as 1, so the bytes may differ, the length may not).
  const int len = m.getEncodedSize();
  if (len != used) std::abort();
  std::vector<std::uint8_t> a(static_cast<std::size_t>(len));
  if (m.encode(a.data(), 0, len) != len) std::abort();
  Msg m2;
  if (m2.decode(a.data(), 0, len) != len) std::abort();
  std::vector<std::uint8_t> b(static_cast<std::size_t>(len));
  if (m2.encode(b.data(), 0, len) != len || a != b) std::abort();
}

template <class Msg>
void check(const std::uint8_t* p, std::size_t n) {
  Msg m;
  const int used = m.decode(p, 0, static_cast<int>(n));  // fixed-size types: cannot throw
  if (used < 0) return;  // rejected: fine, the subscriber ignores (and counts) it
  if (static_cast<std::size_t>(used) > n) std::abort();
  roundtrip(m, used);
}

void check_command(const std::uint8_t* p, std::size_t n) {
  pmilc::daemon::SignedCommand s;
  if (!pmilc::daemon::decode_command(p, n, s)) return;  // noexcept: a throw would terminate here
  if (s.signed_bytes != p || s.mac != p + 17 || n != pmilc::daemon::kCommandBytes) std::abort();
  pmilc_lcm::pmilc_command_t c;  // the fixed-size type as lcm-gen decodes it: the same fields
  if (c.decode(p, 0, static_cast<int>(n)) != static_cast<int>(n) || c.utime != s.utime_us || c.command != s.command) std::abort();
  roundtrip(c, static_cast<int>(n));
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  // Copy into an exactly-sized heap buffer so ASan sees any read past the message.
  std::vector<std::uint8_t> msg(data + 1, data + size);
  const std::uint8_t* p = msg.empty() ? nullptr : msg.data();
  static const std::uint8_t empty = 0;
  if (!p) p = &empty;
  switch (data[0] % 3) {
    case 0: check_command(p, msg.size()); break;
    case 1: check<pmilc_io::pmilc_io_sensor_t>(p, msg.size()); break;
    case 2: check<pmilc_io::pmilc_io_heartbeat_t>(p, msg.size()); break;
  }
  return 0;
}
