// The one hardware abstraction every backend implements (sim, CAN/LCM rig),
// with a lifecycle in the spirit of ros2_control:
//   unconfigured ─configure()→ configured ─activate()→ active ─deactivate()→ inactive ─activate()→ active …
// Pressure is applied only while active; every other state holds the safe pressure.
// Real-time contract: read() and write() never allocate, lock or block longer than
// the backend's documented bound; configure/activate/deactivate/close may.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace pmilc::hal {

enum class Lifecycle { unconfigured, configured, active, inactive, closed };

[[nodiscard]] constexpr std::string_view to_string(Lifecycle s) noexcept {
  switch (s) {
    case Lifecycle::unconfigured: return "unconfigured";
    case Lifecycle::configured: return "configured";
    case Lifecycle::active: return "active";
    case Lifecycle::inactive: return "inactive";
    case Lifecycle::closed: return "closed";
  }
  return "unknown";
}

// Status bits a backend reports with a sample (bitwise OR).
enum SensorStatus : std::uint32_t {
  kSensorOk = 0,
  kSensorStale = 1u << 0,        // no new sample since the last read (or older than the allowed age)
  kSensorSequenceGap = 1u << 1,  // samples were lost in transport
  kSensorMalformed = 1u << 2,    // a malformed frame/message was dropped since the last read
  kSensorOutOfRange = 1u << 3,   // raw value outside its calibrated range
  kSensorHeartbeatLost = 1u << 4,
  kValveRejected = 1u << 5,      // the node rejected the last valve command
  kNodeFault = 1u << 6,
  // The node's own word about applying the host's setpoints (hw backend; issue 19 item 2):
  kValveDisabled = 1u << 7,       // VALVE_ENABLED = 0 while the host has been commanding the valve
  kSetpointNotApplied = 1u << 8,  // SETPOINT_SEQ_ECHO lags the setpoints sent, or names one never sent
  kNodeNotRunning = 1u << 9,      // NODE_STATE INIT, or not ACTIVE while the host commands the valve
  kSequenceImplausible = 1u << 10,// a SEQ stride the node's rate cannot produce in the time it took
  kNodeRestart = 1u << 11,        // the node's SEQ restarted (a reboot), recognised as such
};

struct SensorSample {
  std::uint64_t sequence = 0;       // increases by one per new sample from the source
  std::int64_t stamp_ns = 0;        // CLOCK_MONOTONIC time the sample was taken/received [ns]
  double position_m = 0.0;          // x_s − x0: contraction relative to the nominal equilibrium [m]
  bool has_pressure = false;
  double pressure_Pa = 0.0;         // measured chamber pressure (absolute gauge as the valve sees it) [Pa]
  std::uint32_t status = kSensorOk; // SensorStatus bits
  std::int64_t age_ns = 0;          // now − stamp at read time [ns]
};

struct ValveCommand {
  double pressure_Pa = 0.0;  // valve setpoint P (not the deviation u) [Pa]
  bool enable = false;       // false: the node holds its safe output
};

class Backend {
 public:
  virtual ~Backend() = default;
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  [[nodiscard]] virtual Lifecycle state() const noexcept = 0;

  // unconfigured → configured. On failure returns false and fills *error with one line.
  virtual bool configure(std::string* error) = 0;
  // configured|inactive → active: pressure commands are applied from now on.
  virtual bool activate(std::string* error) = 0;
  // active → inactive: the valve goes to the safe pressure and stays there.
  virtual bool deactivate(std::string* error) = 0;
  virtual void close() noexcept = 0;

  // Newest sensor sample (RT-safe). now_ns: CLOCK_MONOTONIC of this tick (sim time for the sim).
  virtual bool read(std::int64_t now_ns, SensorSample& out) noexcept = 0;
  // Valve setpoint for this tick (RT-safe). Ignored (safe pressure held) unless active.
  virtual bool write(std::int64_t now_ns, const ValveCommand& cmd) noexcept = 0;
  // Drive the valve to the safe pressure now, whatever the state (RT-safe, idempotent).
  virtual void enter_safe_state() noexcept = 0;
  [[nodiscard]] virtual double safe_pressure_Pa() const noexcept = 0;
};

}  // namespace pmilc::hal
