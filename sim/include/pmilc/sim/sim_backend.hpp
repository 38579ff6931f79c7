// The simulated PM behind the HAL interface: valve → plant → sensor, one tick per write().
//
// Tick protocol (the daemon's order): read() returns the sample taken at the end of the
// previous tick; write(cmd) applies the command through the valve and integrates the
// plant over one tick of tick_s, then samples the sensor. Sim time advances only in
// write(). Stamps: a sample produced by write(now) is stamped now + tick; the initial
// sample is stamped at the first read's now.
//
// Lifecycle (hal/backend.hpp): the command reaches the valve only while active and not
// latched by enter_safe_state() (cleared by activate()); otherwise the valve is
// commanded the safe pressure — time still passes on write(). read()/write() return
// false while unconfigured or closed.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pmilc/core/truth_estimator.hpp"
#include "pmilc/hal/backend.hpp"
#include "pmilc/sim/faults.hpp"
#include "pmilc/sim/plant.hpp"
#include "pmilc/sim/sensor.hpp"
#include "pmilc/sim/valve.hpp"

namespace pmilc::sim {

// A slowly drifting plant (a warming muscle): F, K, B of (44) scaled by 1 + rate·n at the start of
// trial n = tick / ticks_per_trial (n = 0 first), n capped at until_trial (0: never capped).
struct PlantDrift {
  double force_per_trial = 0.0;    // fractional change per trial [1]
  double spring_per_trial = 0.0;
  double damping_per_trial = 0.0;
  std::uint64_t ticks_per_trial = 0;  // 0: no drift
  std::uint64_t until_trial = 0;
  [[nodiscard]] bool active() const noexcept {
    return ticks_per_trial > 0 && (force_per_trial != 0.0 || spring_per_trial != 0.0 || damping_per_trial != 0.0);
  }
};

struct SimSettings {
  double tick_s = 1e-3;               // plant step per write() [s]
  PlantSettings plant{};
  ValveSettings valve{};
  SensorSettings sensor{};
  std::vector<FaultEvent> faults{};   // validated at configure(); read-only afterwards
  double safe_pressure_Pa = 1.8e5;    // held while not active (holds the load near x0 at P0)
  PlantDrift drift{};                 // physical plant only
};

// Ground truth for metrics (never seen by the controller).
struct TrueState {
  std::uint64_t tick = 0;             // ticks integrated
  double time_s = 0.0;                // tick · tick_s
  double x_m = 0.0;                   // x = x_s − x0 [m]
  double x_s_m = 0.0;                 // absolute contraction [m]
  double v_mps = 0.0;                 // ẋ [m/s]
  double commanded_pressure_Pa = 0.0; // what reached the valve input (safe pressure when not active)
  double applied_pressure_Pa = 0.0;   // valve output, applied to the plant during the last tick
  core::DampingBranch damping_branch = core::DampingBranch::inflation;
  bool at_end_stop = false;
};

// Also the truth of estimator.kind = "plant-state" (core::TruthEstimator).
class SimBackend final : public hal::Backend, public core::TrueStateSource {
 public:
  explicit SimBackend(SimSettings settings);

  [[nodiscard]] std::string_view name() const noexcept override { return "sim"; }
  [[nodiscard]] hal::Lifecycle state() const noexcept override { return lifecycle_; }
  bool configure(std::string* error) override;
  bool activate(std::string* error) override;
  bool deactivate(std::string* error) override;
  void close() noexcept override;
  bool read(std::int64_t now_ns, hal::SensorSample& out) noexcept override;
  bool write(std::int64_t now_ns, const hal::ValveCommand& cmd) noexcept override;
  void enter_safe_state() noexcept override { safe_latched_ = true; }
  [[nodiscard]] double safe_pressure_Pa() const noexcept override { return settings_.safe_pressure_Pa; }

  // Valid after configure().
  [[nodiscard]] TrueState true_state() const noexcept;
  [[nodiscard]] core::StateEstimate true_state_now() const noexcept override {
    const TrueState t = true_state();
    return {t.x_m, t.v_mps};
  }
  [[nodiscard]] double x0_m() const noexcept;
  [[nodiscard]] double nominal_pressure_Pa() const noexcept { return settings_.plant.nominal_pressure_Pa; }
  [[nodiscard]] const SimSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] const Plant* plant() const noexcept { return plant_ ? &*plant_ : nullptr; }

 private:
  SimSettings settings_;
  hal::Lifecycle lifecycle_ = hal::Lifecycle::unconfigured;
  std::optional<Plant> plant_;
  std::optional<Valve> valve_;
  std::optional<Sensor> sensor_;
  bool safe_latched_ = false;
  double commanded_Pa_ = 0.0;
  std::int64_t tick_ns_ = 1000000;
  // The newest sample and what the reader has seen.
  hal::SensorSample current_{};
  bool stamp_pending_ = true;      // initial sample: stamped at the first read
  bool sequence_read_ = false;     // current_.sequence was already returned by read()
  bool valve_rejected_ = false;    // a non-finite command since the last sample
  double stuck_position_m_ = 0.0;  // last reported position (sensor_stuck holds it)
};

}  // namespace pmilc::sim
