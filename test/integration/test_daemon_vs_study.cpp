// Issue 16: one tick for the daemon and the study. The daemon's control loop (pmilc::daemon::ControlLoop,
// the sim backend, the real supervisor) and the study runner (pmilc::study::run_study) run the same
// TickPipeline, so for the same config and seed they produce the same trials: with estimator
// "plant-state" the daemon's metrics (on the state the law saw) and the study's (on the true state)
// measure the same state, and an unclamped, untripped command is P0 + u in both. Compared bit for bit
// (EXPECT_EQ on doubles, no tolerance): one tick of drift between the two copies would show here.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/daemon/loop_setup.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/study/runner.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/theta/theta_adapter.hpp"

#ifndef PMILC_DEFAULT_CONFIG
#error "PMILC_DEFAULT_CONFIG must name configs/default.toml"
#endif

namespace {

constexpr int kTrials = 3;

// The daemon's loop on the sim backend for `trials` trials; its per-trial summaries. [controller.theta]
// enabled: the law from the θ̂ model and the θ̂ worker, as pmilcd builds them (daemon.cpp).
std::vector<pmilc::daemon::TrialStats> daemon_trials(pmilc::daemon::DaemonConfig c, int trials = kTrials) {
  // The supervisor's wall-clock checks must not trip on a loaded test machine's stalls (they are
  // timed in ns; everything else on the sim is per tick).
  c.supervisor.overrun_run_limit = 1000000;
  c.supervisor.stale_after_ns = 10'000'000'000;
  c.supervisor.stuck_after_ns = 10'000'000'000;
  c.supervisor.tracking_window_ns = 10'000'000'000;
  c.supervisor.valve_follow_window_ns = 10'000'000'000;
  c.daemon.trials = trials;
  c.realtime.enabled = false;
  const bool theta_on = c.scenario.controller.theta.enabled;
  const pmilc::theta::Theta theta0 = pmilc::theta::initial_theta(c.scenario);
  const auto law = theta_on ? pmilc::theta::make_theta_law(c.scenario, theta0) : pmilc::laws::make_controller(c.scenario);
  std::unique_ptr<pmilc::theta::ThetaAdapter> theta_fit;
  if (theta_on)
    theta_fit = std::make_unique<pmilc::theta::ThetaAdapter>(c.scenario, *law, theta0, pmilc::theta::ThetaMode::worker);
  pmilc::sim::SimBackend sim(pmilc::study::make_sim_settings(c.scenario));
  EXPECT_TRUE(sim.configure(nullptr) && sim.activate(nullptr));
  const auto est = pmilc::laws::make_estimator(c.scenario, &sim);
  pmilc::supervisor::Supervisor sup(c.supervisor);
  pmilc::daemon::LoopSetup ls =
      pmilc::daemon::make_loop_setup(c, pmilc::daemon::LoopParts{&sim, law.get(), est.get(), &sup, nullptr, true});
  ls.period_ns = 250'000;  // 4 kHz wall rate: the sim steps dt per tick whatever the wall clock does
  ls.trial_observer = theta_fit.get();
  pmilc::daemon::ControlLoop loop(std::move(ls));
  EXPECT_TRUE(loop.start().ok);
  std::vector<pmilc::daemon::TrialStats> out;
  pmilc::daemon::TrialStats t;
  while (!loop.finished()) {
    while (loop.pop_trial(t)) out.push_back(t);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  loop.join();
  while (loop.pop_trial(t)) out.push_back(t);
  EXPECT_EQ(loop.trip_count(), 0u) << "a trip makes the daemon's command differ from the study's";
  return out;
}

}  // namespace

TEST(DaemonVsStudy, SameConfigSameSeedSameTrials) {
  const pmilc::daemon::DaemonConfig c = pmilc::daemon::load_daemon_config(PMILC_DEFAULT_CONFIG);
  ASSERT_EQ(c.scenario.estimator.kind, pmilc::config::EstimatorKind::plant_state) << "default.toml's estimator moved";
  const std::vector<pmilc::daemon::TrialStats> d = daemon_trials(c);
  pmilc::study::StudyOptions o;
  o.iterations = kTrials;
  const pmilc::study::StudyResult s = pmilc::study::run_study(c.scenario, o);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(kTrials));
  ASSERT_EQ(s.trials.size(), static_cast<std::size_t>(kTrials));
  for (int i = 0; i < kTrials; ++i) {
    SCOPED_TRACE("trial " + std::to_string(i + 1));
    const auto& a = d[static_cast<std::size_t>(i)];
    const auto& b = s.trials[static_cast<std::size_t>(i)];
    EXPECT_EQ(a.trial, b.iteration);
    EXPECT_EQ(a.clamped, 0) << "a clamped command differs from the study's P0 + u";
    EXPECT_EQ(a.max_abs_z1, b.max_abs_z1);
    EXPECT_EQ(a.max_abs_z1dot, b.max_abs_z1dot);
    EXPECT_EQ(a.max_abs_z2, b.max_abs_z2);
    EXPECT_EQ(a.max_abs_x1, b.max_abs_x1);
    EXPECT_EQ(a.max_abs_u, b.max_abs_u);
    EXPECT_EQ(a.tv_u, b.tv_u);
    EXPECT_EQ(a.constraint_violations, b.constraint_violations);
    EXPECT_EQ(a.barrier_breaches, b.barrier_breaches);
    EXPECT_EQ(a.E_T, b.E_T);
  }
  EXPECT_GT(d.front().max_abs_z1, 0.0) << "a real run";
}

// The same with [controller.theta] on and the plant's K 10 % off the model: θ̂ moves every trial from trial 3
// (rule k → k + 2). The daemon fits on its worker thread, the study inline; same θ̂, applied at the same
// trials, so the same trials bit for bit. The worker has a whole trial (0.5 s wall at 4 kHz) for a fit of
// ~5 ms: a late worker would defer a swap, and the applied-trial comparison below says so.
TEST(DaemonVsStudy, SameTrialsWithThetaOn) {
  constexpr int kThetaTrials = 6;
  pmilc::daemon::DaemonConfig c = pmilc::daemon::load_daemon_config(PMILC_DEFAULT_CONFIG);
  c.scenario.controller.theta.enabled = true;
  c.scenario.controller.sampled.model_valve_lag_s = c.scenario.valve.lag_s;
  c.scenario.plant.spring_scale = 1.1;
  const std::vector<pmilc::daemon::TrialStats> d = daemon_trials(c, kThetaTrials);
  pmilc::study::StudyOptions o;
  o.iterations = kThetaTrials;
  const pmilc::study::StudyResult s = pmilc::study::run_study(c.scenario, o);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(kThetaTrials));
  ASSERT_EQ(s.trials.size(), static_cast<std::size_t>(kThetaTrials));
  for (int i = 0; i < kThetaTrials; ++i) {
    SCOPED_TRACE("trial " + std::to_string(i + 1));
    const auto& a = d[static_cast<std::size_t>(i)];
    const auto& b = s.trials[static_cast<std::size_t>(i)];
    EXPECT_EQ(a.max_abs_z1, b.max_abs_z1);
    EXPECT_EQ(a.max_abs_u, b.max_abs_u);
    EXPECT_EQ(a.tv_u, b.tv_u);
    EXPECT_EQ(a.E_T, b.E_T);
    ASSERT_TRUE(a.theta.has_theta);
    if (i + 1 < kThetaTrials) {  // the daemon reports the θ̂ of the NEXT trial, the study the trial's own
      const auto& next = s.trials[static_cast<std::size_t>(i + 1)];
      EXPECT_EQ(a.theta.spring_scale, next.theta_spring_scale);
      EXPECT_EQ(a.theta.damping_scale, next.theta_damping_scale);
      EXPECT_EQ(a.theta.lag_s, next.theta_lag_s);
      if (i >= 1) {  // θ̂ of trial i (1-based) applies from trial i + 2: the boundary after trial i + 1
        EXPECT_EQ(a.theta.applied_trial, i + 2) << "a swap was deferred (the worker was late)";
      }
    }
  }
  EXPECT_NE(s.trials.back().theta_spring_scale, 1.0) << "θ̂ moved (else this test shows nothing)";
}
