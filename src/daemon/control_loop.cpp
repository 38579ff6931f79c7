#include "pmilc/daemon/control_loop.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "pmilc/sim/sim_backend.hpp"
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

std::uint32_t estimator_max_gap_ticks(std::int64_t stale_after_ns, std::int64_t period_ns) noexcept {
  const std::int64_t gap_ticks = stale_after_ns / period_ns + 1;
  return static_cast<std::uint32_t>(std::min<std::int64_t>(gap_ticks, 1 << 30));
}

ControlLoop::ControlLoop(LoopSetup setup)
    : s_(std::move(setup)),
      N_(s_.reference.size()),
      clock_(s_.period_ns),
      acc_(s_.ks1_m, s_.ks2_mps, s_.kb1_m, s_.kb2_mps, s_.kappa1, s_.p, s_.q),
      trial_lateness_(1000, 20000),  // 1 µs bins up to 20 ms
      run_lateness_(1000, 20000),
      trials_(kTrialRing),
      events_(pow2_at_least(s_.event_slots + 1)),
      free_events_(pow2_at_least(s_.event_slots + 1)),
      commands_(kCommandRing),
      slots_(s_.event_slots) {
  if (!s_.backend || !s_.law || !s_.supervisor) throw std::invalid_argument("control loop: backend, law and supervisor are required");
  if (!s_.estimator && !s_.truth) throw std::invalid_argument("control loop: an estimator or the sim's true state is required");
  if (N_ == 0 || s_.law->memory().trial_length() != N_)
    throw std::invalid_argument("control loop: the reference has " + std::to_string(N_) + " samples, the law's memory " +
                                std::to_string(s_.law->memory().trial_length()));
  for (EventSlot& e : slots_) {
    e.states.resize(s_.supervisor->config().history_capacity);
    (void)free_events_.try_push(&e);
  }
  snap_.assign(s_.law->memory().previous_trial().size(), 0.0);
  // ≥ 4·C values per tick finishes the copy of N·C values within N/4 ticks (never spans a boundary).
  snap_chunk_ = std::max<std::size_t>(256, 4 * s_.law->memory().channels());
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

void ControlLoop::handle_commands() noexcept {
  std::int8_t c = 0;
  while (commands_.try_pop(c)) {
    switch (static_cast<LoopCommand>(c)) {
      case LoopCommand::reset_trip:
        if (s_.supervisor->tripped()) {
          s_.supervisor->reset();
          // The backend latched its safe state; a lifecycle round trip re-enables the valve.
          (void)s_.backend->deactivate(nullptr);
          (void)s_.backend->activate(nullptr);
        }
        break;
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

void ControlLoop::run_ticks() noexcept {
  hal::Backend& be = *s_.backend;
  core::Controller& law = *s_.law;
  supervisor::Supervisor& sup = *s_.supervisor;
  hal::SensorSample sample;
  const std::int64_t t0 = runtime::monotonic_now_ns();
  (void)be.read(t0, sample);
  if (s_.estimator) {
    // Bridge the sensor gaps the supervisor tolerates (a new sample up to stale_after after the
    // last one); a longer one has tripped sensor-stale, and the estimator restarts at the next sample.
    s_.estimator->set_max_gap_ticks(estimator_max_gap_ticks(s_.supervisor->config().stale_after_ns, s_.period_ns));
    s_.estimator->reset(sample.position_m);
  }
  clock_.start(t0);

  std::size_t k = 0;
  std::int64_t trial = s_.first_trial;
  std::int64_t learned = s_.learned_trial;
  std::int64_t trials_done = 0;
  double u_applied = 0.0;         // deviation held over the last interval [Pa] (estimator input)
  std::int64_t prev_compute = 0;  // compute time of the previous tick [ns]
  std::uint64_t trial_overruns = 0;
  std::int64_t trial_compute_max = 0;
  std::uint64_t tick = 0;
  bool trial_tripped = false;  // the supervisor was tripped at some tick of this trial
  // Periods a tick spans, for the estimator: the period-grid slot of its wake-up minus the last
  // one's (1, more after a stall of this thread: the clock skipped deadlines). On the hardware the
  // plant moved on meanwhile; the sim's plant steps once per tick whatever the wall clock did
  // (LoopSetup::count_skipped_periods false: always 1).
  const bool count_periods = s_.count_skipped_periods;
  std::int64_t prev_slot = 0;

  while (!stop_.load(std::memory_order_relaxed)) {
    runtime::TickTiming t = clock_.wait();
    handle_commands();
    (void)be.read(t.wake_ns, sample);

    const std::int64_t slot = (t.wake_ns - t0) / s_.period_ns;
    const auto periods =
        static_cast<std::uint32_t>(count_periods ? std::clamp<std::int64_t>(slot - prev_slot, 1, 1 << 30) : 1);
    prev_slot = slot;
    core::MeasuredState x;
    if (s_.estimator) {
      // The backend's newest sample may be a repeat (same sequence) across a link gap: not a measurement.
      const core::StateEstimate e = s_.estimator->update_sample(sample.position_m, sample.sequence, u_applied, periods);
      x = {e.x1_hat, e.x2_hat};
    } else {
      const sim::TrueState ts = s_.truth->true_state();  // "plant-state": the paper's full-state feedback
      x = {ts.x_m, ts.v_mps};
    }
    core::TickInput in;
    in.k = k;
    in.x = x;
    in.ref = s_.reference[k];
    core::TickOutput out;
    law.step(in, out);

    supervisor::SupervisorInput si;
    si.now_ns = t.wake_ns;
    si.sample = sample;
    si.x = x;
    si.law = out;
    si.p0_Pa = s_.p0_Pa;
    si.ref = in.ref;
    si.consecutive_overruns = clock_.overruns().consecutive();
    const supervisor::SupervisorOutput so = sup.step(si);
    if (so.newly_tripped) be.enter_safe_state();
    trial_tripped = trial_tripped || so.state == supervisor::SupervisorState::tripped;
    (void)be.write(t.wake_ns, so.cmd);
    u_applied = so.cmd.pressure_Pa - s_.p0_Pa;

    runtime::TickRecord r;
    r.utime_us = t.wake_ns / 1000;
    r.trial = trial;
    r.k = static_cast<std::int32_t>(k);
    r.x_r1 = in.ref.x1;
    r.x_r2 = in.ref.x2;
    r.x1_measured = sample.position_m;
    r.x1 = x.x1;
    r.x2 = x.x2;
    r.z1 = out.z1;
    r.z2 = out.z2;
    r.u = out.u;
    r.u_ilc = out.u_ilc;
    r.u_robust = out.u_robust;
    r.theta_hat[0] = out.theta_hat(0);
    r.theta_hat[1] = out.theta_hat(1);
    r.valve_pressure_Pa = so.cmd.pressure_Pa;
    r.barrier_margin1 = out.barrier_margin1;
    r.barrier_margin2 = out.barrier_margin2;
    r.supervisor_state = static_cast<std::int8_t>(so.state);
    r.trip_reason = static_cast<std::int16_t>(so.reason);
    r.lateness_ns = t.lateness_ns;
    r.compute_ns = prev_compute;
    r.sample_age_ns = sample.age_ns;
    r.sample_sequence = static_cast<std::int64_t>(sample.sequence);  // exactly update_sample's inputs (replay)
    r.sample_periods = static_cast<std::int32_t>(periods);
    sup.record(r);
    if (so.newly_tripped) on_trip(r);
    if (s_.publisher) (void)s_.publisher->offer(r);
    acc_.tick(x.x1, x.x2, in.ref, out.u, so.clamped);
    copy_snapshot_chunk();
    trial_lateness_.record(t.lateness_ns);
    run_lateness_.record(t.lateness_ns);

    bool last_trial = false;
    if (++k == N_) {
      // Trial boundary (alignment condition: the next trial starts from this state).
      // Learning only from a clean trial: paused, or tripped at any tick of it (also when
      // reset since), keeps the last good buffers.
      const bool learn = !paused_.load(std::memory_order_relaxed) && !trial_tripped;
      if (learn) {
        law.end_trial();  // O(1) pointer swap (LearningMemory::swap_trials)
        learned = trial;
      }
      TrialStats st = acc_.finish();
      st.utime_us = t.wake_ns / 1000;
      st.trial = trial;
      st.dt_s = static_cast<double>(s_.period_ns) * 1e-9;
      st.overruns = static_cast<std::int64_t>(trial_overruns);
      st.lateness_p50_ns = trial_lateness_.p50();
      st.lateness_p99_ns = trial_lateness_.p99();
      st.lateness_max_ns = trial_lateness_.max();
      st.compute_max_ns = trial_compute_max;
      st.learned = learn;
      st.tripped = trial_tripped;
      trial_tripped = sup.tripped();  // still latched: the next trial starts tripped
      trial_lateness_.clear();
      trial_overruns = 0;
      trial_compute_max = 0;
      if (!trials_.try_push(st)) dropped_trials_.fetch_add(1, std::memory_order_relaxed);
      ++boundaries_;
      learned_.store(learned, std::memory_order_relaxed);
      next_.store(trial + 1, std::memory_order_relaxed);
      seq_.store(boundaries_, std::memory_order_relaxed);
      begin_snapshot(learned, trial + 1);
      k = 0;
      ++trial;
      ++trials_done;
      trials_done_.store(trials_done, std::memory_order_relaxed);
      last_trial = s_.max_trials > 0 && trials_done >= s_.max_trials;
    }

    clock_.finish(t);
    prev_compute = t.compute_ns;
    trial_compute_max = std::max(trial_compute_max, t.compute_ns);
    if (t.overrun) {
      ++trial_overruns;
      overruns_.fetch_add(1, std::memory_order_relaxed);
    }
    ticks_.store(++tick, std::memory_order_relaxed);
    if (s_.probe) s_.probe(tick - 1, s_.probe_ctx);
    if (last_trial) break;
  }
}

}  // namespace pmilc::daemon
