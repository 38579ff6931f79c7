#include "pmilc/replay/what_if.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include "pmilc/config/reader.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/replay/verify.hpp"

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

  std::int64_t first = o.from_trial != 0 ? o.from_trial : first_replayable_trial(ix);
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

  // Closed loop by study::run_study (same tick order, same metrics on the true state), from
  // the logged buffers when their layout fits the what-if law.
  const std::size_t N = s.ticks_per_trial();
  study::StudyOptions so;
  so.first_trial = static_cast<int>(first);
  so.iterations = static_cast<int>(last - first + 1);
  const auto b = load_buffers(ix, first);
  // [controller.theta] in the what-if config: θ̂ starts from the θ̂ the logged trial ran with (logged with
  // its buffers) when it lies in the what-if box, so the what-if law starts where the daemon's model was.
  theta::Theta start_theta;
  if (s.controller.theta.enabled) {
    if (b && b->has_theta) {
      const theta::Theta t = logged_theta(*b);
      const std::string out = theta::outside_box(t, s.controller.theta);
      char m[160];
      std::snprintf(m, sizeof m, "K ×%.6g, B ×%.6g, valve lag %.6g ms", t.spring_scale, t.damping_scale, t.lag_s * 1e3);
      if (out.empty()) {
        start_theta = t;
        so.theta_start = &start_theta;
        res.notes.push_back("θ̂: starts from the logged θ̂ of trial " + std::to_string(first) + " (" + m + ")");
      } else {
        res.notes.push_back("θ̂: the logged θ̂ of trial " + std::to_string(first) + " (" + m + ") is not used (" + out +
                            "): θ̂ starts from the what-if config's model");
      }
    } else {
      res.notes.push_back("θ̂: the log has no θ̂ for trial " + std::to_string(first) + ": θ̂ starts from the what-if config's model");
    }
  } else if (b && b->has_theta) {
    res.notes.push_back("θ̂: the log's θ̂ is not used ([controller.theta] is off in the what-if config)");
  }
  so.prepare_law = [&](core::Controller& law) {
    if (!b) return;
    bool fits = static_cast<std::size_t>(b->n) == N && static_cast<std::size_t>(b->c) == law.channel_count();
    for (std::size_t ch = 0; fits && ch < law.channel_count(); ++ch) fits = b->channel_names[ch] == law.channel_name(ch);
    if (fits) {
      Eigen::MatrixXd& prev = law.memory().previous_trial_mutable();
      for (std::size_t ch = 0; ch < law.channel_count(); ++ch)
        for (std::size_t k = 0; k < N; ++k) prev(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)) = b->data[ch][k];
      res.notes.push_back("memory: the logged buffers of trial " + std::to_string(first) + " (" + b->controller_kind + ")");
    } else {
      res.notes.push_back("memory: zero (the logged buffers are " + b->controller_kind + ", N " + std::to_string(b->n) +
                          ", " + std::to_string(b->c) + " channels; " + res.law + " needs N " + std::to_string(N) + ", " +
                          std::to_string(law.channel_count()) + " channels)");
    }
  };
  FileCloser csv;
  if (!o.csv_dir.empty()) {
    so.on_tick = [&](const study::StudyTick& r) {
      if (r.k == 0) {  // one file per trial
        if (r.trial == so.first_trial) std::filesystem::create_directories(o.csv_dir);
        if (csv.f) std::fclose(csv.f);
        const std::string p = o.csv_dir + "/whatif-trial" + std::to_string(r.trial) + ".csv";
        csv.f = std::fopen(p.c_str(), "w");
        if (!csv.f) throw LogError("pmilc-replay: --csv: cannot write " + p);
        std::fputs("t,k,x1,x2,x_r1,x_r2,u,u_ilc,u_robust\n", csv.f);
      }
      std::fprintf(csv.f, "%.9g,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", r.t_s, r.k, r.x1_m, r.x2_mps, r.x_r1_m,
                   r.x_r2_mps, r.u_Pa, r.u_ilc_Pa, r.u_robust_Pa);
    };
  }
  study::StudyResult sr = study::run_study(s, so);
  res.what_if = std::move(sr.trials);
  for (const study::TrialMetrics& m : res.what_if) {
    const auto it = ix.trials.find(m.iteration);
    if (it != ix.trials.end()) res.logged.push_back(from_log(it->second));
  }
  res.ticks = static_cast<std::int64_t>(N * res.what_if.size());
  res.seconds = sr.loop_time_s;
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
