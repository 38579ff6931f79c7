#include "pmilc/daemon/daemon.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <future>
#include <fstream>
#include <sstream>
#include <memory>
#include <thread>

#include "pmilc/daemon/command_auth.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/daemon/identify_mode.hpp"
#include "pmilc/daemon/loop_setup.hpp"
#include "pmilc/daemon/persistence_worker.hpp"
#include "pmilc/daemon/state_store.hpp"
#include "pmilc/daemon/telemetry_worker.hpp"
#include "pmilc/hw/hw_backend.hpp"
#include "pmilc/persistence/state_dir.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/telemetry/convert.hpp"
#include "pmilc/telemetry/publisher.hpp"
#include "pmilc/theta/theta_adapter.hpp"
#include "pmilc_lcm/pmilc_config_t.hpp"

namespace pmilc::daemon {

namespace {

struct Built {
  DaemonConfig cfg;
  std::unique_ptr<core::Controller> law;
  std::unique_ptr<core::VelocityEstimator> estimator;
  std::unique_ptr<hal::Backend> backend;  // the sim or the rig (HwBackend)
  const sim::SimBackend* sim = nullptr;    // the sim (also the truth of "plant-state"); nullptr on hw
  std::unique_ptr<supervisor::Supervisor> sup;
  std::unique_ptr<telemetry::Publisher> pub;
  std::string token;
  std::filesystem::path state_dir;
};

// Everything that can be refused, before anything runs or touches the disk.
Built build(const RunOptions& o) {
  Built b;
  b.cfg = load_daemon_config(o.config_path);
  DaemonConfig& c = b.cfg;
  if (o.backend) c.backend = *o.backend == "hw" ? BackendKind::hw : BackendKind::sim;
  if (o.trials) c.daemon.trials = *o.trials;
  if (o.state_dir) c.persistence.dir = *o.state_dir;
  if (o.lcm_url) c.telemetry.url = *o.lcm_url;
  if (o.link) {  // --link: the hw backend on this link; a config without [backend.hw] takes its defaults
    if (const std::string p = hw::link_problem(*o.link); !p.empty()) throw StartupError("pmilcd: --link: " + p);
    c.backend = BackendKind::hw;
    c.hw.transport.link = *o.link;
  }
  if (o.can_log) {
    if (c.backend != BackendKind::hw) throw StartupError("pmilcd: --can-log: only the hw backend has CAN frames (--link or --backend hw)");
    if (o.can_log->size() < 5 || o.can_log->compare(o.can_log->size() - 4, 4, ".log") != 0)
      throw StartupError("pmilcd: --can-log " + *o.can_log + ": expected a .log file (candump format)");
    c.hw.transport.capture_path = *o.can_log;
  }
  if (o.realtime) c.realtime.enabled = true;
  if (o.cpu) c.realtime.cpu = *o.cpu;
  if (o.priority) c.realtime.priority = *o.priority;
  // --priority below the file's io_priority: the I/O threads stay one below the loop (never above it).
  if (o.priority && c.realtime.io_priority >= c.realtime.priority) c.realtime.io_priority = std::max(0, c.realtime.priority - 1);
  if (c.backend == BackendKind::hw) {
    if (!c.has_hw_section && !o.link)
      throw StartupError("pmilcd: hw backend: " + c.source_file + " has no [backend.hw] section (link, calibration; docs/hardware.md)");
    if (const std::string p = hw_backend_problem(c); !p.empty()) throw StartupError("pmilcd: hw backend: " + p);
  }
  if (c.commands.enabled) b.token = read_token_file(c.commands.token_file);

  if (o.identify) {
    prepare_identification(c);
  } else if (!o.allow_infeasible) {  // issue 15 item 4: against [model], before anything runs
    if (const std::string r = feasibility_refusal(c.scenario); !r.empty())
      throw StartupError("pmilcd: " + r + " (--allow-infeasible runs it anyway)");
  }
  b.law = o.identify ? make_identification_law(c) : laws::make_controller(c.scenario);
  if (c.backend == BackendKind::hw) {
    c.hw.transport.cancel = o.stop;  // the connect wait ends on a stop (issue 19 item 9)
    b.backend = std::make_unique<hw::HwBackend>(c.hw);  // opens the link in configure()
  } else {
    auto simb = std::make_unique<sim::SimBackend>(study::make_sim_settings(c.scenario));
    b.sim = simb.get();
    b.backend = std::move(simb);
  }
  b.estimator = laws::make_estimator(c.scenario, b.sim);  // "plant-state": the sim's truth (hw: refused above)
  try {
    b.sup = std::make_unique<supervisor::Supervisor>(c.supervisor);
  } catch (const std::invalid_argument& e) {
    throw StartupError(std::string("pmilcd: [supervisor]: ") + e.what());
  }
  try {
    telemetry::PublisherConfig pc;
    pc.url = c.telemetry.url;
    pc.channel_prefix = c.telemetry.channel_prefix;
    pc.decimation = c.telemetry.decimation;
    pc.ring_capacity = c.telemetry.ring_capacity;
    b.pub = std::make_unique<telemetry::Publisher>(pc);
  } catch (const std::exception& e) {
    throw StartupError("pmilcd: telemetry.url = " + c.telemetry.url + ": " + e.what());
  }
  b.state_dir = c.persistence.dir;
  return b;
}

// <prefix>CONFIG: the TOML text the run uses, once before the publisher thread starts
// (no other publisher yet), so a log alone rebuilds the law (pmilc-replay, docs/replay.md).
void publish_config_record(telemetry::Publisher& pub, const std::string& path, const config::Scenario& s) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream text;
  text << f.rdbuf();
  pmilc_lcm::pmilc_config_t m;
  m.utime = telemetry::epoch_now_us();
  m.log_format_version = pmilc_lcm::pmilc_config_t::LOG_FORMAT_VERSION;
  m.state_format_version = static_cast<std::int32_t>(persistence::kStateFormatVersion);
  m.settings_hash = static_cast<std::int64_t>(settings_hash(s));
  m.text = text.str();
  m.text_hash = static_cast<std::int64_t>(
      persistence::fnv1a64(reinterpret_cast<const unsigned char*>(m.text.data()), m.text.size()));
  m.source_path = path;
  pub.lcm().publish(pub.channel("CONFIG"), &m);
}

std::string us(std::int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(ns) * 1e-3);
  return buf;
}

// The RT thread's report: exit 3 with one line of every refusal if the start was refused (granted
// items and warnings do not matter then), else 0 and one line per item.
int report_realtime(const RunOptions& o, const runtime::RealtimeReport& rt) {
  if (!rt.ok) {
    std::string why;
    for (const std::string& r : rt.refusals) why += (why.empty() ? "" : "; ") + r;
    std::fprintf(o.err, "pmilcd: realtime refused (realtime.policy = \"enforce\", stopping, nothing was driven): %s\n",
                 why.c_str());
    return 3;
  }
  for (const std::string& g : rt.granted) std::fprintf(o.err, "pmilcd: realtime: %s\n", g.c_str());
  for (const std::string& r : rt.refusals) std::fprintf(o.err, "pmilcd: realtime refused: %s\n", r.c_str());
  for (const std::string& w : rt.warnings) std::fprintf(o.err, "pmilcd: realtime warning: %s\n", w.c_str());
  return 0;
}

// The final summary line (stdout) and, never silent, failed saves and skipped snapshots (stderr).
// Returns the exit status: 4 if a state save failed (the run learned, but the disk did not keep all of it),
// else 5 if a trial ran tripped (issue 19 item 15), else 0.
int print_stop_summary(const RunOptions& o, const ControlLoop& loop, const telemetry::Publisher& pub,
                        const PersistenceWorker& persist, std::int64_t learned_at_start) {
  const runtime::LatencyHistogram& h = loop.run_lateness();
  std::fprintf(o.out,
               "pmilcd: stopped after %lld trials (last %lld), %llu ticks, overruns %llu, lateness p50 %s us p99 %s us "
               "max %s us, trips %llu, telemetry drops %llu, state %s (trial %lld)\n",
               static_cast<long long>(loop.trials_done()), static_cast<long long>(learned_at_start + loop.trials_done()),
               static_cast<unsigned long long>(loop.ticks()), static_cast<unsigned long long>(loop.overruns()),
               us(h.p50()).c_str(), us(h.p99()).c_str(), us(h.max()).c_str(),
               static_cast<unsigned long long>(loop.trip_count()), static_cast<unsigned long long>(pub.drops()),
               persist.file().c_str(), static_cast<long long>(persist.last_saved_trial()));
  std::fflush(o.out);
  int status = 0;
  if (persist.save_failures() > 0) {  // exit 4: the run learned, but the disk did not keep all of it
    std::fprintf(o.err, "pmilcd: %llu state saves failed (exit 4)\n", static_cast<unsigned long long>(persist.save_failures()));
    status = 4;
  }
  if (loop.tripped_trials() > 0) {  // exit 5 (issue 19 item 15): the run did not do its job in every trial
    std::fprintf(o.err, "pmilcd: %lld of %lld trials ran tripped (safe pressure, not learned)%s\n",
                 static_cast<long long>(loop.tripped_trials()), static_cast<long long>(loop.trials_done()),
                 status == 0 ? " (exit 5)" : "");
    if (status == 0) status = 5;
  }
  if (loop.skipped_snapshots() > 0)  // never silent: these trials were learned but not written
    std::fprintf(o.err,
                 "pmilcd: %llu trial snapshots not saved (the persistence worker still held the one before); "
                 "the state file holds trial %lld\n",
                 static_cast<unsigned long long>(loop.skipped_snapshots()), static_cast<long long>(persist.last_saved_trial()));
  return status;
}

// [controller.theta] at the stop, the loop ended: the fit in flight (of the last trial; ≈ 10 ms on
// rig-realistic) is waited for, at most kThetaStopWait, and a θ̂ built but not yet due is swapped in as the
// resumed run's first trial would get it, so the final state file carries the newest θ̂
// (docs/control.md "θ̂ in the trial domain"). Past the bound the file keeps the θ̂ the last trial ran with.
constexpr std::chrono::milliseconds kThetaStopWait{5000};
void settle_theta(theta::ThetaAdapter& t, std::int64_t next_trial, std::FILE* err) {
  using S = theta::ThetaAdapter::Settled;
  const S r = t.settle_at_stop(next_trial, kThetaStopWait);
  const theta::Theta& c = t.current();
  if (r == S::applied)
    std::fprintf(err, "pmilcd: θ̂ of trial %lld's fit applied at the stop (K ×%.6g, B ×%.6g, valve lag %.6g ms): the state "
                 "file carries it for trial %lld\n", static_cast<long long>(c.fitted_trial), c.spring_scale, c.damping_scale,
                 c.lag_s * 1e3, static_cast<long long>(next_trial));
  else if (r == S::timed_out)
    std::fprintf(err, "pmilcd: θ̂: the fit of trial %lld still runs %lld ms after the stop: not saved (the state file "
                 "keeps the θ̂ of trial %lld); exiting waits for it to end\n", static_cast<long long>(t.pending_trial()),
                 static_cast<long long>(kThetaStopWait.count()), static_cast<long long>(c.fitted_trial));
}

// The set-up, or the one line that refuses it (exit 2). The refusal crosses from the set-up thread below
// as text, not as the exception: an exception handed through a std::future is freed by whichever thread
// drops the last reference (libstdc++'s reference count, invisible to TSan: pmilcd_bad_input's `--backend
// hw` refusal raced the detached thread's release of the runtime_error against the main thread's print).
struct BuildOutcome {
  Built built;
  std::string refusal;  // non-empty: the line to print, nothing was built
};

BuildOutcome build_or_refusal(const RunOptions& o) {
  auto refused = [](std::string line) {  // never an empty refusal: that would read as "built"
    return BuildOutcome{{}, line.empty() || line == "pmilcd: " ? std::string("pmilcd: set-up refused (no reason given)") : line};
  };
  try {
    return {build(o), {}};
  } catch (const config::ConfigError& e) {
    return refused(e.what());
  } catch (const StartupError& e) {
    return refused(e.what());
  } catch (const std::exception& e) {
    return refused(std::string("pmilcd: ") + e.what());
  }
}

// build() in a thread while the main thread watches the stop flag (issue 19 item 9): the set-up of a long
// trial (rcilc's schedule at N = 600 000: ≈ 7 s) is not interruptible inside the law's constructor, so a
// stop abandons it — nothing has touched the disk or the valve yet — and the process ends at once.
BuildOutcome build_watching_stop(const RunOptions& o) {
  if (!o.stop) return build_or_refusal(o);
  auto task = std::make_shared<std::packaged_task<BuildOutcome()>>([&o] { return build_or_refusal(o); });
  std::future<BuildOutcome> done = task->get_future();
  std::thread([task] { (*task)(); }).detach();
  while (done.wait_for(std::chrono::milliseconds(10)) != std::future_status::ready) {
    if (o.stop->load(std::memory_order_relaxed)) {
      std::fprintf(o.err, "pmilcd: stopped during set-up (nothing was driven, nothing written)\n");
      std::fflush(nullptr);
      std::_Exit(0);  // the detached set-up still holds `o`: no return through its destructors
    }
  }
  return done.get();
}

bool stop_requested(const RunOptions& o) { return o.stop && o.stop->load(std::memory_order_relaxed); }

}  // namespace

int run(const RunOptions& o) {
  BuildOutcome outcome = build_watching_stop(o);
  if (!outcome.refusal.empty()) {
    std::fprintf(o.err, "%s\n", outcome.refusal.c_str());
    return 2;
  }
  Built& b = outcome.built;
  DaemonConfig& c = b.cfg;
  const config::Scenario& s = c.scenario;

  // The state directory: usable (a probe file of the state file's size) and ours alone for the
  // daemon's life, checked before the state file is even read (issue 19 items 3, 7, 11).
  persistence::StateDirLock state_lock;
  MemoryStart mem;  // --identify: no state directory, no state file read or written (the learned buffers untouched)
  if (o.identify) {
  } else if (const std::string why = persistence::open_state_dir(b.state_dir, c.persistence.file,
                                                          state_file_bytes(*b.law, s.controller.theta.enabled), state_lock);
      !why.empty()) {
    std::fprintf(o.err, "pmilcd: %s\n", why.c_str());
    return 2;
  } else {
    try {
      mem = prepare_memory(c, b.state_dir, o.fresh, *b.law, o.carry_buffers);
    } catch (const StartupError& e) {
      std::fprintf(o.err, "%s\n", e.what());
      return 2;
    }
  }
  for (const std::string& n : s.notices) std::fprintf(o.err, "%s\n", n.c_str());
  if (!o.quiet && !s.model_notice.empty()) std::fprintf(o.err, "%s\n", s.model_notice.c_str());  // --quiet: errors only
  for (const std::string& n : mem.notes) std::fprintf(o.err, "%s\n", n.c_str());

  // --realtime: memory is locked here, before the link opens, not by the loop thread at its start:
  // mlockall(MCL_CURRENT) populates every mapping (7–11 ms under load here, strace), and done while the hw
  // link streamed it was most likely behind a sensor-stale trip at trial 1 k 1 (issue 17 item 2, session 7).
  // Refused here, the loop's own request tries again and reports under realtime.policy as before.
  bool memory_locked_early = false;
  if (c.realtime.enabled && c.realtime.lock_memory) {
    runtime::RealtimeRequest lock;
    lock.lock_memory = true;
    lock.priority = 0;
    const runtime::RealtimeReport r = runtime::apply_realtime(lock);
    memory_locked_early = r.refusals.empty();
    if (memory_locked_early)
      for (const std::string& g : r.granted) std::fprintf(o.err, "pmilcd: realtime: %s\n", g.c_str());
  }

  // --realtime: this thread, and so every thread it starts from here on (they inherit its policy:
  // the hw link's receive thread in configure(), the publisher, the telemetry/command receiver, state
  // saving), runs SCHED_FIFO io_priority; the loop thread then raises itself to realtime.priority.
  if (c.realtime.enabled && c.realtime.io_priority > 0) {
    runtime::RealtimeRequest io;
    io.lock_memory = false;
    io.priority = c.realtime.io_priority;
    io.policy = c.realtime.policy;
    const runtime::RealtimeReport r = runtime::apply_realtime(io);
    for (const std::string& g : r.granted)
      std::fprintf(o.err, "pmilcd: realtime: I/O threads (LCM publish/receive, hw link, state saving): %s\n", g.c_str());
    for (const std::string& f : r.refusals)
      std::fprintf(o.err, "pmilcd: realtime refused: I/O threads (realtime.io_priority): %s%s\n", f.c_str(),
                   r.ok ? "; they run SCHED_OTHER" : " (realtime.policy = \"enforce\", stopping, nothing was driven)");
    if (!r.ok) {
      state_lock.release_and_remove_if_created_empty();  // a refused start leaves no directory it made
      return 3;
    }
  }

  std::string err;
  // hw: configure() opens the link and waits (startup_timeout_s) for the node's first sample; a stop
  // (SIGTERM) ends that wait at once, before anything but nothing was sent (issue 19 item 9).
  const bool configured = !stop_requested(o) && b.backend->configure(&err);
  if (stop_requested(o)) {
    std::fprintf(o.err, "pmilcd: stopped during set-up%s (the valve was never enabled, nothing written)\n",
                 c.backend == BackendKind::hw ? " / the hw connect wait" : "");
    b.backend->close();
    state_lock.release_and_remove_if_created_empty();
    return 0;
  }
  if (!configured || !b.backend->activate(&err)) {
    std::fprintf(o.err, "pmilcd: %s backend: %s\n", std::string(b.backend->name()).c_str(), err.c_str());
    b.backend->close();
    return 2;
  }

  // [controller.theta]: θ̂ from the state file (or the configured model); the law's model rebuilt from it
  // (its learned memory kept), and the worker that fits each trial off the RT thread (src/theta).
  std::unique_ptr<theta::ThetaAdapter> theta_fit;
  if (s.controller.theta.enabled && !o.identify) {  // --identify runs its own law, no θ̂
    const theta::Theta configured_theta = theta::initial_theta(s);
    theta::Theta start = configured_theta;
    if (mem.theta)
      start = theta::Theta{mem.theta->spring_scale, mem.theta->damping_scale, mem.theta->lag_s, mem.theta->fitted_trial,
                           mem.theta->applied_trial};
    try {
      if (start.spring_scale != configured_theta.spring_scale || start.damping_scale != configured_theta.damping_scale ||
          start.lag_s != configured_theta.lag_s) {
        const std::unique_ptr<core::Controller> built = theta::make_theta_law(s, start);
        dynamic_cast<core::SampledRcilc&>(*b.law).exchange_model(dynamic_cast<core::SampledRcilc&>(*built));
      }
      theta_fit = std::make_unique<theta::ThetaAdapter>(s, *b.law, start, theta::ThetaMode::worker);
    } catch (const std::exception& e) {
      std::fprintf(o.err, "pmilcd: [controller.theta]: %s\n", e.what());
      b.backend->close();
      return 2;
    }
    std::fprintf(o.err, "pmilcd: θ̂ K ×%.6g, B ×%.6g, valve lag %.6g ms (%s)\n", start.spring_scale, start.damping_scale,
                 start.lag_s * 1e3, mem.theta ? "from the state file" : "the configured model");
  }

  LoopSetup ls = make_loop_setup(c, LoopParts{b.backend.get(), b.law.get(), b.estimator.get(), b.sup.get(), b.pub.get(),
                                              b.sim != nullptr});
  ls.learned_trial = mem.learned_trial;
  ls.first_trial = mem.learned_trial + 1;
  ls.probe = o.probe;
  ls.probe_ctx = o.probe_ctx;
  ls.trial_observer = theta_fit.get();
  if (memory_locked_early) ls.realtime.lock_memory = false;  // MCL_FUTURE covers what is mapped from here on
  std::unique_ptr<ControlLoop> loop;
  try {
    loop = std::make_unique<ControlLoop>(std::move(ls));
  } catch (const std::exception& e) {
    std::fprintf(o.err, "pmilcd: %s\n", e.what());
    return 2;
  }

  std::FILE* errf = o.err;
  PersistenceWorker persist(*loop, *b.law, expectation(s, *b.law, c.backend == BackendKind::hw), b.state_dir, c.persistence.file, b.pub.get(),
                            [errf](const std::string& m) {
                              std::fprintf(errf, "pmilcd: warning: state not saved (learning continues in memory): %s\n",
                                           m.c_str());
                            });
  TelemetryWorkerOptions to;
  to.table = c.daemon.table && !o.quiet;
  to.out = o.out;
  to.commands_enabled = c.commands.enabled;
  to.token = b.token;
  to.max_age_us = c.commands.max_age_us;
  to.nonce_file = b.state_dir / "command.nonce";  // under the state dir's lock: one daemon's
  to.channel_prefix = c.telemetry.channel_prefix;
  TelemetryWorker tele(*loop, b.pub.get(), persist, to);

  if (stop_requested(o)) {  // a stop during set-up: no tick runs, so no live setpoint is ever sent
    std::fprintf(o.err, "pmilcd: stopped during set-up (the valve was never enabled, nothing written)\n");
    b.backend->enter_safe_state();
    b.backend->close();
    state_lock.release_and_remove_if_created_empty();
    return 0;
  }
  publish_config_record(*b.pub, o.config_path, s);
  b.pub->start();
  if (!o.identify) persist.start();  // publishes the buffers the first trial reads
  tele.info_event(pmilc_lcm::pmilc_event_t::REASON_STARTED, pmilc_lcm::pmilc_event_t::SEVERITY_INFO,
                  "pmilcd started: " + std::string(core::to_string(b.law->kind())) + ", N = " +
                      std::to_string(loop->setup().reference.size()) + ", first trial " +
                      std::to_string(mem.learned_trial + 1));
  if (mem.loaded)
    tele.info_event(pmilc_lcm::pmilc_event_t::REASON_STATE_LOADED, pmilc_lcm::pmilc_event_t::SEVERITY_INFO,
                    mem.notes.empty() ? "state loaded" : mem.notes.front());
  tele.start();

  const int code = report_realtime(o, loop->start());
  if (code == 0 && !o.quiet && o.identify) {  // the law named by the config does not run: say what does
    std::fprintf(o.err, "pmilcd: running the identification experiment (at most %.0f s) on the %s backend; LCM %s\n",
                 c.scenario.identify.max_total_s, std::string(b.backend->name()).c_str(), c.telemetry.url.c_str());
  } else if (code == 0 && !o.quiet) {
    std::fprintf(o.err, "pmilcd: running %s on the %s backend, trial %lld onward, %s; LCM %s\n",
                 std::string(core::to_string(b.law->kind())).c_str(), std::string(b.backend->name()).c_str(), static_cast<long long>(mem.learned_trial + 1),
                 c.daemon.trials > 0 ? (std::to_string(c.daemon.trials) + " trials").c_str() : "until SIGINT/SIGTERM",
                 c.telemetry.url.c_str());
  }
  while (code == 0 && !loop->finished() && !(o.stop && o.stop->load(std::memory_order_relaxed)) &&
         !(o.identify && (identification_done(*b.law) || loop->trip_count() > 0)))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  loop->request_stop();
  loop->join();
  if (theta_fit && code == 0) settle_theta(*theta_fit, loop->next_trial(), o.err);
  // Safe state first, then the bookkeeping.
  b.backend->enter_safe_state();
  (void)b.backend->deactivate(nullptr);
  tele.stop_and_flush();
  if (o.identify) {
  } else if (code == 0) {
    persist.stop_and_flush();  // a refused start (exit 3) ran no trial: it writes no state file
  } else {
    state_lock.release_and_remove_if_created_empty();  // … and leaves no directory it made
  }
  std::string stopped = "pmilcd stopped";
  if (const auto* hwb = dynamic_cast<const hw::HwBackend*>(b.backend.get())) {  // link counters (issue 7)
    stopped += "; " + hw::summary(hwb->counters());
    std::fprintf(o.err, "pmilcd: %s\n", hw::summary(hwb->counters()).c_str());
  }
  tele.info_event(pmilc_lcm::pmilc_event_t::REASON_STOPPED, pmilc_lcm::pmilc_event_t::SEVERITY_INFO, stopped);
  b.pub->stop();
  b.backend->close();
  if (code != 0) return code;
  if (o.identify) return print_identification_summary(o.out, o.err, *b.law, loop->trip_count(), loop->ticks());

  return print_stop_summary(o, *loop, *b.pub, persist, mem.learned_trial);
}

}  // namespace pmilc::daemon
