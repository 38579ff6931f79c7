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
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/supervisor/supervisor.hpp"

namespace pmilc::bench {

class TickRig {
 public:
  TickRig(const config::Scenario& s, const supervisor::SupervisorConfig& sc)
      : ref_(s.sampled_reference()),
        law_(laws::make_controller(s)),
        est_(laws::make_estimator(s)),
        sim_(study::make_sim_settings(s)),
        sup_(sc),
        p0_(s.plant.P0_Pa),
        tick_ns_(static_cast<std::int64_t>(s.controller.dt_s * 1e9 + 0.5)) {
    std::string err;
    if (!sim_.configure(&err) || !sim_.activate(&err)) throw std::runtime_error("bench: sim: " + err);
    (void)sim_.read(0, sample_);
    if (est_) est_->reset(sample_.position_m);
  }

  // One tick; returns true when it was the trial boundary (k wrapped).
  bool tick() noexcept {
    now_ns_ += tick_ns_;
    (void)sim_.read(now_ns_, sample_);
    core::MeasuredState x;
    if (est_) {
      const core::StateEstimate e = est_->update(sample_.position_m, u_applied_);
      x = {e.x1_hat, e.x2_hat};
    } else {
      const sim::TrueState ts = sim_.true_state();
      x = {ts.x_m, ts.v_mps};
    }
    core::TickInput in;
    in.k = k_;
    in.x = x;
    in.ref = ref_[k_];
    core::TickOutput out;
    law_->step(in, out);
    supervisor::SupervisorInput si;
    si.now_ns = now_ns_;
    si.sample = sample_;
    si.x = x;
    si.law = out;
    si.p0_Pa = p0_;
    si.ref = in.ref;  // as ControlLoop: the tracking and stuck checks read it
    const supervisor::SupervisorOutput so = sup_.step(si);
    if (so.newly_tripped) sim_.enter_safe_state();
    (void)sim_.write(now_ns_, so.cmd);
    u_applied_ = so.cmd.pressure_Pa - p0_;
    runtime::TickRecord r;
    r.utime_us = now_ns_ / 1000;
    r.k = static_cast<std::int32_t>(k_);
    r.x1 = x.x1;
    r.x2 = x.x2;
    r.z1 = out.z1;
    r.z2 = out.z2;
    r.u = out.u;
    r.valve_pressure_Pa = so.cmd.pressure_Pa;
    sup_.record(r);
    if (++k_ == ref_.size()) {
      if (!sup_.tripped() && !hold_) law_->end_trial();
      k_ = 0;
      return true;
    }
    return false;
  }

  // Held: the boundaries until unheld do not learn (ControlLoop's pause_learning).
  void hold_learning(bool h) noexcept { hold_ = h; }
  [[nodiscard]] std::size_t trial_length() const noexcept { return ref_.size(); }
  [[nodiscard]] bool tripped() const noexcept { return sup_.tripped(); }
  [[nodiscard]] supervisor::TripReason trip_reason() const noexcept { return sup_.reason(); }

 private:
  core::ReferenceTrajectory ref_;
  std::unique_ptr<core::Controller> law_;
  std::unique_ptr<core::VelocityEstimator> est_;
  sim::SimBackend sim_;
  supervisor::Supervisor sup_;
  double p0_;
  std::int64_t tick_ns_;
  std::int64_t now_ns_ = 0;
  std::size_t k_ = 0;
  double u_applied_ = 0.0;
  bool hold_ = false;
  hal::SensorSample sample_;
};

}  // namespace pmilc::bench
