#include "pmilc/replay/verify.hpp"

#include <bit>
#include <chrono>
#include <cmath>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "pmilc/config/reader.hpp"
#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/persistence/state_file.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/theta/theta.hpp"

namespace pmilc::replay {

namespace {

bool same_bits(double a, double b) noexcept { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g (0x%016" PRIx64 ")", v, std::bit_cast<std::uint64_t>(v));
  return b;
}

// The truth of "plant-state" in replay: the state the law saw, as logged (set before each tick).
struct LoggedState final : core::TrueStateSource {
  core::StateEstimate x;
  [[nodiscard]] core::StateEstimate true_state_now() const noexcept override { return x; }
};

struct FileCloser {
  std::FILE* f = nullptr;
  ~FileCloser() { if (f) std::fclose(f); }
};

// Same layout as the recorded config builds (format, law, N, C), else LogError.
void check_layout(const pmilc_lcm::pmilc_buffers_t& b, const core::Controller& law, std::size_t N) {
  const std::size_t C = law.channel_count();
  if (b.format_version != static_cast<std::int32_t>(persistence::kStateFormatVersion))
    throw LogError("pmilc-replay: buffers of trial " + std::to_string(b.trial) + ": format version " +
                   std::to_string(b.format_version) + ", this pmilc-replay reads " +
                   std::to_string(persistence::kStateFormatVersion));
  if (b.controller_kind != core::to_string(law.kind()) || static_cast<std::size_t>(b.n) != N ||
      static_cast<std::size_t>(b.c) != C)
    throw LogError("pmilc-replay: buffers of trial " + std::to_string(b.trial) + " are " + b.controller_kind + " N=" +
                   std::to_string(b.n) + " C=" + std::to_string(b.c) + ", the recorded config builds " +
                   std::string(core::to_string(law.kind())) + " N=" + std::to_string(N) + " C=" + std::to_string(C));
}

// M equals the logged buffers bit for bit; else the first differing channel and phase.
bool equal_bits(const Eigen::MatrixXd& M, const pmilc_lcm::pmilc_buffers_t& b, std::size_t& bad_ch, std::size_t& bad_k) {
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(M.cols()); ++ch)
    for (std::size_t k = 0; k < static_cast<std::size_t>(M.rows()); ++k)
      if (!same_bits(M(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)), b.data[ch][k])) {
        bad_ch = ch;
        bad_k = k;
        return false;
      }
  return true;
}

std::FILE* open_verify_csv(const std::string& dir) {
  if (dir.empty()) return nullptr;
  std::filesystem::create_directories(dir);
  const std::string p = dir + "/replay-verify.csv";
  std::FILE* f = std::fopen(p.c_str(), "w");
  if (!f) throw LogError("pmilc-replay: --csv " + dir + ": cannot write " + p);
  std::fputs("trial,k,x1,x2,u_logged,u_replayed,u_ilc_logged,u_ilc_replayed,u_robust_logged,u_robust_replayed\n", f);
  return f;
}

// The first field (in data-flow order: estimator → reference → z1, z2 → θ̂ (16c) → u_ilc (16b) → u_r (16a)
// → u (16)) whose replayed value differs from the logged one in any bit.
struct Field {
  const char* name;
  double logged;
  double replayed;
};
std::optional<Field> first_difference(const pmilc_lcm::pmilc_state_t& m, const core::TickInput& lin,
                                      const core::TickOutput& out) {
  const Field fields[] = {
      {"x1 (estimator)", m.x1, lin.x.x1},   {"x2 (estimator)", m.x2, lin.x.x2}, {"x_r1 (reference)", m.x_r1, lin.ref.x1},
      {"x_r2 (reference)", m.x_r2, lin.ref.x2}, {"z1", m.z1, out.z1},          {"z2", m.z2, out.z2},
      {"theta_hat_1", m.theta_hat[0], out.theta_hat(0)}, {"theta_hat_2", m.theta_hat[1], out.theta_hat(1)},
      {"u_ilc", m.u_ilc, out.u_ilc},       {"u_robust", m.u_robust, out.u_robust}, {"u", m.u, out.u}};
  for (const Field& f : fields)
    if (!same_bits(f.logged, f.replayed)) return f;
  return std::nullopt;
}

std::string difference_message(const pmilc_lcm::pmilc_state_t& m, const core::TickOutput& out, const Field& f) {
  return "trial " + std::to_string(m.trial) + ", k " + std::to_string(m.k) + ": u logged " + num(m.u) + " Pa, replayed " +
         num(out.u) + " Pa" + (same_bits(m.u, out.u) ? " (equal)" : "") + "\n  first differing intermediate: " + f.name +
         ": logged " + num(f.logged) + ", replayed " + num(f.replayed);
}

bool same_model(const theta::Theta& a, const theta::Theta& b) noexcept {
  return same_bits(a.spring_scale, b.spring_scale) && same_bits(a.damping_scale, b.damping_scale) &&
         same_bits(a.lag_s, b.lag_s);
}

}  // namespace

theta::Theta logged_theta(const pmilc_lcm::pmilc_buffers_t& b) {
  return theta::Theta{b.theta_spring_scale, b.theta_damping_scale, b.theta_lag_s, b.theta_fitted_trial,
                      b.theta_applied_trial};
}

daemon::DaemonConfig logged_config(const LogIndex& ix) {
  if (!ix.config) {
    const std::string beside = ix.path + ".toml";
    if (!std::filesystem::exists(beside))
      throw LogError("pmilc-replay: " + ix.path + ": no " + ix.prefix + "CONFIG record in the log (a pmilcd before "
                     "log format 1, or the logger started late) and no " + beside + " beside it: put the run's config there");
    return daemon::load_daemon_config(beside);
  }
  const pmilc_lcm::pmilc_config_t& c = *ix.config;
  if (c.log_format_version != pmilc_lcm::pmilc_config_t::LOG_FORMAT_VERSION)
    throw LogError("pmilc-replay: " + ix.path + ": log format version " + std::to_string(c.log_format_version) +
                   ", this pmilc-replay reads version " + std::to_string(pmilc_lcm::pmilc_config_t::LOG_FORMAT_VERSION));
  if (c.state_format_version != static_cast<std::int32_t>(persistence::kStateFormatVersion))
    throw LogError("pmilc-replay: " + ix.path + ": buffer format version " + std::to_string(c.state_format_version) +
                   ", this pmilc-replay reads version " + std::to_string(persistence::kStateFormatVersion));
  const auto h = persistence::fnv1a64(reinterpret_cast<const unsigned char*>(c.text.data()), c.text.size());
  if (static_cast<std::int64_t>(h) != c.text_hash)
    throw LogError("pmilc-replay: " + ix.path + ": the recorded config text does not match its hash (corrupt record)");
  daemon::DaemonConfig cfg = daemon::read_daemon_config(config::Document::parse(c.text, c.source_path + " (from the log)"));
  if (static_cast<std::int64_t>(daemon::settings_hash(cfg.scenario)) != c.settings_hash)
    throw LogError("pmilc-replay: " + ix.path + ": this build derives another settings hash from the recorded config "
                   "(reference sampling or model changed since the run): replay it with the pmilc-replay of that build");
  return cfg;
}

VerifyResult verify(const LogIndex& ix, const VerifyOptions& o) {
  const daemon::DaemonConfig cfg = logged_config(ix);
  const config::Scenario& s = cfg.scenario;
  if (cfg.telemetry.decimation != 1)
    throw LogError("pmilc-replay: telemetry.decimation = " + std::to_string(cfg.telemetry.decimation) +
                   ": the log holds every " + std::to_string(cfg.telemetry.decimation) +
                   "th tick only; --verify needs decimation = 1 (what-if replay works)");
  if (ix.buffers_offset.empty())
    throw LogError("pmilc-replay: " + ix.path + ": no " + ix.prefix + "BUFFERS in the log: no trial can be replayed "
                   "(start lcm-logger before pmilcd; trials with buffers: none)");
  std::int64_t first = o.from_trial != 0 ? o.from_trial : first_replayable_trial(ix);
  const auto buf = load_buffers(ix, first);
  if (!buf)
    throw LogError("pmilc-replay: trial " + std::to_string(first) + " has no logged buffers; replayable trials: " +
                   replayable_trials(ix));
  // θ̂ (issue 14): replay does not fit, it rebuilds the law the daemon ran from the θ̂ logged with each
  // trial's buffers, so a swap the daemon's worker deferred replays exactly as it happened.
  theta::Theta replay_theta = theta::initial_theta(s);
  if (buf->has_theta) replay_theta = logged_theta(*buf);
  std::unique_ptr<core::Controller> law =
      buf->has_theta ? theta::make_theta_law(s, replay_theta) : laws::make_controller(s);
  // "plant-state": the law saw the true state, which the log holds (x1, x2): the truth of replay.
  LoggedState logged;
  std::unique_ptr<core::VelocityEstimator> est = laws::make_estimator(s, &logged);
  const bool stateful = s.estimator.kind != config::EstimatorKind::plant_state;  // carries state across ticks
  const std::size_t N = s.ticks_per_trial();
  const std::size_t C = law->channel_count();
  check_layout(*buf, *law, N);
  Eigen::MatrixXd& prev = law->memory().previous_trial_mutable();
  for (std::size_t ch = 0; ch < C; ++ch)
    for (std::size_t k = 0; k < N; ++k)
      prev(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch)) = buf->data[ch][k];

  const double P0 = s.plant.P0_Pa;
  const std::int64_t period_ns = s.period_ns();  // as daemon.cpp's LoopSetup
  // The daemon's tick without its supervisor (the logged supervisor state decides learning) and with
  // the logged valve pressure as the estimator's input; the same gap limit as the daemon's.
  pipeline::TickPipeline pipe(pipeline::PipelineParts{
      law.get(), est.get(), nullptr, s.sampled_reference(), P0, first,
      pipeline::estimator_max_gap_ticks(cfg.supervisor.stale_after_ns, period_ns)});
  VerifyResult r;
  r.first_trial = r.last_trial = first;
  FileCloser csv{open_verify_csv(o.csv_dir)};

  bool started = false, estimator_started = false, in_range = false, last_tripped = false;
  std::int64_t prev_trial = 0, cur_trial = 0;
  std::int32_t prev_k = -1;
  bool done = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto stop = [&](VerifyStatus st, std::int64_t trial, std::int32_t k, std::string what, double lv, double rv,
                  std::string msg) {
    r.status = st;
    r.trial = trial;
    r.k = k;
    r.what = std::move(what);
    r.logged = lv;
    r.replayed = rv;
    r.message = std::move(msg);
    done = true;
    return false;
  };

  (void)for_each_state(ix, [&](const pmilc_lcm::pmilc_state_t& m) {
    if (o.to_trial > 0 && m.trial > o.to_trial) return false;
    if (m.k < 0 || static_cast<std::size_t>(m.k) >= N)
      return stop(VerifyStatus::incomplete, m.trial, m.k, "k", 0, 0,
                  "trial " + std::to_string(m.trial) + ": k = " + std::to_string(m.k) + " outside 0.." +
                      std::to_string(N - 1) + " of the recorded config");
    // Every tick from the estimator's start on must be there (it carries state across ticks).
    if (started) {
      const bool next_ok = (m.trial == prev_trial && m.k == prev_k + 1) ||
                           (m.trial == prev_trial + 1 && m.k == 0 && static_cast<std::size_t>(prev_k) == N - 1);
      if (!next_ok && (in_range || stateful))
        return stop(VerifyStatus::incomplete, m.trial, m.k, "missing ticks", 0, 0,
                    "the log skips from trial " + std::to_string(prev_trial) + " k " + std::to_string(prev_k) +
                        " to trial " + std::to_string(m.trial) + " k " + std::to_string(m.k) +
                        " (telemetry drops or logger losses): verified " + std::to_string(r.ticks) + " ticks up to there");
    }
    started = true;
    prev_trial = m.trial;
    prev_k = m.k;
    logged.x = {m.x1, m.x2};
    pipeline::TickIn in;
    in.sample.position_m = m.x1_measured;
    in.sample.sequence = static_cast<std::uint64_t>(m.sample_sequence);
    in.periods = m.sample_periods < 1 ? 1u : static_cast<std::uint32_t>(m.sample_periods);
    if (!estimator_started) {
      if (stateful && (m.k != 0 || m.trial > first))
        throw LogError("pmilc-replay: estimator \"" + std::string(config::to_string(s.estimator.kind)) +
                       "\" carries state across ticks and the log starts at trial " + std::to_string(m.trial) +
                       " k " + std::to_string(m.k) + ", not at the run's first tick: --verify not possible");
      // As control_loop.cpp at the run's start (the sim's initial sample is the first tick's sample).
      pipe.start(in.sample);
      estimator_started = true;
    }
    // The daemon's call with the logged sequence (a repeat across a sensor gap is not differenced)
    // and periods (a late tick's skipped periods, hardware only).
    if (stateful && m.sample_periods < 1)
      return stop(VerifyStatus::incomplete, m.trial, m.k, "sample_periods", 0, 0,
                  "trial " + std::to_string(m.trial) + ", k " + std::to_string(m.k) + ": sample_periods = " +
                      std::to_string(m.sample_periods) + " (pmilcd logs >= 1): corrupt log");
    (void)pipe.sense(in);
    if (m.trial < first) {
      pipe.set_applied_input(m.valve_pressure - P0);  // what the valve held over the next interval
      return true;
    }
    if (!in_range) {
      if (m.k != 0)
        return stop(VerifyStatus::incomplete, m.trial, m.k, "k", 0, 0,
                    "trial " + std::to_string(first) + " starts at k " + std::to_string(m.k) + " in the log, not 0");
      in_range = true;
      cur_trial = m.trial;
    } else if (m.trial != cur_trial) {
      // Trial boundary: the daemon learns from a trial that ended untripped (and not paused).
      pipe.end_trial(!last_tripped);
      if (const auto b = load_buffers(ix, m.trial)) {
        check_layout(*b, *law, N);
        std::size_t bc = 0, bk = 0, bc2 = 0, bk2 = 0;
        if (!equal_bits(law->memory().previous_trial(), *b, bc, bk)) {
          if (equal_bits(law->memory().current_trial(), *b, bc2, bk2)) {
            law->end_trial();  // the daemon did the other thing (learning paused, or a trip cleared by a reset): swap back
          } else {
            const double lv = b->data[bc][bk];
            const double rv = law->memory().previous(bk, bc);
            return stop(VerifyStatus::differs, m.trial, static_cast<std::int32_t>(bk),
                        "buffers[" + std::string(law->channel_name(bc)) + "]", lv, rv,
                        "trial " + std::to_string(m.trial) + " starts from other buffers than replay computed: " +
                            std::string(law->channel_name(bc)) + " at k " + std::to_string(bk) + ": logged " + num(lv) +
                            ", replayed " + num(rv));
          }
        }
        if (b->has_theta && !same_model(logged_theta(*b), replay_theta)) {  // the daemon swapped θ̂ in here
          replay_theta = logged_theta(*b);
          const std::unique_ptr<core::Controller> built = theta::make_theta_law(s, replay_theta);
          auto* to = dynamic_cast<core::SampledRcilc*>(law.get());
          auto* from = dynamic_cast<core::SampledRcilc*>(built.get());
          if (!to || !from)
            throw LogError("pmilc-replay: trial " + std::to_string(m.trial) + ": θ̂ logged for a law other than rcilc");
          to->exchange_model(*from);
          ++r.theta_swaps;
        }
      }
      cur_trial = m.trial;
    }
    const pipeline::TickResult& res = pipe.act(in);
    pipe.set_applied_input(m.valve_pressure - P0);
    const core::TickInput& lin = res.law_in;
    const core::TickOutput& out = res.law;
    last_tripped = m.supervisor_state == pmilc_lcm::pmilc_state_t::SUPERVISOR_TRIPPED;
    if (csv.f)
      std::fprintf(csv.f, "%" PRId64 ",%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", m.trial, m.k, lin.x.x1,
                   lin.x.x2, m.u, out.u, m.u_ilc, out.u_ilc, m.u_robust, out.u_robust);
    if (const std::optional<Field> f = first_difference(m, lin, out))
      return stop(VerifyStatus::differs, m.trial, m.k, f->name, f->logged, f->replayed, difference_message(m, out, *f));
    ++r.ticks;
    r.last_trial = m.trial;
    return true;
  });
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!done) {
    if (!in_range) {
      r.status = VerifyStatus::incomplete;
      r.message = "no ticks of trial " + std::to_string(first) + " in the log";
    } else {
      r.status = VerifyStatus::identical;
      r.message = "bit-identical: trials " + std::to_string(r.first_trial) + "-" + std::to_string(r.last_trial) + ", " +
                  std::to_string(r.ticks) + " ticks (u, z1, z2, u_ilc, u_robust, theta_hat" +
                  (stateful ? ", estimator x1 x2" : "") + "; buffers at each logged trial start" +
                  (r.theta_swaps > 0 ? "; " + std::to_string(r.theta_swaps) + " θ̂ swaps rebuilt from the log" : std::string()) +
                  ")";
    }
  }
  return r;
}

}  // namespace pmilc::replay
