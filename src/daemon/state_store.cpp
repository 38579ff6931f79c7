#include "pmilc/daemon/state_store.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <system_error>

#include "pmilc/core/model_inverse.hpp"

namespace pmilc::daemon {

namespace fs = std::filesystem;

persistence::StateExpectation expectation(const config::Scenario& s, const core::Controller& law, bool hw_backend) {
  persistence::StateExpectation e;
  e.trial_length = law.memory().trial_length();
  e.channels = law.memory().channels();
  e.dt_s = s.controller.dt_s;
  e.kind = law.kind();
  e.settings_hash = settings_hash(s);
  e.section_fingerprint = section_fingerprint(s, hw_backend);
  e.bounds = channel_bounds(s, law);
  if (const config::ThetaSection& t = s.controller.theta; t.enabled)
    e.theta = persistence::ThetaBounds{t.spring_scale_min, t.spring_scale_max, t.damping_scale_min,
                                       t.damping_scale_max, t.lag_min_s, t.lag_max_s};
  return e;
}

std::vector<persistence::ChannelBound> channel_bounds(const config::Scenario& s, const core::Controller& law) {
  // What each channel of a learned trial can hold under this config (issue 19 item 4). A trial
  // is learned only if the supervisor never tripped in it, so |x1| < ks1 and |x2| < ks2 held.
  const double span_Pa = s.valve.max_Pa - s.valve.min_Pa;
  const double ref1 = std::max(s.constraints.kc1_m, s.constraints.ks1_m);
  const double ref2 = std::max(s.constraints.kc2_mps, s.constraints.ks2_mps);
  std::vector<persistence::ChannelBound> b;
  for (std::size_t c = 0; c < law.channel_count(); ++c) {
    const std::string name(law.channel_name(c));
    persistence::ChannelBound cb{name, std::numeric_limits<double>::infinity(), "finiteness only"};
    if (name == "u_ilc") {
      // The product law projects u_ilc into the valve range (18); the baselines' inputs act through
      // the same valve; the paper law stores proj(u_ilc,i−1) − p·C2·z2 (projected to ±ū_ilc at use):
      // anything beyond the valve's whole span is no input this valve was driven with.
      cb.max_abs = std::max(span_Pa, s.controller.rcilc.u_ilc_bar_Pa);
      cb.why = "the valve span valve.max_Pa − valve.min_Pa = " + config::format_number(span_Pa) + " Pa";
    } else if (name == "theta_hat_1" || name == "theta_hat_2") {
      // (16c) stores proj(θ̂_{i−1}) + q·z2·z̄·sec²(·), projected into the box θ̄ (19) at use; the
      // stored step beyond the box is bounded by the capped gains, 10·θ̄ is the plausibility limit.
      const double bar = name == "theta_hat_1" ? s.controller.rcilc.theta_bar1 : s.controller.rcilc.theta_bar2;
      cb.max_abs = 10.0 * bar;
      cb.why = "10·theta_bar (19) = " + config::format_number(10.0 * bar);
    } else if (name == "e" || name == "z1_position") {
      cb.max_abs = s.constraints.ks1_m + ref1;  // |x_r1 − x1| < kc1 + ks1
      cb.why = "ks1 + max(kc1, ks1) = " + config::format_number(cb.max_abs) + " m";
    } else if (name == "edot") {
      cb.max_abs = s.constraints.ks2_mps + ref2;
      cb.why = "ks2 + max(kc2, ks2) = " + config::format_number(cb.max_abs) + " m/s";
    }
    b.push_back(std::move(cb));
  }
  return b;
}

// One clause naming what changed between the file's settings and these (issue 19 item 8).
std::string what_changed(std::uint32_t file, std::uint32_t now) {
  if (file == 0)
    return "written by an older pmilcd whose settings hash covered only N, dt, kind, P0, the load and the reference: "
           "what else changed cannot be told";
  const std::string c = changed_sections(file, now);
  return c.empty() ? "changed: a setting whose 4-bit section digest did not catch it" : "changed: " + c;
}

std::uint64_t state_file_bytes(const core::Controller& law, bool theta_on) {
  const std::size_t header = theta_on ? persistence::kStateHeaderBytesTheta : persistence::kStateHeaderBytes;
  return header + law.memory().trial_length() * law.memory().channels() * sizeof(double);
}

namespace {

std::string stamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y%m%dT%H%M%SZ", &tm);
  return b;
}

// Keeps a file the daemon will not use: renamed beside itself, never deleted.
std::string set_aside(const fs::path& file, const std::string& tag) {
  const fs::path to = file.string() + "." + tag + "-" + stamp();
  std::error_code ec;
  fs::rename(file, to, ec);
  if (ec) throw StartupError("pmilcd: cannot move " + file.string() + " aside to " + to.string() + ": " + ec.message());
  return to.string();
}

}  // namespace

void warm_start_model_inverse(const config::Scenario& s, core::Controller& law) {
  std::size_t ch = law.channel_count();
  for (std::size_t c = 0; c < law.channel_count(); ++c)
    if (law.channel_name(c) == "u_ilc") ch = c;
  if (ch == law.channel_count())
    throw StartupError("pmilcd: persistence.warm_start = \"model-inverse\": controller " +
                       std::string(core::to_string(law.kind())) + " has no u_ilc channel to warm-start");
  const core::ReferenceTrajectory ref = s.sampled_reference();
  const config::ModelSection m = s.controller_model();  // what the controller believes ([model])
  const core::InverseTrace tr = core::invert_along_reference(m.params, m.P0_Pa, ref);
  const double bound = s.controller.rcilc.u_ilc_bar_Pa;
  Eigen::MatrixXd& prev = law.memory().previous_trial_mutable();
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const double u = tr.P_Pa[k] - m.P0_Pa;
    prev(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)) =
        std::isfinite(u) ? std::clamp(u, -bound, bound) : 0.0;  // (18): |u_ilc| ≤ ū_ilc
  }
}

MemoryStart prepare_memory(const DaemonConfig& cfg, const fs::path& state_dir, bool fresh, core::Controller& law,
                           bool carry_buffers) {
  MemoryStart m;
  const fs::path file = state_dir / cfg.persistence.file;
  persistence::StateExpectation exp = expectation(cfg.scenario, law, cfg.backend == BackendKind::hw);
  exp.accept_settings_change = carry_buffers;
  persistence::LoadResult r = persistence::load_state(file, exp);
  auto start_fresh = [&](const std::string& why) {
    if (cfg.persistence.warm_start == WarmStart::model_inverse) {
      warm_start_model_inverse(cfg.scenario, law);
      m.warm_started = true;
      m.notes.push_back("pmilcd: " + why + "; learning starts from the model inverse (warm start)");
    } else {
      m.notes.push_back("pmilcd: " + why + "; learning starts from zero");
    }
  };

  if (fresh) {
    if (persistence::is_corruption(r.error)) {
      const std::string kept = set_aside(file, "corrupt");
      m.notes.push_back("pmilcd: --fresh: corrupted state file kept as " + kept);
    } else if (r.error != persistence::LoadError::missing) {
      m.notes.push_back("pmilcd: --fresh: " + file.string() + " will be replaced at the first trial boundary");
    }
    start_fresh("--fresh");
    return m;
  }
  if (r.ok()) {
    if (!persistence::restore_previous(r.state, law.memory()))
      throw StartupError("pmilcd: state file " + file.string() + ": dimensions do not fit the controller's memory");
    m.loaded = true;
    m.learned_trial = static_cast<std::int64_t>(r.state.trial_index);
    if (cfg.scenario.controller.theta.enabled) {
      m.theta = r.state.theta;
      if (!m.theta)
        m.notes.push_back("pmilcd: state file " + file.string() +
                          " has no θ̂ (format version 1: written with [controller.theta] off or by an older pmilcd); "
                          "θ̂ starts from the configured model, the buffers are kept");
    } else if (r.state.theta) {
      m.notes.push_back("pmilcd: state file " + file.string() + " holds a θ̂ but [controller.theta] is off: θ̂ ignored, "
                        "the buffers are kept (the next save drops it)");
    }
    m.notes.push_back("pmilcd: resumed from " + file.string() + " (buffers of trial " + std::to_string(m.learned_trial) +
                      "), next trial " + std::to_string(m.learned_trial + 1) +
                      (r.settings_changed ? "; --carry-buffers: carried across a settings change (" +
                                                what_changed(r.file_section_fingerprint, exp.section_fingerprint) + ")"
                                          : std::string()));
    return m;
  }
  if (r.error == persistence::LoadError::missing) {
    start_fresh("no state file " + file.string());
    return m;
  }
  if (persistence::is_mismatch(r.error)) {
    const std::string changed = r.error == persistence::LoadError::mismatch_settings_hash
                                    ? "; " + what_changed(r.file_section_fingerprint, exp.section_fingerprint)
                                    : std::string();
    if (cfg.persistence.on_mismatch == MismatchPolicy::refuse)
      throw StartupError("pmilcd: state file refused (written for other settings): " + r.message + changed +
                         "; start with --fresh, or with --carry-buffers to keep these buffers across a deliberate "
                         "change, or set persistence.on_mismatch = \"ignore\"");
    const std::string kept = set_aside(file, "mismatch");
    start_fresh("warning: state file ignored (other settings, kept as " + kept + "): " + r.message);
    return m;
  }
  if (persistence::is_corruption(r.error))
    throw StartupError("pmilcd: state file rejected (corrupted): " + r.message +
                       "; it is left untouched — inspect it, or start with --fresh to keep it as *.corrupt-<time>");
  throw StartupError("pmilcd: state file unreadable: " + r.message);
}

}  // namespace pmilc::daemon
