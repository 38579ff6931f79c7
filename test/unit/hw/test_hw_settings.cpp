// parse_hw_section: a [backend.hw] table through the strict config reader.
#include <gtest/gtest.h>

#include "pmilc/config/reader.hpp"
#include "pmilc/hw/hw_settings.hpp"

using namespace pmilc;

namespace {
hw::HwSettings parse(const std::string& text) {
  const auto doc = config::Document::parse(text, "test.toml");
  (void)doc.root().table("backend").string("kind", "sim");  // the daemon's key, not ours
  auto s = hw::parse_hw_section(doc.root().table("backend").table("hw"));
  doc.finish();
  return s;
}
std::string error_of(const std::string& text) {
  try {
    (void)parse(text);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(HwSettings, DefaultsWhenTheTableIsAbsent) {
  const auto s = parse("[backend]\nkind = \"hw\"\n");
  EXPECT_EQ(s.transport.link, "unix:/tmp/pmilc-rig.sock");
  EXPECT_EQ(s.sync, hw::SyncPolicy::newest);
  EXPECT_EQ(s.max_sample_age_ns, 3'000'000);
  EXPECT_TRUE(hw::validate(s).empty());
}

TEST(HwSettings, EveryKeyIsRead) {
  const auto s = parse(R"([backend]
kind = "hw"
[backend.hw]
link = "socketcan:can0"
connect_timeout_s = 1.5
lcm_url = "udpm://239.255.76.67:7667?ttl=0"
lcm_setpoint_channel = "A"
lcm_sensor_channel = "B"
lcm_heartbeat_channel = "C"
sync = "wait"
wait_timeout_s = 0.0005
max_sample_age_s = 0.004
heartbeat_timeout_s = 0.5
startup_timeout_s = 3
valve_min_Pa = 1e4
valve_max_Pa = 5e5
safe_pressure_Pa = 1.5e5
safe_output = "disable"
valve_Pa_at_0V = 0
valve_Pa_at_10V = 6e5
position_zero_counts = 30000
position_m_per_count = 2e-6
position_direction = -1
position_adc_min = 100
position_adc_max = 65000
pressure_sensor = true
pressure_zero_counts = 10
pressure_Pa_per_count = 15
)");
  EXPECT_EQ(s.transport.link, "socketcan:can0");
  EXPECT_EQ(s.transport.lcm.sensor, "B");
  EXPECT_EQ(s.sync, hw::SyncPolicy::wait);
  EXPECT_EQ(s.wait_timeout_ns, 500'000);
  EXPECT_EQ(s.max_sample_age_ns, 4'000'000);
  EXPECT_EQ(s.heartbeat_timeout_ns, 500'000'000);
  EXPECT_EQ(s.startup_timeout_ns, 3'000'000'000);
  EXPECT_EQ(s.safe_output, hw::SafeOutput::disable);
  EXPECT_EQ(s.calibration.position.direction, -1);
  EXPECT_EQ(s.calibration.position.adc_max, 65000);
  EXPECT_TRUE(s.calibration.pressure.fitted);
  EXPECT_EQ(s.calibration.pressure.Pa_per_count, 15.0);
}

TEST(HwSettings, BadValuesGiveOneLineErrors) {
  const std::string head = "[backend.hw]\n";
  struct Case { const char* line; const char* needle; };
  const Case cases[] = {
      {"link = \"can0\"", "backend.hw.link"},
      {"link = \"unix:\"", "backend.hw.link"},
      {"sync = \"latest\"", "backend.hw.sync"},
      {"max_sample_age_s = 0", "backend.hw.max_sample_age_s"},
      {"position_direction = 0", "backend.hw.position_direction"},
      {"position_m_per_count = -1e-6", "backend.hw.position_m_per_count"},
      {"valve_max_Pa = 0", "backend.hw.valve_max_Pa"},
      {"safe_pressure_Pa = 7e5", "backend.hw.safe_pressure_Pa"},
      {"lcm_sensor_channel = \"\"", "backend.hw.lcm_sensor_channel"},
      {"typo_key = 1", "backend.hw.typo_key"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(head + c.line + "\n");
    EXPECT_NE(e.find(c.needle), std::string::npos) << c.line << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << "one line: " << e;
  }
}

// The one link syntax, shared with pmilc-rig (python/pmilc_tools/link_spec.py, test_link_spec.py).
TEST(HwSettings, LinkSyntaxIsUnixSocketcanOrLcm) {
  for (const char* ok : {"unix:/tmp/r.sock", "socketcan:vcan0", "lcm"}) EXPECT_EQ(hw::link_problem(ok), "") << ok;
  for (const char* bad : {"", "can0", "unix:", "socketcan:", "lcm:", "pmilc_unix:/tmp/r.sock", "tcp:x"}) {
    const std::string e = hw::link_problem(bad);
    EXPECT_NE(e.find("expected unix:<path>, socketcan:<ifname> or lcm"), std::string::npos) << bad << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos);
  }
}
