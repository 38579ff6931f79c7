#include "pmilc/daemon/telemetry_worker.hpp"

#include <pthread.h>

#include <chrono>

#include "pmilc/daemon/trip_note.hpp"
#include "pmilc/telemetry/convert.hpp"
#include "pmilc/telemetry/publisher.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"

namespace pmilc::daemon {

namespace {
constexpr int kCommandQueueCapacity = 1000;  // messages liblcm queues for PMILC_COMMAND (its default: 30)
}  // namespace

TelemetryWorker::TelemetryWorker(ControlLoop& loop, telemetry::Publisher* pub, PersistenceWorker& persist,
                                 TelemetryWorkerOptions o)
    : loop_(loop), pub_(pub), persist_(persist), o_(std::move(o)) {
  if (o_.commands_enabled && pub_) {
    const std::string channel = o_.channel_prefix + "COMMAND";
    verifier_ = std::make_unique<CommandVerifier>(o_.token, channel, o_.max_age_us, o_.nonce_file);
    if (!verifier_->note().empty()) std::fprintf(stderr, "%s\n", verifier_->note().c_str());
    // liblcm's default queue of 30 messages dropped, silently, what a stall of this thread let pile up
    // (pmilcd_hostile_command_burst: 30 of 150 counted); 1 000 holds any burst the socket buffer does.
    if (lcm::Subscription* sub = pub_->lcm().subscribe(channel, &TelemetryWorker::on_command, this))
      sub->setQueueCapacity(kCommandQueueCapacity);
  }
}

TelemetryWorker::~TelemetryWorker() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void TelemetryWorker::start() {
  running_.store(true);
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-telemetry");  // ps -L / /proc/PID/task/*/comm: which thread is which
    run();
  });
}

void TelemetryWorker::stop_and_flush() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
  drain();
  report_rejections(true);
  report_resets(true);
}

void TelemetryWorker::report_rejections(bool now) {
  // One summary event per second at most (issue 19 item 12: an event per rejected message let a
  // flood of garbage raise the loop's overruns); the first rejection after a quiet second at once.
  const std::uint64_t total = rejected_.load();
  if (total == rejections_reported_) return;
  const std::int64_t t = runtime::monotonic_now_ns();
  if (!now && last_rejection_event_ns_ != 0 && t - last_rejection_event_ns_ < 1'000'000'000) return;
  std::string why;
  for (std::size_t v = 1; v < std::size(rejected_by_); ++v) {
    if (rejected_by_[v] == 0) continue;
    why += (why.empty() ? "" : ", ") + std::string(to_string(static_cast<CommandVerdict>(v))) + " " + std::to_string(rejected_by_[v]);
    rejected_by_[v] = 0;
  }
  info_event(pmilc_lcm::pmilc_event_t::REASON_COMMAND_REJECTED, pmilc_lcm::pmilc_event_t::SEVERITY_WARNING,
             std::to_string(total - rejections_reported_) + " command(s) rejected since the last report (" + why +
                 "); rejected so far: " + std::to_string(total));
  rejections_reported_ = total;
  last_rejection_event_ns_ = t;
}

void TelemetryWorker::report_resets(bool now) {
  const ControlLoop::ResetCounts c = loop_.reset_counts();
  ControlLoop::ResetCounts& r = resets_reported_;
  for (; r.applied < c.applied; ++r.applied) {
    info_event(pmilc_lcm::pmilc_event_t::REASON_RESET, pmilc_lcm::pmilc_event_t::SEVERITY_INFO,
               "reset trip applied (its cause had cleared)");
    std::fprintf(stderr, "pmilcd: reset trip applied (its cause had cleared)\n");
  }
  const std::uint64_t refused = (c.cause_not_cleared - r.cause_not_cleared) + (c.too_soon - r.too_soon) + (c.not_tripped - r.not_tripped);
  if (refused == 0) return;
  const std::int64_t t = runtime::monotonic_now_ns();
  if (!now && last_reset_event_ns_ != 0 && t - last_reset_event_ns_ < 1'000'000'000) return;
  const std::string text =
      std::to_string(refused) + " reset(s) not applied since the last report: cause not cleared " +
      std::to_string(c.cause_not_cleared - r.cause_not_cleared) +
      (c.cause_not_cleared > r.cause_not_cleared
           ? " (" + std::string(supervisor::to_string(static_cast<supervisor::TripReason>(c.last_blocker))) + ")"
           : std::string()) +
      ", within reset_min_interval_s " + std::to_string(c.too_soon - r.too_soon) + ", not tripped " +
      std::to_string(c.not_tripped - r.not_tripped);
  info_event(pmilc_lcm::pmilc_event_t::REASON_COMMAND_REJECTED, pmilc_lcm::pmilc_event_t::SEVERITY_WARNING, text);
  std::fprintf(stderr, "pmilcd: %s\n", text.c_str());
  r = c;
  last_reset_event_ns_ = t;
}

void TelemetryWorker::run() {
  while (running_.load(std::memory_order_relaxed)) {
    drain();
    if (o_.commands_enabled && pub_) {
      (void)pub_->lcm().handleTimeout(5);  // waits for commands at most 5 ms
      report_rejections(false);            // the summary of a burst that has gone quiet
      report_resets(false);
    }
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::vector<TrialStats> TelemetryWorker::history() const {
  std::lock_guard<std::mutex> l(history_mutex_);
  return history_;
}

void TelemetryWorker::print_header(std::FILE* out, bool theta) {
  std::fprintf(out, "%7s %13s %14s %6s %9s %14s ", "trial", "max|z1| [m]", "max|z1'| [m/s]", "viol", "overruns",
               "p99 late [us]");
  // [controller.theta]: the θ̂ the next trial runs with, and the last completed fit's 95 % intervals.
  if (theta) std::fprintf(out, "%7s %7s %8s %-58s ", "theta K", "theta B", "lag [ms]", "last fit: trial, K, B, lag [ms] (95 % intervals)");
  std::fprintf(out, "%s\n", "note");
}

namespace {
// One factor of the last fit: "K [lo,hi]" (×scale, fmt), or "K held" when the trial did not identify it.
void fit_cell(char (&b)[48], const char* name, const pipeline::FitInterval& f, double scale, int digits) {
  if (f.identified)
    std::snprintf(b, sizeof b, "%s [%.*f,%.*f]", name, digits, f.lo * scale, digits, f.hi * scale);
  else
    std::snprintf(b, sizeof b, "%s held", name);
}
}  // namespace

void TelemetryWorker::print_row(std::FILE* out, const TrialStats& s) {
  const char* note = s.tripped ? "TRIPPED (buffers kept)" : (s.learned ? "" : "learning paused");
  std::fprintf(out, "%7lld %13.4e %14.4e %6lld %9lld %14.1f ", static_cast<long long>(s.trial), s.max_abs_z1,
               s.max_abs_z1dot, static_cast<long long>(s.constraint_violations), static_cast<long long>(s.overruns),
               static_cast<double>(s.lateness_p99_ns) * 1e-3);
  if (s.theta.has_theta) {
    const pipeline::ThetaFitReport& f = s.theta.fit;
    char fit[200] = "-", k[48], b[48], lag[48];
    if (f.trial != 0) {
      fit_cell(k, "K", f.spring, 1.0, 4);
      fit_cell(b, "B", f.damping, 1.0, 4);
      fit_cell(lag, "lag", f.lag_s, 1e3, 2);
      std::snprintf(fit, sizeof fit, "t%lld %s %s %s", static_cast<long long>(f.trial), k, b, lag);
    }
    std::fprintf(out, "%7.4f %7.4f %8.3f %-58s ", s.theta.spring_scale, s.theta.damping_scale, s.theta.lag_s * 1e3, fit);
  }
  std::fprintf(out, "%s\n", note);
}

void TelemetryWorker::drain() {
  TrialStats s;
  while (loop_.pop_trial(s)) {
    ++trials_;
    {
      std::lock_guard<std::mutex> l(history_mutex_);
      history_.push_back(s);
    }
    if (o_.table && o_.out) {
      if (!header_printed_) print_header(o_.out, s.theta.has_theta);
      header_printed_ = true;
      print_row(o_.out, s);
      std::fflush(o_.out);
    }
    if (pub_) {
      pmilc_lcm::pmilc_trial_t m;
      m.utime = telemetry::epoch_us_of_mono_us(s.utime_us);
      m.end_mono_us = s.utime_us;
      m.trial = s.trial;
      m.n = s.n;
      m.dt = s.dt_s;
      m.max_abs_z1 = s.max_abs_z1;
      m.max_abs_z1dot = s.max_abs_z1dot;
      m.max_abs_x1 = s.max_abs_x1;
      m.max_abs_x2 = s.max_abs_x2;
      m.constraint_violations = static_cast<std::int32_t>(s.constraint_violations);  // ≤ N ticks
      m.barrier_breaches = static_cast<std::int32_t>(s.barrier_breaches);
      m.max_abs_u = s.max_abs_u;
      m.saturated_fraction = s.n > 0 ? static_cast<double>(s.clamped) / static_cast<double>(s.n) : 0.0;
      m.tv_u = s.tv_u;
      m.e_t = s.E_T;
      m.overruns = s.overruns;
      m.telemetry_drops = static_cast<std::int64_t>(pub_->drops());
      m.lateness_p50_ns = s.lateness_p50_ns;
      m.lateness_p99_ns = s.lateness_p99_ns;
      m.lateness_max_ns = s.lateness_max_ns;
      m.has_theta = s.theta.has_theta;
      m.theta_spring_scale = s.theta.spring_scale;
      m.theta_damping_scale = s.theta.damping_scale;
      m.theta_lag_s = s.theta.lag_s;
      m.theta_fitted_trial = s.theta.fitted_trial;
      m.theta_applied_trial = s.theta.applied_trial;
      m.theta_fit_trial = s.theta.fit.trial;
      const pipeline::FitInterval* f[3] = {&s.theta.fit.spring, &s.theta.fit.damping, &s.theta.fit.lag_s};
      for (int i = 0; i < 3; ++i) {
        m.theta_fit_identified[i] = f[i]->identified;
        m.theta_fit_value[i] = f[i]->value;
        m.theta_fit_lo[i] = f[i]->lo;
        m.theta_fit_hi[i] = f[i]->hi;
      }
      pub_->publish_trial(m);
    }
  }
  EventSlot* e = nullptr;
  while (loop_.pop_event(e)) {
    if (pub_) {
      const auto reason = static_cast<supervisor::TripReason>(e->reason);
      const std::string text = "supervisor trip: " + std::string(supervisor::to_string(reason)) + " at trial " +
                               std::to_string(e->trial) + " k " + std::to_string(e->k) + "; valve at safe pressure; " +
                               stall_note(e->states.data(), e->size, loop_.setup().period_ns);
      pub_->publish_event(telemetry::make_event(e->utime_us, e->trial, e->k, pmilc_lcm::pmilc_event_t::SEVERITY_TRIP,
                                                e->reason, text, e->states.data(), e->size));
    }
    std::fprintf(stderr, "pmilcd: supervisor trip: %s at trial %lld k %d (valve at safe pressure, learning held); %s\n",
                 std::string(supervisor::to_string(static_cast<supervisor::TripReason>(e->reason))).c_str(),
                 static_cast<long long>(e->trial), e->k, stall_note(e->states.data(), e->size, loop_.setup().period_ns).c_str());
    loop_.release_event(e);
  }
}

void TelemetryWorker::info_event(std::int16_t reason, std::int8_t severity, const std::string& text) {
  if (!pub_) return;
  pub_->publish_event(telemetry::make_event(runtime::monotonic_now_ns() / 1000, loop_.next_trial(), 0,
                                            severity, reason, text, nullptr, 0));
}

void TelemetryWorker::on_command(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  SignedCommand c;
  const std::int64_t now_us = telemetry::epoch_now_us();
  CommandVerdict v = verifier_->verify(rbuf->data, static_cast<std::size_t>(rbuf->data_size), now_us, c);
  if (v == CommandVerdict::not_persisted && !verifier_->persist_error().empty())
    std::fprintf(stderr, "pmilcd: command refused: its nonce could not be kept: %s\n", verifier_->persist_error().c_str());
  const char* what = nullptr;
  bool ok = v == CommandVerdict::accepted;
  if (ok) {
    switch (c.command) {
      case pmilc_lcm::pmilc_command_t::COMMAND_RESET_TRIP: ok = loop_.push_command(LoopCommand::reset_trip); what = "reset trip"; break;
      case pmilc_lcm::pmilc_command_t::COMMAND_PAUSE_LEARNING: ok = loop_.push_command(LoopCommand::pause_learning); what = "pause learning"; break;
      case pmilc_lcm::pmilc_command_t::COMMAND_RESUME_LEARNING: ok = loop_.push_command(LoopCommand::resume_learning); what = "resume learning"; break;
      case pmilc_lcm::pmilc_command_t::COMMAND_SAVE_NOW: persist_.request_save(); what = "save now"; break;
      default: ok = false;
    }
  }
  if (!ok) {
    if (v == CommandVerdict::accepted) v = CommandVerdict::busy;
    ++rejected_by_[static_cast<std::size_t>(v)];
    ++rejected_;
    report_rejections(false);
    return;
  }
  ++accepted_;
  // A reset's outcome (applied, or why not) is reported by report_resets(): a flood of valid resets
  // makes one summary per second, not one line per message.
  if (c.command == pmilc_lcm::pmilc_command_t::COMMAND_RESET_TRIP) return;
  info_event(pmilc_lcm::pmilc_event_t::REASON_NONE, pmilc_lcm::pmilc_event_t::SEVERITY_INFO,
             std::string("command accepted: ") + what);
  std::fprintf(stderr, "pmilcd: command accepted: %s\n", what);
}

}  // namespace pmilc::daemon
