// Writes the seed corpora of the binary fuzz targets (can_codec, lcm_decode,
// state_file) into <out>/<target>/, from the real encoders, so the seeds are valid
// messages the fuzzer then mutates. Run once and check the output in:
//   build/bin/pmilc_make_fuzz_seeds test/fuzz/corpus
// (config seeds are copies of configs/*.toml, see test/fuzz/CMakeLists.txt).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pmilc/hw/io_codec.hpp"
#include "pmilc/persistence/state_file.hpp"
#include "pmilc_io/pmilc_io_heartbeat_t.hpp"
#include "pmilc_io/pmilc_io_sensor_t.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

namespace {
void write(const fs::path& p, const Bytes& b) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

void add_frame(Bytes& out, std::uint8_t selector, const pmilc::hw::Frame& f) {
  out.push_back(selector);
  out.push_back(0);
  out.push_back(f.dlc);
  out.insert(out.end(), f.data.begin(), f.data.end());
}

template <class Msg>
Bytes lcm_seed(std::uint8_t selector, const Msg& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()) + 1);
  b[0] = selector;
  if (m.encode(b.data() + 1, 0, m.getEncodedSize()) != m.getEncodedSize()) std::abort();
  return b;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <corpus-dir>\n", argv[0]);
    return 2;
  }
  const fs::path out(argv[1]);
  using namespace pmilc::hw;

  // can_codec: a well-formed conversation, then each message kind alone.
  Bytes conv;
  for (std::uint8_t s = 0; s < 4; ++s) {
    Frame f;
    if (!encode(ValveSetpoint{static_cast<std::uint16_t>(2500 * s), s > 0, s}, f)) return 1;
    add_frame(conv, 0, f);
    SensorFrame sf;
    sf.position_adc = static_cast<std::uint16_t>(1000u + 7000u * s);
    sf.pressure_adc = 30000;
    sf.pressure_valid = true;
    sf.valve_enabled = s > 0;
    sf.setpoint_seq_echo = s;
    sf.seq = s;
    if (!encode(sf, f)) return 1;
    add_frame(conv, 1, f);
    if (!encode(Heartbeat{2, 1000u * s, s}, f)) return 1;
    add_frame(conv, 2, f);
  }
  write(out / "can_codec" / "conversation.bin", conv);
  write(out / "can_codec" / "setpoint.bin", Bytes(conv.begin(), conv.begin() + 11));
  write(out / "can_codec" / "sensor.bin", Bytes(conv.begin() + 11, conv.begin() + 22));
  write(out / "can_codec" / "heartbeat.bin", Bytes(conv.begin() + 22, conv.begin() + 33));

  // lcm_decode: one valid message of each subscribed type (selector byte first).
  pmilc_lcm::pmilc_command_t c;
  c.utime = 1700000000000000;
  c.command = pmilc_lcm::pmilc_command_t::COMMAND_RESET_TRIP;
  for (int i = 0; i < 32; ++i) c.mac[i] = static_cast<std::uint8_t>(i);
  write(out / "lcm_decode" / "command.bin", lcm_seed(0, c));
  pmilc_io::pmilc_io_sensor_t s{};
  s.utime = 123456;
  s.position_adc = 32768;
  s.pressure_adc = 20000;
  s.pressure_valid = true;
  s.setpoint_seq_echo = 7;
  s.seq = 8;
  write(out / "lcm_decode" / "sensor.bin", lcm_seed(1, s));
  pmilc_io::pmilc_io_heartbeat_t h{};
  h.utime = 123456;
  h.node_state = 2;
  h.uptime_ms = 4000000000LL;
  h.seq = 255;
  write(out / "lcm_decode" / "heartbeat.bin", lcm_seed(2, h));

  // state_file: valid files for the fuzz target's expectation (N 16, C 3, dt 1 ms) and
  // one of other settings (N 4, C 1), the payload a ramp.
  using namespace pmilc::persistence;
  LearningState st;
  // The header fields a seed sets (bounds, section digests and the carry flag stay at their defaults).
  const auto meta = [](std::uint64_t n, std::uint64_t channels, double dt_s, pmilc::core::ControllerKind kind,
                       std::uint64_t hash) {
    StateExpectation m;
    m.trial_length = n;
    m.channels = channels;
    m.dt_s = dt_s;
    m.kind = kind;
    m.settings_hash = hash;
    return m;
  };
  st.meta = meta(16, 3, 0.001, pmilc::core::ControllerKind::rcilc_sampled, 0x5eed5eed5eed5eedull);
  st.trial_index = 41;
  for (int i = 0; i < 48; ++i) st.data.push_back(0.01 * i);
  Bytes v = encode_state(st);
  write(out / "state_file" / "valid.state", v);
  write(out / "state_file" / "truncated.state", Bytes(v.begin(), v.begin() + 100));
  st.meta = meta(4, 1, 0.002, pmilc::core::ControllerKind::pd_ilc, 1);
  st.data.assign(4, 0.5);
  write(out / "state_file" / "other_settings.state", encode_state(st));
  std::printf("seeds written under %s\n", out.c_str());
  return 0;
}
