#include "pmilc/hw/hw_settings.hpp"

#include <cmath>

#include "pmilc/config/reader.hpp"

namespace pmilc::hw {

std::string validate(const HwSettings& s) {
  if (const std::string c = validate(s.calibration); !c.empty()) return c;
  auto fin = [](double v) { return std::isfinite(v); };
  if (!fin(s.valve_min_Pa) || !fin(s.valve_max_Pa) || !(s.valve_min_Pa < s.valve_max_Pa))
    return "valve limits: need finite valve_min_Pa < valve_max_Pa";
  if (!fin(s.safe_pressure_Pa) || s.safe_pressure_Pa < s.valve_min_Pa || s.safe_pressure_Pa > s.valve_max_Pa)
    return "safe_pressure_Pa must lie within [valve_min_Pa, valve_max_Pa]";
  if (s.wait_timeout_ns < 0 || s.max_sample_age_ns <= 0 || s.heartbeat_timeout_ns <= 0 || s.startup_timeout_ns <= 0)
    return "timeouts: wait_timeout ≥ 0, max_sample_age, heartbeat_timeout and startup_timeout > 0";
  if (s.max_frames_per_read == 0) return "max_frames_per_read must be ≥ 1";
  if (s.node_response_ns <= 0 || s.node_period_ns <= 0) return "node checks: node_response_s and node_period_s must be > 0";
  return link_problem(s.transport.link);
}

std::string link_problem(const std::string& l) {
  if ((l.rfind("socketcan:", 0) == 0 && l.size() > 10) || (l.rfind("unix:", 0) == 0 && l.size() > 5) || l == "lcm")
    return {};
  return "link \"" + l + "\": expected unix:<path>, socketcan:<ifname> or lcm";
}

namespace {
std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }
double to_s(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }
}  // namespace

HwSettings parse_hw_section(const config::TableReader& t) {
  using config::Range;
  HwSettings s;
  s.transport.link = t.string("link", s.transport.link);
  if (!link_problem(s.transport.link).empty()) t.fail("link", "\"unix:<path>\", \"socketcan:<ifname>\" or \"lcm\"");
  s.transport.connect_timeout_s = t.number("connect_timeout_s", s.transport.connect_timeout_s, Range::non_negative(), "s");
  s.transport.lcm.url = t.string("lcm_url", s.transport.lcm.url);
  s.transport.lcm.setpoint = t.string("lcm_setpoint_channel", s.transport.lcm.setpoint);
  s.transport.lcm.sensor = t.string("lcm_sensor_channel", s.transport.lcm.sensor);
  s.transport.lcm.heartbeat = t.string("lcm_heartbeat_channel", s.transport.lcm.heartbeat);
  for (const char* k : {"lcm_url", "lcm_setpoint_channel", "lcm_sensor_channel", "lcm_heartbeat_channel"})
    if (t.has(k) && t.string(k, "").empty()) t.fail(k, "a non-empty string");

  s.sync = t.choice("sync", "newest", {"newest", "wait"}) == "wait" ? SyncPolicy::wait : SyncPolicy::newest;
  s.wait_timeout_ns = to_ns(t.number("wait_timeout_s", to_s(s.wait_timeout_ns), Range::closed(0.0, 1.0), "s"));
  s.max_sample_age_ns = to_ns(t.number("max_sample_age_s", to_s(s.max_sample_age_ns), Range::open_closed(0.0, 10.0), "s"));
  s.heartbeat_timeout_ns =
      to_ns(t.number("heartbeat_timeout_s", to_s(s.heartbeat_timeout_ns), Range::open_closed(0.0, 60.0), "s"));
  s.startup_timeout_ns =
      to_ns(t.number("startup_timeout_s", to_s(s.startup_timeout_ns), Range::open_closed(0.0, 600.0), "s"));
  s.node_response_ns =
      to_ns(t.number("node_response_s", to_s(s.node_response_ns), Range::open_closed(0.0, 10.0), "s"));
  s.node_period_ns = to_ns(t.number("node_period_s", to_s(s.node_period_ns), Range::open_closed(0.0, 1.0), "s"));

  s.valve_min_Pa = t.number("valve_min_Pa", s.valve_min_Pa, Range::closed(0.0, 1.0e6), "Pa");
  s.valve_max_Pa = t.number("valve_max_Pa", s.valve_max_Pa, Range::open_closed(0.0, 1.0e6), "Pa");
  if (!(s.valve_min_Pa < s.valve_max_Pa)) t.fail("valve_max_Pa", "a pressure above valve_min_Pa");
  s.safe_pressure_Pa = t.number("safe_pressure_Pa", s.safe_pressure_Pa, Range::closed(s.valve_min_Pa, s.valve_max_Pa), "Pa");
  s.safe_output = t.choice("safe_output", "hold", {"hold", "disable"}) == "disable" ? SafeOutput::disable : SafeOutput::hold;

  Calibration& c = s.calibration;
  c.valve.Pa_at_0V = t.number("valve_Pa_at_0V", c.valve.Pa_at_0V, Range::closed(-1.0e6, 1.0e6), "Pa");
  c.valve.Pa_at_10V = t.number("valve_Pa_at_10V", c.valve.Pa_at_10V, Range::closed(-1.0e6, 1.0e6), "Pa");
  if (c.valve.Pa_at_0V == c.valve.Pa_at_10V) t.fail("valve_Pa_at_10V", "a pressure different from valve_Pa_at_0V");
  c.position.zero_counts = t.number("position_zero_counts", c.position.zero_counts, Range::closed(0.0, 65535.0), "counts");
  c.position.m_per_count = t.number("position_m_per_count", c.position.m_per_count, Range::positive(), "m/count");
  const std::int64_t dir = t.integer("position_direction", c.position.direction, -1, 1);
  if (dir == 0) t.fail("position_direction", "1 or -1");
  c.position.direction = static_cast<int>(dir);
  c.position.adc_min = static_cast<std::uint16_t>(t.integer("position_adc_min", c.position.adc_min, 0, 65534));
  c.position.adc_max = static_cast<std::uint16_t>(t.integer("position_adc_max", c.position.adc_max, 1, 65535));
  if (c.position.adc_min >= c.position.adc_max) t.fail("position_adc_max", "counts above position_adc_min");
  c.pressure.fitted = t.boolean("pressure_sensor", c.pressure.fitted);
  c.pressure.zero_counts = t.number("pressure_zero_counts", c.pressure.zero_counts, Range::closed(0.0, 65535.0), "counts");
  c.pressure.Pa_per_count = t.number("pressure_Pa_per_count", c.pressure.Pa_per_count, Range::positive(), "Pa/count");
  return s;
}

}  // namespace pmilc::hw
