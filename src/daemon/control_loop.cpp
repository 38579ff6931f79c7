#include "pmilc/daemon/control_loop.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "pmilc/telemetry/publisher.hpp"

namespace pmilc::daemon {

namespace {
constexpr std::size_t kTrialRing = 64;    // trial summaries waiting for the worker
constexpr std::size_t kCommandRing = 16;

std::size_t pow2_at_least(std::size_t n) {
  std::size_t p = 2;
  while (p < n) p <<= 1;
  return p;
}
}  // namespace

ControlLoop::ControlLoop(LoopSetup setup)
    : s_(std::move(setup)),
      N_(s_.reference.size()),
      clock_(s_.period_ns),
      pipe_(pipeline::PipelineParts{s_.law, s_.estimator, s_.supervisor, s_.reference, s_.p0_Pa, s_.first_trial,
                                    pipeline::estimator_max_gap_ticks(
                                        s_.supervisor ? s_.supervisor->config().stale_after_ns : s_.period_ns, s_.period_ns)}),
      acc_(s_.metrics),
      trial_lateness_(1000, 20000),  // 1 µs bins up to 20 ms
      run_lateness_(1000, 20000),
      trials_(kTrialRing),
      events_(pow2_at_least(s_.event_slots + 1)),
      free_events_(pow2_at_least(s_.event_slots + 1)),
      commands_(kCommandRing),
      slots_(s_.event_slots) {
  if (!s_.backend || !s_.supervisor) throw std::invalid_argument("control loop: backend and supervisor are required");
  for (EventSlot& e : slots_) {
    e.states.resize(s_.supervisor->config().history_capacity);
    (void)free_events_.try_push(&e);
  }
  snap_.assign(s_.law->memory().previous_trial().size(), 0.0);
  // ≥ 4·C values per tick finishes the copy of N·C values within N/4 ticks (never spans a boundary).
  snap_chunk_ = std::max<std::size_t>(256, 4 * s_.law->memory().channels());
  pipe_.set_observer(s_.trial_observer);
  learned_trial_ = s_.learned_trial;
  learned_.store(s_.learned_trial, std::memory_order_relaxed);
  next_.store(s_.first_trial, std::memory_order_relaxed);
}

ControlLoop::~ControlLoop() {
  request_stop();
  join();
}

runtime::RealtimeReport ControlLoop::start() {
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-loop");  // ps -L / /proc/PID/task/*/comm: which thread is which
    thread_main();
  });
  while (rt_state_.load(std::memory_order_acquire) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return rt_report_;
}

void ControlLoop::join() {
  if (thread_.joinable()) thread_.join();
}

bool ControlLoop::acquire_snapshot(BoundarySnapshot& out) const noexcept {
  if (snap_state_.load(std::memory_order_acquire) != kSnapPublished) return false;
  out = snap_meta_;
  return true;
}

BoundarySnapshot ControlLoop::quiescent_snapshot() const noexcept {
  BoundarySnapshot b;
  b.seq = seq_.load(std::memory_order_relaxed);
  b.data = s_.law->memory().previous_trial().data();
  b.size = static_cast<std::size_t>(s_.law->memory().previous_trial().size());
  b.learned_trial = learned_.load(std::memory_order_relaxed);
  b.next_trial = next_.load(std::memory_order_relaxed);
  return b;
}

// RT, at a trial boundary: start copying the (now read-only) previous-trial buffers,
// unless the worker still holds the last snapshot.
void ControlLoop::begin_snapshot(std::int64_t learned, std::int64_t next) noexcept {
  if (snap_copying_ || snap_state_.load(std::memory_order_acquire) != kSnapFree) {
    skipped_snaps_.fetch_add(1, std::memory_order_relaxed);
    snap_copying_ = false;
    return;
  }
  snap_meta_.seq = boundaries_;
  snap_meta_.data = snap_.data();
  snap_meta_.size = snap_.size();
  snap_meta_.learned_trial = learned;
  snap_meta_.next_trial = next;
  snap_pos_ = 0;
  snap_copying_ = true;
}

// RT, every tick while copying: one chunk; publishes when complete.
void ControlLoop::copy_snapshot_chunk() noexcept {
  if (!snap_copying_) return;
  const double* src = s_.law->memory().previous_trial().data();
  const std::size_t n = std::min(snap_chunk_, snap_.size() - snap_pos_);
  std::copy(src + snap_pos_, src + snap_pos_ + n, snap_.data() + snap_pos_);
  snap_pos_ += n;
  if (snap_pos_ == snap_.size()) {
    snap_copying_ = false;
    snap_state_.store(kSnapPublished, std::memory_order_release);
  }
}

void ControlLoop::thread_main() noexcept {
  if (s_.realtime_requested) rt_report_ = runtime::apply_realtime(s_.realtime);
  if (!rt_report_.ok) {
    finished_.store(true, std::memory_order_release);
    rt_state_.store(2, std::memory_order_release);
    return;
  }
  rt_state_.store(1, std::memory_order_release);
  run_ticks();
  s_.backend->enter_safe_state();
  finished_.store(true, std::memory_order_release);
}

ControlLoop::ResetCounts ControlLoop::reset_counts() const noexcept {
  ResetCounts c;
  c.applied = resets_applied_.load(std::memory_order_relaxed);
  c.cause_not_cleared = resets_blocked_.load(std::memory_order_relaxed);
  c.too_soon = resets_too_soon_.load(std::memory_order_relaxed);
  c.not_tripped = resets_not_tripped_.load(std::memory_order_relaxed);
  c.last_blocker = last_blocker_.load(std::memory_order_relaxed);
  return c;
}

// RT: RESET_TRIP on the last tick's sample, estimate and reference — only when the cause has cleared
// and not within reset_min_interval of the last applied one; otherwise counted, the trip stays latched.
void ControlLoop::reset_trip(const hal::SensorSample& last) noexcept {
  supervisor::Supervisor& sup = *s_.supervisor;
  if (!sup.tripped()) {
    resets_not_tripped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (last_reset_ns_ != 0 && now_ns_ - last_reset_ns_ < s_.reset_min_interval_ns) {
    resets_too_soon_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const pipeline::TickResult& prev = pipe_.last();
  if (const supervisor::TripReason why = sup.reset_blocker(last, prev.law_in.x, prev.law_in.ref);
      why != supervisor::TripReason::none) {
    last_blocker_.store(static_cast<std::int16_t>(why), std::memory_order_relaxed);
    resets_blocked_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  sup.reset();
  // The backend latched its safe state; a lifecycle round trip re-enables the valve.
  (void)s_.backend->deactivate(nullptr);
  (void)s_.backend->activate(nullptr);
  last_reset_ns_ = now_ns_;
  resets_applied_.fetch_add(1, std::memory_order_relaxed);
}

void ControlLoop::handle_commands(const hal::SensorSample& last) noexcept {
  std::int8_t c = 0;
  while (commands_.try_pop(c)) {
    switch (static_cast<LoopCommand>(c)) {
      case LoopCommand::reset_trip: reset_trip(last); break;
      case LoopCommand::pause_learning: paused_.store(true, std::memory_order_relaxed); break;
      case LoopCommand::resume_learning: paused_.store(false, std::memory_order_relaxed); break;
    }
  }
}

void ControlLoop::on_trip(const runtime::TickRecord& r) noexcept {
  trips_.fetch_add(1, std::memory_order_relaxed);
  EventSlot* slot = nullptr;
  if (!free_events_.try_pop(slot)) {
    dropped_events_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // Copy in this thread: the history is frozen now, but only this thread may read it
  // (a later reset() from a command would race with a worker reading it).
  const std::size_t n = std::min(s_.supervisor->history_size(), slot->states.size());
  for (std::size_t i = 0; i < n; ++i) slot->states[i] = s_.supervisor->history(i);
  slot->size = n;
  slot->utime_us = r.utime_us;
  slot->trial = r.trial;
  slot->k = r.k;
  slot->reason = r.trip_reason;
  if (!events_.try_push(slot)) {
    dropped_events_.fetch_add(1, std::memory_order_relaxed);
    (void)free_events_.try_push(slot);
  }
}

// The RT thread's tick: the clock and backend I/O around the one TickPipeline (pipeline/tick_pipeline.hpp),
// then the daemon's own work: timing fields, the trip event, telemetry, metrics, the snapshot copy.
void ControlLoop::run_ticks() noexcept {
  hal::Backend& be = *s_.backend;
  pipeline::TickIn in;
  const std::int64_t t0 = runtime::monotonic_now_ns();
  (void)be.read(t0, in.sample);
  pipe_.start(in.sample);
  clock_.start(t0);

  std::int64_t trials_done = 0;
  std::int64_t prev_compute = 0;  // compute time of the previous tick [ns]
  std::uint64_t tick = 0;
  // Periods a tick spans, for the estimator: the period-grid slot of its wake-up minus the last
  // one's (1, more after a stall of this thread: the clock skipped deadlines). On the hardware the
  // plant moved on meanwhile; the sim's plant steps once per tick whatever the wall clock did
  // (LoopSetup::count_skipped_periods false: always 1).
  const bool count_periods = s_.count_skipped_periods;
  std::int64_t prev_slot = 0;

  while (!stop_.load(std::memory_order_relaxed)) {
    runtime::TickTiming t = clock_.wait();
    now_ns_ = t.wake_ns;
    handle_commands(in.sample);  // the last tick's sample (the one its estimate and supervisor saw)
    (void)be.read(t.wake_ns, in.sample);
    const std::int64_t slot = (t.wake_ns - t0) / s_.period_ns;
    in.periods = static_cast<std::uint32_t>(count_periods ? std::clamp<std::int64_t>(slot - prev_slot, 1, 1 << 30) : 1);
    prev_slot = slot;
    in.now_ns = t.wake_ns;
    in.consecutive_overruns = clock_.overruns().consecutive();

    const pipeline::TickResult& res = pipe_.step(in);
    if (res.sup.newly_tripped) be.enter_safe_state();
    trial_tripped_ = trial_tripped_ || res.sup.state == supervisor::SupervisorState::tripped;
    (void)be.write(t.wake_ns, res.sup.cmd);
    after_tick(res, t, prev_compute);

    bool last_trial = false;
    if (res.last_of_trial) {
      trial_boundary(t.wake_ns);
      ++trials_done;
      trials_done_.store(trials_done, std::memory_order_relaxed);
      last_trial = s_.max_trials > 0 && trials_done >= s_.max_trials;
    }

    clock_.finish(t);
    prev_compute = t.compute_ns;
    trial_compute_max_ = std::max(trial_compute_max_, t.compute_ns);
    if (t.overrun) {
      ++trial_overruns_;
      overruns_.fetch_add(1, std::memory_order_relaxed);
    }
    ticks_.store(++tick, std::memory_order_relaxed);
    if (s_.probe) s_.probe(tick - 1, s_.probe_ctx);
    if (last_trial) break;
  }
}

// RT: the tick's record with its timing fields, to the supervisor's history, a trip event, telemetry,
// the trial's metrics, the snapshot copy and the lateness histograms.
void ControlLoop::after_tick(const pipeline::TickResult& res, const runtime::TickTiming& t, std::int64_t prev_compute) noexcept {
  runtime::TickRecord r = res.record;
  r.utime_us = t.wake_ns / 1000;
  r.lateness_ns = t.lateness_ns;
  r.compute_ns = prev_compute;
  s_.supervisor->record(r);
  if (res.sup.newly_tripped) on_trip(r);
  if (s_.publisher) (void)s_.publisher->offer(r);
  // On the state the law saw; P0 + u as the law asked (the supervisor's clamp is counted apart).
  // A state without a fresh sample (older than the stale window) is no measurement (issue 19 item 10).
  acc_.tick(pipeline::MetricsTick{res.law_in.x.x1, res.law_in.x.x2, res.law_in.ref, res.law.u, s_.p0_Pa + res.law.u, 0.0,
                                  res.sup.clamped},
            r.sample_age_ns <= s_.supervisor->config().stale_after_ns);
  copy_snapshot_chunk();
  trial_lateness_.record(t.lateness_ns);
  run_lateness_.record(t.lateness_ns);
}

// RT, after phase N−1 (alignment condition: the next trial starts from this state). Learning only
// from a clean trial: paused, or tripped at any tick of it (also when reset since), keeps the last
// good buffers. The pipeline's end_trial() is the one place of the boundary (law swap, observers).
void ControlLoop::trial_boundary(std::int64_t wake_ns) noexcept {
  const std::int64_t trial = pipe_.trial();
  const bool learn = !paused_.load(std::memory_order_relaxed) && !trial_tripped_;
  pipe_.end_trial(learn);
  if (learn) learned_trial_ = trial;
  TrialStats st;
  static_cast<pipeline::TrialMetrics&>(st) = acc_.finish();
  st.utime_us = wake_ns / 1000;
  st.trial = trial;
  st.dt_s = static_cast<double>(s_.period_ns) * 1e-9;
  st.overruns = static_cast<std::int64_t>(trial_overruns_);
  st.lateness_p50_ns = trial_lateness_.p50();
  st.lateness_p99_ns = trial_lateness_.p99();
  st.lateness_max_ns = trial_lateness_.max();
  st.compute_max_ns = trial_compute_max_;
  st.learned = learn;
  st.tripped = trial_tripped_;
  if (st.tripped) tripped_trials_.fetch_add(1, std::memory_order_relaxed);
  trial_tripped_ = s_.supervisor->tripped();  // still latched: the next trial starts tripped
  trial_lateness_.clear();
  trial_overruns_ = 0;
  trial_compute_max_ = 0;
  if (!trials_.try_push(st)) dropped_trials_.fetch_add(1, std::memory_order_relaxed);
  ++boundaries_;
  learned_.store(learned_trial_, std::memory_order_relaxed);
  next_.store(trial + 1, std::memory_order_relaxed);
  seq_.store(boundaries_, std::memory_order_relaxed);
  begin_snapshot(learned_trial_, trial + 1);
}

}  // namespace pmilc::daemon
