#include "pmilc/study/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <ostream>

#include "pmilc/core/barrier_cos.hpp"
#include "pmilc/core/cef.hpp"
#include "pmilc/core/rcilc_paper.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/study/sim_settings.hpp"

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

StudyResult run_study(const config::Scenario& s, const StudyOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  StudyResult res;
  const std::size_t N = s.ticks_per_trial();
  res.ticks_per_trial = N;
  const double dt = s.controller.dt_s;
  const core::ReferenceTrajectory ref = s.sampled_reference();
  std::unique_ptr<core::Controller> law = laws::make_controller(s);
  std::unique_ptr<core::VelocityEstimator> est = laws::make_estimator(s);
  if (o.prepare_law) o.prepare_law(*law);
  sim::SimBackend plant(make_sim_settings(s));
  std::string err;
  if (!plant.configure(&err) || !plant.activate(&err))
    throw config::ConfigError("config error: " + s.source_file + ": plant = (sim): " + err);

  const double P0 = s.plant.P0_Pa;
  const auto& rc = s.controller.rcilc;
  const auto& bg = s.controller.barrier;
  const bool rcilc_law = s.controller.kind == core::ControllerKind::rcilc_sampled ||
                         s.controller.kind == core::ControllerKind::rcilc_paper;
  const double inv_kb1 = 1.0 / bg.kb1_m;  // [1/m] (kb1 > 0: validated config)
  core::CefMonitor cef(bg.kb1_m, bg.kb2_mps, rc.p > 0 ? rc.p : 1.0, rc.q > 0 ? rc.q : 1.0);
  const std::int64_t tick_ns = s.period_ns();
  std::int64_t now_ns = 0;
  hal::SensorSample sample;
  if (est) {
    (void)plant.read(now_ns, sample);
    est->reset(sample.position_m);
  }
  double u_prev = 0.0;
  bool have_u_prev = false;

  if (!o.csv_dir.empty()) std::filesystem::create_directories(o.csv_dir);
  const auto loop0 = std::chrono::steady_clock::now();
  const int last_trial = o.first_trial + o.iterations - 1;
  StudyTick rec;
  sim::TrueState state = plant.true_state();  // read once per tick: the state after tick k starts tick k + 1
  for (int trial = o.first_trial; trial <= last_trial; ++trial) {
    TrialMetrics m;
    m.iteration = trial;
    CsvFile csv;
    if (!o.csv_dir.empty() && o.csv_trials.count(trial)) {
      const std::string path = o.csv_dir + "/" + s.name + "-" + std::string(core::to_string(s.controller.kind)) +
                               "-trial" + std::to_string(trial) + ".csv";
      csv.f = std::fopen(path.c_str(), "w");
      if (!csv.f) throw config::ConfigError("config error: (command line): csv = " + path + ": a writable directory");
      res.csv_files.push_back(path);
      std::fputs("t,k,x1,x2,x_r1,x_r2,z1,z2,u,u_ilc,u_robust,P_cmd,P_applied,theta_hat_1,theta_hat_2\n", csv.f);
    }
    std::int64_t saturated = 0;
    double sum_z1_sq = 0.0;
    for (std::size_t k = 0; k < N; ++k) {
      const sim::TrueState ts = state;  // the state at the start of tick k
      (void)plant.read(now_ns, sample);
      core::TickInput in;
      in.k = k;
      in.ref = ref[k];
      if (est) {
        const core::StateEstimate e = est->update(sample.position_m, u_prev);
        in.x = {e.x1_hat, e.x2_hat};
      } else {
        in.x = {ts.x_m, ts.v_mps};  // "plant-state": full-state feedback, as the paper assumes
      }
      core::TickOutput out;
      law->step(in, out);
      double P_cmd = P0 + out.u;
      if (!std::isfinite(P_cmd)) m.non_finite = true;
      if (P_cmd < s.valve.min_Pa || P_cmd > s.valve.max_Pa) ++saturated;
      (void)plant.write(now_ns, hal::ValveCommand{P_cmd, true});
      now_ns += tick_ns;
      state = plant.true_state();  // after tick k = the start of tick k + 1 (end_trial() does not touch the plant)
      const sim::TrueState& after = state;

      // Metrics on the true state at tick k (the one the law acted on).
      const double z1 = ts.x_m - ref[k].x1;
      const double z1dot = ts.v_mps - ref[k].x2;
      const double sigma = ref[k].x2 - bg.kappa1 * z1 * core::sigma_cos2(z1, inv_kb1);  // II.B, squared form
      const double z2 = ts.v_mps - sigma;
      if (!std::isfinite(ts.x_m) || !std::isfinite(ts.v_mps)) m.non_finite = true;
      m.max_abs_z1 = std::max(m.max_abs_z1, std::abs(z1));
      m.max_abs_z1dot = std::max(m.max_abs_z1dot, std::abs(z1dot));
      m.max_abs_z2 = std::max(m.max_abs_z2, std::abs(z2));
      m.max_abs_x1 = std::max(m.max_abs_x1, std::abs(ts.x_m));
      m.max_abs_x2 = std::max(m.max_abs_x2, std::abs(ts.v_mps));
      if (std::abs(ts.x_m) >= s.constraints.ks1_m || std::abs(ts.v_mps) >= s.constraints.ks2_mps)
        ++m.constraint_violations;
      if (std::abs(z1) >= bg.kb1_m || std::abs(z2) >= bg.kb2_mps) ++m.barrier_breaches;
      m.max_abs_u = std::max(m.max_abs_u, std::abs(out.u));
      m.max_abs_u_applied = std::max(m.max_abs_u_applied, std::abs(after.applied_pressure_Pa - P0));
      if (have_u_prev && k > 0) m.tv_u += std::abs(out.u - u_prev);
      sum_z1_sq += z1 * z1;
      if (rcilc_law) cef.observe(z1, z2);
      u_prev = std::isfinite(out.u) ? out.u : 0.0;
      have_u_prev = true;
      if (csv.f || o.on_tick) {
        rec = {trial, k, static_cast<double>(k) * dt, ts.x_m, ts.v_mps, ref[k].x1, ref[k].x2, z1, z2, out.u,
               out.u_ilc, out.u_robust, P_cmd, after.applied_pressure_Pa, out.theta_hat(0), out.theta_hat(1)};
        if (csv.f) write_row(csv.f, rec);
        if (o.on_tick) o.on_tick(rec);
      }
    }
    law->end_trial();
    m.saturated_fraction = static_cast<double>(saturated) / static_cast<double>(N);
    m.rms_z1 = std::sqrt(sum_z1_sq / static_cast<double>(N));
    if (rcilc_law) {
      const core::CefTrialSummary c = cef.end_trial();
      m.has_cef = true;
      m.E_T = c.E_T;
      m.has_dE = c.has_delta;
      m.dE = c.delta_E;
    }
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
