#include "pmilc/sim/sim_backend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace pmilc::sim {

SimBackend::SimBackend(SimSettings settings) : settings_(std::move(settings)) {}

namespace {
bool fail(std::string* error, std::string msg) {
  if (error) *error = std::move(msg);
  return false;
}
}  // namespace

bool SimBackend::configure(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::unconfigured)
    return fail(error, "sim: configure() needs state unconfigured, is " + std::string(hal::to_string(lifecycle_)));
  try {
    const SimSettings& s = settings_;
    if (!(std::isfinite(s.tick_s) && s.tick_s >= 1e-9 && s.tick_s <= 1.0))
      throw std::invalid_argument("sim: tick_s must be 1e-9 … 1 s, got " + std::to_string(s.tick_s));
    validate_faults(s.faults);
    if (!(s.safe_pressure_Pa >= s.valve.min_pressure_Pa && s.safe_pressure_Pa <= s.valve.max_pressure_Pa))
      throw std::invalid_argument("sim: safe_pressure_Pa = " + std::to_string(s.safe_pressure_Pa) +
                                  " Pa lies outside the valve range");
    if (s.drift.active()) {
      if (s.plant.model != PlantModel::physical) throw std::invalid_argument("sim: plant drift needs the physical plant (1)/(44)");
      for (double r : {s.drift.force_per_trial, s.drift.spring_per_trial, s.drift.damping_per_trial})
        if (!(std::abs(r) <= 0.01)) throw std::invalid_argument("sim: plant drift must be within ±0.01 per trial");
    }
    plant_.emplace(s.plant, s.tick_s);
    valve_.emplace(s.valve, s.tick_s, plant_->state().pressure_Pa);
    sensor_.emplace(s.sensor, plant_->x0_m(), max_added_delay_ticks(s.faults), plant_->state().x_s_m,
                    valve_->applied_Pa());
  } catch (const std::invalid_argument& e) {
    plant_.reset();
    valve_.reset();
    sensor_.reset();
    return fail(error, e.what());
  }
  tick_ns_ = std::llround(settings_.tick_s * 1e9);
  commanded_Pa_ = valve_->applied_Pa();
  const Measurement& m0 = sensor_->initial_measurement();
  current_ = hal::SensorSample{};
  current_.position_m = m0.position_m;
  current_.has_pressure = settings_.sensor.pressure_sensor;
  current_.pressure_Pa = m0.pressure_Pa;
  stuck_position_m_ = m0.position_m;
  stamp_pending_ = true;
  sequence_read_ = false;
  lifecycle_ = hal::Lifecycle::configured;
  return true;
}

bool SimBackend::activate(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::configured && lifecycle_ != hal::Lifecycle::inactive)
    return fail(error, "sim: activate() needs state configured or inactive, is " +
                           std::string(hal::to_string(lifecycle_)));
  safe_latched_ = false;
  lifecycle_ = hal::Lifecycle::active;
  return true;
}

bool SimBackend::deactivate(std::string* error) {
  if (lifecycle_ != hal::Lifecycle::active)
    return fail(error, "sim: deactivate() needs state active, is " + std::string(hal::to_string(lifecycle_)));
  lifecycle_ = hal::Lifecycle::inactive;
  return true;
}

void SimBackend::close() noexcept { lifecycle_ = hal::Lifecycle::closed; }

bool SimBackend::read(std::int64_t now_ns, hal::SensorSample& out) noexcept {
  if (!plant_ || lifecycle_ == hal::Lifecycle::unconfigured || lifecycle_ == hal::Lifecycle::closed) return false;
  // A sample cannot be read before it is taken. write() stamps it at the plant's model time of
  // the sample (one tick after the write); a loop that woke earlier than that (its wake-ups jitter
  // around the deadline) takes it at this read instead, so age = now − stamp ≥ 0 is the time the
  // sample waited for the loop, as on the hardware backend (issue 18: it was negative in ~half
  // of the ticks, down to −0.84 ms).
  if (stamp_pending_ || current_.stamp_ns > now_ns) {
    current_.stamp_ns = now_ns;
    stamp_pending_ = false;
  }
  out = current_;
  if (sequence_read_) out.status |= hal::kSensorStale;  // nothing new since the last read
  sequence_read_ = true;
  out.age_ns = now_ns - current_.stamp_ns;
  return true;
}

bool SimBackend::write(std::int64_t now_ns, const hal::ValveCommand& cmd) noexcept {
  if (!plant_ || lifecycle_ == hal::Lifecycle::unconfigured || lifecycle_ == hal::Lifecycle::closed) return false;
  const ActiveFaults f = active_faults(settings_.faults, plant_->state().ticks);

  // Only an active, unlatched backend passes the command on; otherwise the safe pressure.
  const bool pass = lifecycle_ == hal::Lifecycle::active && !safe_latched_ && cmd.enable;
  commanded_Pa_ = pass ? cmd.pressure_Pa : settings_.safe_pressure_Pa;
  const double applied = valve_->step(commanded_Pa_, f.valve_stuck);
  const bool rejected = valve_->last_command_rejected();
  valve_rejected_ = valve_rejected_ || rejected;
  if (settings_.drift.active() && plant_->state().ticks % settings_.drift.ticks_per_trial == 0) {
    const PlantDrift& d = settings_.drift;
    std::uint64_t n = plant_->state().ticks / d.ticks_per_trial;
    if (d.until_trial > 0) n = std::min(n, d.until_trial);
    const double t = static_cast<double>(n);
    auto factor = [t](double r) { return std::clamp(1.0 + r * t, 0.5, 1.5); };  // the range [plant.model_error] allows
    plant_->scale_parameters(factor(d.force_per_trial), factor(d.spring_per_trial), factor(d.damping_per_trial));
  }
  plant_->step(applied);
  const Measurement m = sensor_->sample(plant_->state().x_s_m, applied, f.added_delay_ticks);

  if (f.dropout) return !rejected;  // no new sample: the reader sees the last one, stale
  double pos = f.sensor_stuck ? stuck_position_m_ : m.position_m;
  pos += f.spike_m;
  if (f.sensor_nan) pos = std::numeric_limits<double>::quiet_NaN();  // passes through on purpose
  else if (!f.sensor_stuck) stuck_position_m_ = pos;
  ++current_.sequence;
  current_.stamp_ns = now_ns + tick_ns_;
  stamp_pending_ = false;
  current_.position_m = pos;
  current_.pressure_Pa = m.pressure_Pa;
  current_.status = valve_rejected_ ? hal::kValveRejected : hal::kSensorOk;
  valve_rejected_ = false;
  sequence_read_ = false;
  return !rejected;
}

TrueState SimBackend::true_state() const noexcept {
  TrueState t;
  if (!plant_) return t;
  const PlantState& s = plant_->state();
  t.tick = s.ticks;
  t.time_s = static_cast<double>(s.ticks) * settings_.tick_s;
  t.x_m = plant_->x_m();
  t.x_s_m = s.x_s_m;
  t.v_mps = s.v_mps;
  t.commanded_pressure_Pa = commanded_Pa_;
  t.applied_pressure_Pa = s.pressure_Pa;
  t.damping_branch = s.damping_branch;
  t.at_end_stop = s.at_end_stop;
  return t;
}

double SimBackend::x0_m() const noexcept { return plant_ ? plant_->x0_m() : std::numeric_limits<double>::quiet_NaN(); }

}  // namespace pmilc::sim
