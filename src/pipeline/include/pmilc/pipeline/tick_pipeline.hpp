// The control tick, written once (issue 16): the daemon's ControlLoop, the study runner and
// pmilc-replay --verify all run this, so a fix to the tick is made in one place.
//
//   sense(in):  sensor sanity (supervisor, before anything uses the sample)
//               → estimator.update_sample (always: a repeat/bad sample is the estimator's to hold)
//   act(in):    → law.step at phase k → supervisor.step (state, barrier, command checks)
//               → valve command → the one tick record (runtime::TickRecord, control fields)
//   end_trial(learn): THE trial boundary, after phase N−1: the law's O(1) buffer swap when learning,
//               then the TrialObserver (robust θ̂ update, identification: O(1) work in the RT thread).
//
// What the wrappers add: the daemon (control_loop.cpp) the clock, backend I/O, rings, telemetry,
// snapshots and timing fields; the study (study/runner.cpp) the sim plant and the metrics on the true
// state; replay (replay/verify.cpp) logged samples in, logged values compared out. Shape as ruckig's
// update(input, output) → result: plain structs in, a const result out, no hidden I/O.
// Real-time contract: sense, act, end_trial never allocate, lock, block or throw; the constructor
// allocates (throws std::invalid_argument, one line).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>

#include "pmilc/core/controller.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/reference.hpp"
#include "pmilc/hal/backend.hpp"
#include "pmilc/runtime/tick_record.hpp"
#include "pmilc/supervisor/supervisor.hpp"

namespace pmilc::pipeline {

struct TickIn {
  std::int64_t now_ns = 0;                 // this tick [ns] (the supervisor's timers)
  hal::SensorSample sample;                // the backend's newest sample (a repeat keeps its sequence)
  std::uint32_t periods = 1;               // control periods this tick spans (≥ 1; 1 on the sim)
  std::uint32_t consecutive_overruns = 0;  // from the periodic clock (0 off-line)
};

struct TickResult {
  std::size_t k = 0;                  // phase of this tick
  std::int64_t trial = 0;             // trial index i of this tick
  core::TickInput law_in;             // what the law saw: k, x̂ (or the true state), x_r[k]
  core::TickOutput law;               // what it asked for
  supervisor::SupervisorOutput sup;   // the command to write; newly_tripped: enter the safe state
  double u_applied_Pa = 0.0;          // the deviation the valve holds until the next tick (estimator input)
  runtime::TickRecord record;         // control fields filled; utime, lateness, compute: the daemon's
  bool last_of_trial = false;         // k == N − 1: call end_trial() before the next tick
};

// Called at the trial boundary (TickPipeline::end_trial), in the RT thread: O(1), noexcept, no
// allocation (e.g. hand a pointer to the retired buffers to a worker, update a few scalars).
struct TrialEnd {
  std::int64_t trial = 0;  // the trial that just ended
  bool learned = false;    // its buffers were swapped in (false: paused or tripped; the last good kept)
};
// One factor of θ̂'s last fit (core::fit_scales): its estimate and 95 % interval, and whether the trial
// identified it (not identified: NaN or an interval too wide; θ̂ then holds that factor).
struct FitInterval {
  double value = std::numeric_limits<double>::quiet_NaN();
  double lo = std::numeric_limits<double>::quiet_NaN(), hi = std::numeric_limits<double>::quiet_NaN();
  bool identified = false;
};
// The last completed fit of θ̂: what one trial's data identify (docs/control.md "θ̂ in the trial domain").
struct ThetaFitReport {
  std::int64_t trial = 0;     // the trial it fitted (0: no fit completed yet)
  FitInterval spring, damping;  // K, B factors [1]
  FitInterval lag_s;            // τ̂ [s]
};
// What a trial-domain observer reports beside the trial summary: the θ̂ (src/theta) the next trial runs
// with, and its last completed fit.
struct TrialReport {
  bool has_theta = false;
  double spring_scale = 1.0, damping_scale = 1.0;  // K, B factors of the law's model [1]
  double lag_s = 0.0;                              // τ̂ [s]
  std::int64_t fitted_trial = 0;                   // the trial whose data gave it (0: the configured model)
  std::int64_t applied_trial = 0;                  // the first trial that ran with it (0: from the start)
  ThetaFitReport fit;
};
class TrialObserver {
 public:
  virtual ~TrialObserver() = default;
  virtual void on_trial_end(const TrialEnd& e, core::Controller& law) noexcept = 0;
  // After every tick's act(), in the RT thread: O(1), noexcept, no allocation (record a sample).
  virtual void on_tick(const TickResult& /*r*/) noexcept {}
  [[nodiscard]] virtual TrialReport report() const noexcept { return {}; }
};

struct PipelineParts {
  core::Controller* law = nullptr;                  // required
  core::VelocityEstimator* estimator = nullptr;     // required ("plant-state": laws::make_estimator's TruthEstimator)
  supervisor::Supervisor* supervisor = nullptr;     // nullptr (study, replay): the valve gets P0 + u as it is
  core::ReferenceTrajectory reference;              // one trial at the tick, N samples
  double p0_Pa = 1.8e5;                             // u = P − P0 (3)
  std::int64_t first_trial = 1;                     // trial index of the first tick
  std::uint32_t max_gap_ticks = core::VelocityEstimator::kDefaultMaxGapTicks;  // estimator_max_gap_ticks()
};

// The estimator's gap limit: the sensor gaps the supervisor tolerates (a new sample up to stale_after
// after the last one) are bridged; a longer one has tripped sensor-stale. The daemon, pmilc-replay
// --verify and the study use this one value.
[[nodiscard]] std::uint32_t estimator_max_gap_ticks(std::int64_t stale_after_ns, std::int64_t period_ns) noexcept;

class TickPipeline {
 public:
  explicit TickPipeline(PipelineParts parts);

  // Before the first tick: the estimator's gap limit, and its start at the first sample.
  void start(const hal::SensorSample& first) noexcept;
  // Stage 1: sanity, then the estimate x̂ the law will see (replay runs this alone before its first trial).
  const core::MeasuredState& sense(const TickIn& in) noexcept;
  // Stage 2: law, supervisor, command, record; advances the phase.
  const TickResult& act(const TickIn& in) noexcept;
  const TickResult& step(const TickIn& in) noexcept {
    (void)sense(in);
    return act(in);
  }
  // The trial boundary (see the file comment): after the tick whose result has last_of_trial.
  void end_trial(bool learn) noexcept;

  // What the valve held over the last interval, when the caller knows it better than the command
  // (replay: the logged valve pressure − P0).
  void set_applied_input(double u_Pa) noexcept { u_applied_ = u_Pa; }
  void set_observer(TrialObserver* o) noexcept { observer_ = o; }

  [[nodiscard]] std::size_t phase() const noexcept { return k_; }
  [[nodiscard]] std::int64_t trial() const noexcept { return trial_; }
  [[nodiscard]] std::size_t trial_length() const noexcept { return N_; }
  [[nodiscard]] const TickResult& last() const noexcept { return r_; }
  [[nodiscard]] const PipelineParts& parts() const noexcept { return p_; }

 private:
  PipelineParts p_;
  std::size_t N_ = 0;
  std::size_t k_ = 0;
  std::int64_t trial_ = 1;
  double u_applied_ = 0.0;      // deviation held over the last interval [Pa] (estimator input)
  bool sanity_tripped_ = false; // sense() latched a sensor trip this tick
  core::MeasuredState x_;
  TickResult r_;
  TrialObserver* observer_ = nullptr;
};

}  // namespace pmilc::pipeline
