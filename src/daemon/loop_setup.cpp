#include "pmilc/daemon/loop_setup.hpp"

#include "pmilc/study/runner.hpp"

namespace pmilc::daemon {

LoopSetup make_loop_setup(const DaemonConfig& c, const LoopParts& parts) {
  const config::Scenario& s = c.scenario;
  LoopSetup ls;
  ls.backend = parts.backend;
  ls.law = parts.law;
  ls.estimator = parts.estimator;
  ls.supervisor = parts.supervisor;
  ls.publisher = parts.publisher;
  ls.reference = s.sampled_reference();
  ls.p0_Pa = s.plant.P0_Pa;
  ls.period_ns = s.period_ns();
  ls.max_trials = c.daemon.trials;
  ls.count_skipped_periods = !parts.simulated;  // hardware: the plant runs in real time; the sim steps per tick
  ls.metrics = study::metric_gains(s);  // the study's: one set of metric gains for the two tables
  ls.reset_min_interval_ns = c.commands.reset_min_interval_ns;
  ls.realtime_requested = c.realtime.enabled;
  ls.realtime.lock_memory = c.realtime.lock_memory;
  ls.realtime.priority = c.realtime.priority;
  ls.realtime.cpu = c.realtime.cpu;
  ls.realtime.policy = c.realtime.policy;
  ls.realtime.cpu_dma_latency_zero = true;  // with --realtime: no deep C-states (docs/performance.md)
  return ls;
}

}  // namespace pmilc::daemon
