#include "pmilc/study/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <ostream>

#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/pipeline/trial_metrics.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/theta/theta_adapter.hpp"

namespace pmilc::study {

namespace {

struct CsvFile {
  std::FILE* f = nullptr;
  ~CsvFile() { if (f) std::fclose(f); }
};

void write_row(std::FILE* f, const StudyTick& r) {
  std::fprintf(f, "%.9g,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", r.t_s,
               r.k, r.x1_m, r.x2_mps, r.x_r1_m, r.x_r2_mps, r.z1_m, r.z2_mps, r.u_Pa, r.u_ilc_Pa, r.u_robust_Pa,
               r.P_cmd_Pa, r.P_applied_Pa, r.theta_hat_1, r.theta_hat_2);
}

}  // namespace

pipeline::MetricGains metric_gains(const config::Scenario& s) {
  pipeline::MetricGains g;
  g.ks1_m = s.constraints.ks1_m;
  g.ks2_mps = s.constraints.ks2_mps;
  g.kb1_m = s.controller.barrier.kb1_m;
  g.kb2_mps = s.controller.barrier.kb2_mps;
  g.kappa1 = s.controller.barrier.kappa1;
  g.p = s.controller.rcilc.p > 0 ? s.controller.rcilc.p : 1.0;
  g.q = s.controller.rcilc.q > 0 ? s.controller.rcilc.q : 1.0;
  g.valve_min_Pa = s.valve.min_Pa;
  g.valve_max_Pa = s.valve.max_Pa;
  return g;
}

StudyResult run_study(const config::Scenario& s, const StudyOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  StudyResult res;
  const std::size_t N = s.ticks_per_trial();
  res.ticks_per_trial = N;
  const double dt = s.controller.dt_s;
  const core::ReferenceTrajectory ref = s.sampled_reference();
  // [controller.theta]: the law is built from the θ̂-scaled model and θ̂ follows the trials (inline: the
  // same rule as the daemon's worker, so both run the same trials).
  const bool theta_on = s.controller.theta.enabled;
  const theta::Theta theta0 = o.theta_start ? *o.theta_start : theta::initial_theta(s);
  std::unique_ptr<core::Controller> law = theta_on ? theta::make_theta_law(s, theta0) : laws::make_controller(s);
  sim::SimBackend plant(make_sim_settings(s));
  std::unique_ptr<core::VelocityEstimator> est = laws::make_estimator(s, &plant);  // "plant-state": the sim's truth
  if (o.prepare_law) o.prepare_law(*law);
  std::string err;
  if (!plant.configure(&err) || !plant.activate(&err))
    throw config::ConfigError("config error: " + s.source_file + ": plant = (sim): " + err);
  // The tick, as the daemon runs it, without a supervisor: the valve gets P0 + u (the sim's valve limits it).
  pipeline::TickPipeline pipe(pipeline::PipelineParts{law.get(), est.get(), nullptr, ref, s.plant.P0_Pa, o.first_trial,
                                                      core::VelocityEstimator::kDefaultMaxGapTicks});
  std::unique_ptr<theta::ThetaAdapter> theta_fit;
  if (theta_on) {
    theta_fit = std::make_unique<theta::ThetaAdapter>(s, *law, theta0, theta::ThetaMode::inline_fit);
    pipe.set_observer(theta_fit.get());
  }

  const bool rcilc_law = s.controller.kind == core::ControllerKind::rcilc_sampled ||
                         s.controller.kind == core::ControllerKind::rcilc_paper;  // the CEF is reported for these
  pipeline::TrialAccumulator acc(metric_gains(s));
  const std::int64_t tick_ns = s.period_ns();
  std::int64_t now_ns = 0;
  pipeline::TickIn in;
  (void)plant.read(now_ns, in.sample);
  pipe.start(in.sample);
  if (!o.csv_dir.empty()) std::filesystem::create_directories(o.csv_dir);
  const auto loop0 = std::chrono::steady_clock::now();
  const int last_trial = o.first_trial + o.iterations - 1;
  StudyTick rec;
  sim::TrueState state = plant.true_state();  // read once per tick: the state after tick k starts tick k + 1
  for (int trial = o.first_trial; trial <= last_trial; ++trial) {
    TrialMetrics m;
    CsvFile csv;
    if (!o.csv_dir.empty() && o.csv_trials.count(trial)) {
      const std::string path = o.csv_dir + "/" + s.name + "-" + std::string(core::to_string(s.controller.kind)) +
                               "-trial" + std::to_string(trial) + ".csv";
      csv.f = std::fopen(path.c_str(), "w");
      if (!csv.f) throw config::ConfigError("config error: (command line): csv = " + path + ": a writable directory");
      res.csv_files.push_back(path);
      std::fputs("t,k,x1,x2,x_r1,x_r2,z1,z2,u,u_ilc,u_robust,P_cmd,P_applied,theta_hat_1,theta_hat_2\n", csv.f);
    }
    for (std::size_t k = 0; k < N; ++k) {
      const sim::TrueState ts = state;  // the state at the start of tick k
      in.now_ns = now_ns;
      (void)plant.read(now_ns, in.sample);
      // A repeated sample (a sensor dropout) is held by update_sample, as in the daemon (issue 16).
      const pipeline::TickResult& r = pipe.step(in);
      const core::TickOutput& out = r.law;
      const double P_cmd = r.sup.cmd.pressure_Pa;  // P0 + u
      (void)plant.write(now_ns, hal::ValveCommand{P_cmd, true});
      now_ns += tick_ns;
      state = plant.true_state();  // after tick k = the start of tick k + 1 (end_trial() does not touch the plant)
      const sim::TrueState& after = state;
      // Metrics on the true state at tick k (the one the law acted on).
      acc.tick(pipeline::MetricsTick{ts.x_m, ts.v_mps, ref[k], out.u, P_cmd, after.applied_pressure_Pa - s.plant.P0_Pa, false});
      if (csv.f || o.on_tick) {
        const pipeline::BarrierErrors e = acc.errors(ts.x_m, ts.v_mps, ref[k]);
        rec = {trial, k, static_cast<double>(k) * dt, ts.x_m, ts.v_mps, ref[k].x1, ref[k].x2, e.z1, e.z2, out.u,
               out.u_ilc, out.u_robust, P_cmd, after.applied_pressure_Pa, out.theta_hat(0), out.theta_hat(1),
               r.law_in.x.x1, r.law_in.x.x2, in.sample.sequence, in.sample.position_m};
        if (csv.f) write_row(csv.f, rec);
        if (o.on_tick) o.on_tick(rec);
      }
    }
    if (theta_fit) {  // the θ̂ this trial ran with (before the boundary may swap in the next)
      const theta::Theta& t = theta_fit->current();
      m.has_theta = true;
      m.theta_spring_scale = t.spring_scale;
      m.theta_damping_scale = t.damping_scale;
      m.theta_lag_s = t.lag_s;
    }
    pipe.end_trial(true);  // the study learns from every trial
    if (theta_fit) m.theta_fit = theta_fit->report().fit;
    static_cast<pipeline::TrialMetrics&>(m) = acc.finish();
    m.saturated_fraction = static_cast<double>(m.saturated) / static_cast<double>(N);
    m.has_cef = rcilc_law;
    if (!rcilc_law) m.has_dE = false;
    m.iteration = trial;
    res.trials.push_back(m);
    if (o.progress) {
      char b[200];
      std::snprintf(b, sizeof b, "trial %d/%d: max|z1| = %.3e m, violations %lld\n", trial, last_trial,
                    m.max_abs_z1, static_cast<long long>(m.constraint_violations));
      *o.progress << b << std::flush;
    }
  }
  const auto end = std::chrono::steady_clock::now();
  res.loop_time_s = std::chrono::duration<double>(end - loop0).count();
  res.wall_time_s = std::chrono::duration<double>(end - wall0).count();
  return res;
}

}  // namespace pmilc::study
