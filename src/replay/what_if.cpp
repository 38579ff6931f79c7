#include "pmilc/replay/what_if.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <ostream>

#include "pmilc/config/reader.hpp"
#include "pmilc/core/cef.hpp"
#include "pmilc/core/rcilc.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/replay/verify.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/study/factory.hpp"

namespace pmilc::replay {

namespace {

struct FileCloser {
  std::FILE* f = nullptr;
  ~FileCloser() { if (f) std::fclose(f); }
};

study::TrialMetrics from_log(const pmilc_lcm::pmilc_trial_t& t) {
  study::TrialMetrics m;
  m.iteration = static_cast<int>(t.trial);
  m.max_abs_z1 = t.max_abs_z1;
  m.max_abs_z1dot = t.max_abs_z1dot;
  m.max_abs_x1 = t.max_abs_x1;
  m.max_abs_x2 = t.max_abs_x2;
  m.constraint_violations = t.constraint_violations;
  m.barrier_breaches = t.barrier_breaches;
  m.max_abs_u = t.max_abs_u;
  m.max_abs_u_applied = std::nan("");  // not in pmilc_trial_t
  m.saturated_fraction = t.saturated_fraction;
  m.tv_u = t.tv_u;
  m.has_cef = std::isfinite(t.e_t) && t.e_t != 0.0;
  m.E_T = t.e_t;
  return m;
}

}  // namespace

WhatIfResult what_if(const LogIndex& ix, const WhatIfOptions& o) {
  WhatIfResult res;
  daemon::DaemonConfig wcfg = daemon::load_daemon_config(o.config_path);
  config::Scenario s = wcfg.scenario;
  res.law = std::string(core::to_string(s.controller.kind));
  if (ix.ticks.empty()) throw LogError("pmilc-replay: " + ix.path + ": no " + ix.prefix + "STATE messages: nothing to start from");

  std::int64_t first = o.from_trial;
  if (first == 0) {
    for (const auto& [t, off] : ix.buffers_offset) {
      (void)off;
      const auto it = ix.ticks.find(t);
      if (it != ix.ticks.end() && it->second.first_k == 0) { first = t; break; }
    }
  }
  if (first == 0) {
    for (const auto& [t, tt] : ix.ticks)
      if (tt.first_k == 0) { first = t; break; }
    res.notes.push_back("the log has no buffers for a complete trial (replayable: " + replayable_trials(ix) +
                        "): the what-if law starts from zero memory");
  }
  const std::int64_t last = o.to_trial > 0 ? o.to_trial : ix.ticks.rbegin()->first;
  if (last < first) throw LogError("pmilc-replay: --to-trial " + std::to_string(last) + " < first trial " + std::to_string(first));
  res.first_trial = first;

  // The logged state at the first replayed tick: where the what-if plant starts.
  bool found = false;
  (void)for_each_state(ix, [&](const pmilc_lcm::pmilc_state_t& m) {
    if (m.trial == first && m.k == 0) {
      s.plant.initial_x1_m = m.x1;
      s.plant.initial_x2_mps = m.x2;
      found = true;
      return false;
    }
    return true;
  });
  if (!found) throw LogError("pmilc-replay: trial " + std::to_string(first) + " k 0 is not in the log");

  // The logged run's reference (when its config is known): the task being compared.
  try {
    const daemon::DaemonConfig lc = logged_config(ix);
    const core::ReferenceTrajectory a = lc.scenario.sampled_reference(), b = s.sampled_reference();
    bool same = a.size() == b.size();
    for (std::size_t k = 0; same && k < a.size(); ++k) same = a[k].x1 == b[k].x1 && a[k].x2 == b[k].x2;
    if (!same) res.notes.push_back("the what-if config's reference differs from the logged run's: another task");
    if (lc.scenario.estimator.kind != s.estimator.kind)
      res.notes.push_back("estimator: logged " + std::string(config::to_string(lc.scenario.estimator.kind)) +
                          ", what-if " + std::string(config::to_string(s.estimator.kind)));
  } catch (const std::exception& e) {
    res.notes.push_back(std::string("logged config unavailable (") + e.what() + "): reference not compared");
  }

  std::unique_ptr<core::Controller> law = study::make_controller(s);
  std::unique_ptr<core::VelocityEstimator> est = study::make_estimator(s);
  const std::size_t N = s.ticks_per_trial();
  if (const auto b = load_buffers(ix, first)) {
    bool fits = static_cast<std::size_t>(b->n) == N && static_cast<std::size_t>(b->c) == law->channel_count();
    for (std::size_t ch = 0; fits && ch < law->channel_count(); ++ch) fits = b->channel_names[ch] == law->channel_name(ch);
    if (fits) {
      Eigen::MatrixXd& prev = law->memory().previous_trial_mutable();
      for (std::size_t ch = 0; ch < law->channel_count(); ++ch)
        for (std::size_t k = 0; k < N; ++k) prev(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)) = b->data[ch][k];
      res.notes.push_back("memory: the logged buffers of trial " + std::to_string(first) + " (" + b->controller_kind + ")");
    } else {
      res.notes.push_back("memory: zero (the logged buffers are " + b->controller_kind + ", N " + std::to_string(b->n) +
                          ", " + std::to_string(b->c) + " channels; " + res.law + " needs N " + std::to_string(N) + ", " +
                          std::to_string(law->channel_count()) + " channels)");
    }
  }

  // Closed loop as study::run_study does (same tick order, same metrics on the true state).
  sim::SimBackend plant(study::make_sim_settings(s));
  std::string err;
  if (!plant.configure(&err) || !plant.activate(&err)) throw LogError("pmilc-replay: what-if sim: " + err);
  const double P0 = s.plant.P0_Pa, dt = s.controller.dt_s;
  const auto& rc = s.controller.rcilc;
  const bool rcilc_law = s.controller.kind == core::ControllerKind::rcilc || s.controller.kind == core::ControllerKind::rcilc_paper;
  core::CefMonitor cef(rc.kb1_m, rc.kb2_mps, rc.p > 0 ? rc.p : 1.0, rc.q > 0 ? rc.q : 1.0);
  const core::ReferenceTrajectory ref = s.sampled_reference();
  const auto tick_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  std::int64_t now_ns = 0;
  hal::SensorSample sample;
  if (est) {
    (void)plant.read(now_ns, sample);
    est->reset(sample.position_m);
  }
  double u_prev = 0.0;
  if (!o.csv_dir.empty()) std::filesystem::create_directories(o.csv_dir);
  const auto w0 = std::chrono::steady_clock::now();
  for (std::int64_t trial = first; trial <= last; ++trial) {
    study::TrialMetrics m;
    m.iteration = static_cast<int>(trial);
    FileCloser csv;
    if (!o.csv_dir.empty()) {
      const std::string p = o.csv_dir + "/whatif-trial" + std::to_string(trial) + ".csv";
      csv.f = std::fopen(p.c_str(), "w");
      if (!csv.f) throw LogError("pmilc-replay: --csv: cannot write " + p);
      std::fputs("t,k,x1,x2,x_r1,x_r2,u,u_ilc,u_robust\n", csv.f);
    }
    std::int64_t saturated = 0;
    double sum_z1_sq = 0.0;
    for (std::size_t k = 0; k < N; ++k) {
      const sim::TrueState ts = plant.true_state();
      (void)plant.read(now_ns, sample);
      core::TickInput in;
      in.k = k;
      in.ref = ref[k];
      if (est) {
        const core::StateEstimate e = est->update(sample.position_m, u_prev);
        in.x = {e.x1_hat, e.x2_hat};
      } else {
        in.x = {ts.x_m, ts.v_mps};
      }
      core::TickOutput out;
      law->step(in, out);
      const double P_cmd = P0 + out.u;
      if (!std::isfinite(P_cmd)) m.non_finite = true;
      if (P_cmd < s.valve.min_Pa || P_cmd > s.valve.max_Pa) ++saturated;
      (void)plant.write(now_ns, hal::ValveCommand{P_cmd, true});
      now_ns += tick_ns;
      const sim::TrueState after = plant.true_state();
      const double z1 = ts.x_m - ref[k].x1;
      const core::SigmaFactor sf = core::sigma_factor(z1, rc.kb1_m, core::SigmaForm::squared);
      const double z2 = ts.v_mps - (ref[k].x2 - rc.kappa1 * z1 * sf.c);
      if (!std::isfinite(ts.x_m) || !std::isfinite(ts.v_mps)) m.non_finite = true;
      m.max_abs_z1 = std::max(m.max_abs_z1, std::abs(z1));
      m.max_abs_z1dot = std::max(m.max_abs_z1dot, std::abs(ts.v_mps - ref[k].x2));
      m.max_abs_z2 = std::max(m.max_abs_z2, std::abs(z2));
      m.max_abs_x1 = std::max(m.max_abs_x1, std::abs(ts.x_m));
      m.max_abs_x2 = std::max(m.max_abs_x2, std::abs(ts.v_mps));
      if (std::abs(ts.x_m) >= s.constraints.ks1_m || std::abs(ts.v_mps) >= s.constraints.ks2_mps) ++m.constraint_violations;
      if (std::abs(z1) >= rc.kb1_m || std::abs(z2) >= rc.kb2_mps) ++m.barrier_breaches;
      m.max_abs_u = std::max(m.max_abs_u, std::abs(out.u));
      m.max_abs_u_applied = std::max(m.max_abs_u_applied, std::abs(after.applied_pressure_Pa - P0));
      if (k > 0) m.tv_u += std::abs(out.u - u_prev);
      sum_z1_sq += z1 * z1;
      if (rcilc_law) (void)cef.tick(z1, z2);
      u_prev = std::isfinite(out.u) ? out.u : 0.0;
      if (csv.f)
        std::fprintf(csv.f, "%.9g,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", static_cast<double>(k) * dt, k, ts.x_m,
                     ts.v_mps, ref[k].x1, ref[k].x2, out.u, out.u_ilc, out.u_robust);
      ++res.ticks;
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
    res.what_if.push_back(m);
    const auto it = ix.trials.find(trial);
    if (it != ix.trials.end()) res.logged.push_back(from_log(it->second));
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  return res;
}

void print_what_if(std::ostream& os, const WhatIfResult& r) {
  os << "logged run (" << r.logged.size() << " trial summaries, metrics on the state the law saw):\n";
  study::print_table(os, r.logged);
  os << "\nwhat-if: " << r.law << " on the sim plant from the logged state of trial " << r.first_trial
     << " (metrics on the true plant state):\n";
  study::print_table(os, r.what_if);
  for (const std::string& n : r.notes) os << "note: " << n << "\n";
  os << "\nside by side:\n";
  char b[200];
  std::snprintf(b, sizeof b, "%5s %14s %14s %14s %14s\n", "trial", "logged max|z1|", "what-if", "logged max|u|", "what-if");
  os << b;
  for (const study::TrialMetrics& w : r.what_if) {
    const study::TrialMetrics* l = nullptr;
    for (const study::TrialMetrics& x : r.logged)
      if (x.iteration == w.iteration) l = &x;
    if (l)
      std::snprintf(b, sizeof b, "%5d %14.4e %14.4e %14.4e %14.4e\n", w.iteration, l->max_abs_z1, w.max_abs_z1, l->max_abs_u,
                    w.max_abs_u);
    else
      std::snprintf(b, sizeof b, "%5d %14s %14.4e %14s %14.4e\n", w.iteration, "-", w.max_abs_z1, "-", w.max_abs_u);
    os << b;
  }
}

}  // namespace pmilc::replay
