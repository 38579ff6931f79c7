// One whole control tick on the sim backend, the same sequence as the daemon's loop
// (src/daemon/control_loop.cpp): read → estimate → law → supervisor → write → record,
// and at k = N−1 the trial boundary (end_trial, unless tripped or held: a held trial keeps the
// last learned buffers, as the daemon's pause / trip does). No sleeping: the benchmarks time the
// compute part only. Everything is allocated in the constructor.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "bench_setup.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/runtime/tick_record.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/supervisor/supervisor.hpp"

namespace pmilc::bench {

class TickRig {
 public:
  TickRig(const config::Scenario& s, const supervisor::SupervisorConfig& sc)
      : law_(laws::make_controller(s)),
        sim_(study::make_sim_settings(s)),
        est_(laws::make_estimator(s, &sim_)),
        sup_(sc),
        pipe_(pipeline::PipelineParts{law_.get(), est_.get(), &sup_, s.sampled_reference(), s.plant.P0_Pa, 1,
                                      core::VelocityEstimator::kDefaultMaxGapTicks}),
        tick_ns_(static_cast<std::int64_t>(s.controller.dt_s * 1e9 + 0.5)) {
    std::string err;
    if (!sim_.configure(&err) || !sim_.activate(&err)) throw std::runtime_error("bench: sim: " + err);
    (void)sim_.read(0, in_.sample);
    pipe_.start(in_.sample);
  }

  // One tick of the daemon's pipeline on the sim; returns true when it was the trial boundary (k wrapped).
  bool tick() noexcept {
    now_ns_ += tick_ns_;
    in_.now_ns = now_ns_;
    (void)sim_.read(now_ns_, in_.sample);
    const pipeline::TickResult& r = pipe_.step(in_);
    if (r.sup.newly_tripped) sim_.enter_safe_state();
    (void)sim_.write(now_ns_, r.sup.cmd);
    runtime::TickRecord rec = r.record;
    rec.utime_us = now_ns_ / 1000;
    sup_.record(rec);
    if (r.last_of_trial) {
      pipe_.end_trial(!sup_.tripped() && !hold_);
      return true;
    }
    return false;
  }

  // Held: the boundaries until unheld do not learn (ControlLoop's pause_learning).
  void hold_learning(bool h) noexcept { hold_ = h; }
  [[nodiscard]] std::size_t trial_length() const noexcept { return pipe_.trial_length(); }
  [[nodiscard]] bool tripped() const noexcept { return sup_.tripped(); }
  [[nodiscard]] supervisor::TripReason trip_reason() const noexcept { return sup_.reason(); }

 private:
  std::unique_ptr<core::Controller> law_;
  sim::SimBackend sim_;
  std::unique_ptr<core::VelocityEstimator> est_;
  supervisor::Supervisor sup_;
  pipeline::TickPipeline pipe_;
  std::int64_t tick_ns_;
  std::int64_t now_ns_ = 0;
  bool hold_ = false;
  pipeline::TickIn in_;
};

}  // namespace pmilc::bench
