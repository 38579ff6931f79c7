#include "pmilc/daemon/persistence_worker.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>

#include "pmilc/telemetry/convert.hpp"
#include "pmilc/telemetry/publisher.hpp"

namespace pmilc::daemon {

PersistenceWorker::PersistenceWorker(ControlLoop& loop, const core::Controller& law,
                                     persistence::StateExpectation meta, std::filesystem::path dir, std::string file,
                                     telemetry::Publisher* pub, std::function<void(const std::string&)> warn)
    : loop_(loop), law_(law), dir_(std::move(dir)), file_(std::move(file)), pub_(pub), warn_(std::move(warn)) {
  copy_.meta = meta;
  copy_.data.assign(meta.trial_length * meta.channels, 0.0);
  scratch_.assign(copy_.data.size(), 0.0);
}

PersistenceWorker::~PersistenceWorker() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void PersistenceWorker::start() {
  (void)pass(true);  // before the loop starts: the buffers the first trial reads (nothing races yet)
  running_.store(true);
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-persist");  // ps -L / /proc/PID/task/*/comm: which thread is which
    run();
  });
}

void PersistenceWorker::stop_and_flush() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
  (void)pass(true);
  // Always leave a state file on stop: also when no trial was learned in this run (all
  // tripped or paused), the buffers it started from (trial index 0 when from zero/warm).
  // A save that failed earlier (read-only or full disk) is retried once here: the disk
  // may be back, and the last learned trial must not be lost on a clean stop.
  const bool unsaved = copy_trial_ > 0 && last_saved_.load() != copy_trial_;
  if (save_requested_.exchange(false) || saves_.load() == 0 || unsaved) save(std::max<std::int64_t>(copy_trial_, 0));
}

void PersistenceWorker::run() {
  while (running_.load(std::memory_order_relaxed)) {
    (void)pass(false);
    if (save_requested_.exchange(false) && copy_trial_ > 0) save(copy_trial_);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

bool PersistenceWorker::pass(bool final_pass) {
  // While the loop runs: only a published snapshot (hand-over, see BoundarySnapshot).
  // Before start() and after join() nothing writes the buffers: read them directly.
  BoundarySnapshot b;
  bool theta_settled = false;  // the stop swapped in a θ̂ the last save does not have (ThetaAdapter::settle_at_stop)
  if (final_pass) {
    b = loop_.quiescent_snapshot();
    theta_settled = b.theta.has_theta && copy_.theta &&
                    (b.theta.spring_scale != copy_.theta->spring_scale || b.theta.damping_scale != copy_.theta->damping_scale ||
                     b.theta.lag_s != copy_.theta->lag_s);
    if (b.seq == handled_seq_ && b.learned_trial == copy_trial_ && !theta_settled) return false;
  } else if (!loop_.acquire_snapshot(b)) {
    return false;
  }
  if (b.data == nullptr || b.size != scratch_.size()) {
    if (!final_pass) loop_.release_snapshot();
    return false;
  }
  std::copy(b.data, b.data + b.size, scratch_.begin());
  if (!final_pass) loop_.release_snapshot();  // handed back before the slow save/publish
  handled_seq_ = b.seq;
  copy_.data.swap(scratch_);
  const bool changed = b.learned_trial != copy_trial_ || theta_settled;
  copy_trial_ = b.learned_trial;
  if (b.theta.has_theta)  // the θ̂ the next trial runs with: saved beside the buffers it reads
    copy_.theta = persistence::ThetaState{b.theta.spring_scale, b.theta.damping_scale, b.theta.lag_s,
                                          b.theta.fitted_trial, b.theta.applied_trial};
  publish(b.next_trial);
  if (changed && b.learned_trial > 0) save(b.learned_trial);
  return true;
}

void PersistenceWorker::save(std::int64_t trial) {
  copy_.trial_index = static_cast<std::uint64_t>(trial);
  const persistence::SaveResult r = persistence::save_state(dir_, file_, copy_);
  if (r.ok) {
    ++saves_;
    last_saved_.store(trial);
  } else {
    ++failures_;
    if (warn_) warn_(r.message);
    // An operator watching only the bus must see it too (REASON_STATE_SAVE_FAILED).
    if (pub_)
      pub_->publish_event(telemetry::make_event(
          runtime::monotonic_now_ns() / 1000, trial, 0, pmilc_lcm::pmilc_event_t::SEVERITY_WARNING,
          pmilc_lcm::pmilc_event_t::REASON_STATE_SAVE_FAILED,
          "state not saved for trial " + std::to_string(trial) + " (learning continues in memory; file on disk = trial " +
              std::to_string(last_saved_.load()) + "): " + r.message,
          nullptr, 0));
  }
}

void PersistenceWorker::publish(std::int64_t next_trial) {
  if (!pub_) return;
  pmilc_lcm::pmilc_buffers_t m;
  m.mono_us = runtime::monotonic_now_ns() / 1000;
  m.utime = telemetry::epoch_us_of_mono_us(m.mono_us);
  m.trial = next_trial;
  m.format_version = static_cast<std::int32_t>(persistence::kStateFormatVersion);
  m.settings_hash = static_cast<std::int64_t>(copy_.meta.settings_hash);
  m.controller_kind = std::string(core::to_string(copy_.meta.kind));
  m.dt = copy_.meta.dt_s;
  const auto N = static_cast<std::size_t>(copy_.meta.trial_length);
  const auto C = static_cast<std::size_t>(copy_.meta.channels);
  m.n = static_cast<std::int32_t>(N);
  m.c = static_cast<std::int32_t>(C);
  m.channel_names.resize(C);
  m.data.assign(C, std::vector<double>(N));
  for (std::size_t ch = 0; ch < C; ++ch) {
    m.channel_names[ch] = std::string(law_.channel_name(ch));
    std::copy(copy_.data.begin() + static_cast<std::ptrdiff_t>(ch * N),
              copy_.data.begin() + static_cast<std::ptrdiff_t>((ch + 1) * N), m.data[ch].begin());
  }
  if (copy_.theta) {
    m.has_theta = true;
    m.theta_spring_scale = copy_.theta->spring_scale;
    m.theta_damping_scale = copy_.theta->damping_scale;
    m.theta_lag_s = copy_.theta->lag_s;
    m.theta_fitted_trial = copy_.theta->fitted_trial;
    m.theta_applied_trial = copy_.theta->applied_trial;
  }
  pub_->publish_buffers(m);
}

}  // namespace pmilc::daemon
