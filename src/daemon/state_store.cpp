#include "pmilc/daemon/state_store.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <system_error>

#include "pmilc/core/model_inverse.hpp"

namespace pmilc::daemon {

namespace fs = std::filesystem;

persistence::StateExpectation expectation(const config::Scenario& s, const core::Controller& law) {
  persistence::StateExpectation e;
  e.trial_length = law.memory().trial_length();
  e.channels = law.memory().channels();
  e.dt_s = s.controller.dt_s;
  e.kind = law.kind();
  e.settings_hash = settings_hash(s);
  return e;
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
  const core::InverseTrace tr = core::invert_along_reference(s.plant.params, s.plant.P0_Pa, ref);
  const double bound = s.controller.rcilc.u_ilc_bar_Pa;
  Eigen::MatrixXd& prev = law.memory().previous_trial_mutable();
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const double u = tr.P_Pa[k] - s.plant.P0_Pa;
    prev(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)) =
        std::isfinite(u) ? std::clamp(u, -bound, bound) : 0.0;  // (18): |u_ilc| ≤ ū_ilc
  }
}

MemoryStart prepare_memory(const DaemonConfig& cfg, const fs::path& state_dir, bool fresh, core::Controller& law) {
  MemoryStart m;
  const fs::path file = state_dir / cfg.persistence.file;
  const persistence::StateExpectation exp = expectation(cfg.scenario, law);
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
    m.notes.push_back("pmilcd: resumed from " + file.string() + " (buffers of trial " + std::to_string(m.learned_trial) +
                      "), next trial " + std::to_string(m.learned_trial + 1));
    return m;
  }
  if (r.error == persistence::LoadError::missing) {
    start_fresh("no state file " + file.string());
    return m;
  }
  if (persistence::is_mismatch(r.error)) {
    if (cfg.persistence.on_mismatch == MismatchPolicy::refuse)
      throw StartupError("pmilcd: state file refused (written for other settings): " + r.message +
                         "; start with --fresh or set persistence.on_mismatch = \"ignore\"");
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
