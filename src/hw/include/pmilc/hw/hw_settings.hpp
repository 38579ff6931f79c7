// Settings of the hardware backend (plain struct) and the [backend.hw] TOML section that
// fills it. The daemon calls parse_hw_section(root.table("backend").table("hw")).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "pmilc/hw/calibration.hpp"
#include "pmilc/hw/transport.hpp"

namespace pmilc::config {
class TableReader;
}

namespace pmilc::hw {

// newest: read() drains the link and returns the newest sample at once (its age reported).
// wait:   if no new sample arrived since the last read, read() blocks up to wait_timeout for
//         one, then returns the newest it has (stale-flagged if none came).
enum class SyncPolicy { newest, wait };
// What the valve gets while not active / after enter_safe_state():
//   hold:    ENABLE = 1 with safe_pressure_Pa (holds the load at its equilibrium (2) under P0)
//   disable: ENABLE = 0: the node drives its own configured safe setpoint
enum class SafeOutput { hold, disable };

struct HwSettings {
  TransportSettings transport{};
  Calibration calibration{};
  double valve_min_Pa = 0.0;          // command limits [Pa], applied before calibration
  double valve_max_Pa = 6.0e5;
  double safe_pressure_Pa = 1.8e5;    // P0 of V.B
  SafeOutput safe_output = SafeOutput::hold;
  SyncPolicy sync = SyncPolicy::newest;
  std::int64_t wait_timeout_ns = 800'000;         // wait policy: longest block per read [ns]
  std::int64_t max_sample_age_ns = 3'000'000;     // older → kSensorStale [ns]
  std::int64_t heartbeat_timeout_ns = 350'000'000; // no heartbeat this long → kSensorHeartbeatLost (3.5 × 100 ms)
  std::int64_t startup_timeout_ns = 2'000'000'000; // configure(): wait this long for the first sample
  std::size_t max_frames_per_read = 64;           // bound on the work of one read()
  // The node's own word (issue 19 item 2), judged once the host has commanded the valve this long:
  // VALVE_ENABLED = 1, NODE_STATE ACTIVE, and each setpoint echoed in SETPOINT_SEQ_ECHO, within [ns]
  std::int64_t node_response_ns = 20'000'000;
  std::int64_t node_period_ns = 1'000'000;        // the node's SENSOR period (SEQ stride plausibility) [ns]
};

// Empty when usable, else one line.
[[nodiscard]] std::string validate(const HwSettings& s);

// The one link syntax of pmilcd ([backend.hw] link, --link) and pmilc-rig (--link, --can):
// "unix:<path>" | "socketcan:<ifname>" | "lcm". Empty when well-formed, else one line.
[[nodiscard]] std::string link_problem(const std::string& spec);

// Reads a [backend.hw] table with the strict reader (unknown keys are the caller's finish()).
// Keys (all optional; defaults as HwSettings):
//   link = "unix:/path" | "socketcan:can0" | "lcm";  connect_timeout_s
//   lcm_url, lcm_setpoint_channel, lcm_sensor_channel, lcm_heartbeat_channel
//   sync = "newest" | "wait";  wait_timeout_s;  max_sample_age_s;  heartbeat_timeout_s;  startup_timeout_s
//   node_response_s, node_period_s (the node's own word: docs/hardware.md)
//   valve_min_Pa, valve_max_Pa, safe_pressure_Pa, safe_output = "hold" | "disable"
//   valve_Pa_at_0V, valve_Pa_at_10V
//   position_zero_counts, position_m_per_count, position_direction (±1), position_adc_min, position_adc_max
//   pressure_sensor (bool), pressure_zero_counts, pressure_Pa_per_count
// Throws config::ConfigError (one line).
[[nodiscard]] HwSettings parse_hw_section(const config::TableReader& t);

}  // namespace pmilc::hw
