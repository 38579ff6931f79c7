#include "pmilc/theta/theta_adapter.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace pmilc::theta {

ThetaAdapter::ThetaAdapter(const config::Scenario& s, core::Controller& law, const Theta& start, ThetaMode mode)
    : s_(s), law_([&]() -> core::SampledRcilc& {
        auto* r = dynamic_cast<core::SampledRcilc*>(&law);
        if (!r) throw std::invalid_argument("theta: [controller.theta] needs controller.kind = \"rcilc\"");
        return *r;
      }()),
      mode_(mode), N_(law.memory().trial_length()), current_(start) {
  for (Buffer& b : buf_) {
    b.x_m.assign(N_, 0.0);
    b.command_Pa.assign(N_, 0.0);
    b.valid.assign(N_, 0);
  }
  configured_ = make_theta_law(s_, initial_theta(s_));
  if (mode_ == ThetaMode::worker) worker_ = std::thread([this] { worker_main(); });
}

ThetaAdapter::~ThetaAdapter() {
  stop_.store(true, std::memory_order_relaxed);
  if (worker_.joinable()) worker_.join();
}

// RT: one sample, O(1). A repeat (same sequence: no new measurement), a non-finite value or a tick the
// supervisor holds tripped is marked unusable; the fit skips windows that contain one.
void ThetaAdapter::on_tick(const pipeline::TickResult& r) noexcept {
  Buffer& b = buf_[write_];
  const std::size_t k = r.k;
  if (k == 0) {
    recorded_ = 0;
    b.initial_pressure_Pa = last_cmd_Pa_;
  }
  if (k >= N_) return;
  const auto seq = static_cast<std::uint64_t>(r.record.sample_sequence);
  const double x = r.record.x1_measured, P = r.sup.cmd.pressure_Pa;
  const bool fresh = !have_seq_ || seq != last_seq_;
  b.x_m[k] = std::isfinite(x) ? x : 0.0;
  b.command_Pa[k] = std::isfinite(P) ? P : s_.plant.P0_Pa;
  b.valid[k] = fresh && std::isfinite(x) && std::isfinite(P) && r.sup.state == supervisor::SupervisorState::ok;
  last_seq_ = seq;
  have_seq_ = true;
  last_cmd_Pa_ = b.command_Pa[k];
  ++recorded_;
}

// The built model into the running law (O(1) vector moves), θ̂ = the built one from first_trial on.
void ThetaAdapter::swap_in_built(std::int64_t first_trial) noexcept {
  law_.exchange_model(static_cast<core::SampledRcilc&>(*built_));
  current_ = built_theta_;
  current_.applied_trial = first_trial;
  ++swaps_;
  state_.store(kIdle, std::memory_order_release);  // the fit destroys the old parts with its next job
}

// RT, at the boundary after trial e.trial: a due model in (O(1)), then this trial's buffer to the fit.
void ThetaAdapter::on_trial_end(const pipeline::TrialEnd& e, core::Controller&) noexcept {
  const std::int64_t next = e.trial + 1;
  const int st = state_.load(std::memory_order_acquire);
  if (st != kJob) fit_seen_ = fit_done_;  // the fit is not writing it (a fixed-size copy)
  if (st == kBuilt && apply_trial_ <= next) swap_in_built(next);
  if (!e.learned || recorded_ != N_) return;  // a paused/tripped trial, or a partial one: not fitted
  if (state_.load(std::memory_order_acquire) != kIdle) {
    ++skipped_;
    return;
  }
  job_buffer_ = write_;
  job_trial_ = e.trial;
  apply_trial_ = e.trial + s_.controller.theta.apply_delay_trials;
  job_prior_ = current_;
  write_ ^= 1;
  recorded_ = 0;
  state_.store(kJob, std::memory_order_release);
  if (mode_ == ThetaMode::inline_fit) {
    run_job();
    fit_seen_ = fit_done_;  // inline: this trial's own fit
  }
}

pipeline::TrialReport ThetaAdapter::report() const noexcept {
  pipeline::TrialReport r;
  r.has_theta = true;
  r.spring_scale = current_.spring_scale;
  r.damping_scale = current_.damping_scale;
  r.lag_s = current_.lag_s;
  r.fitted_trial = current_.fitted_trial;
  r.applied_trial = current_.applied_trial;
  r.fit = fit_seen_;
  return r;
}

void ThetaAdapter::wait_idle() const noexcept {
  while (state_.load(std::memory_order_acquire) == kJob) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

ThetaAdapter::Settled ThetaAdapter::settle_at_stop(std::int64_t next_trial, std::chrono::milliseconds budget) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + budget;
  int st = state_.load(std::memory_order_acquire);
  const bool had_job = st == kJob;
  while (st == kJob && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    st = state_.load(std::memory_order_acquire);
  }
  if (st == kJob) return Settled::timed_out;
  fit_seen_ = fit_done_;
  if (st == kBuilt) {
    swap_in_built(next_trial);
    return Settled::applied;
  }
  return had_job ? Settled::unchanged : Settled::nothing_pending;
}

namespace {
pipeline::FitInterval interval(const core::FitParameter& p) {
  return pipeline::FitInterval{p.value, p.lo, p.hi, p.identified};
}
}  // namespace

// The fit side (allocates): fit, and when θ̂ moved, rebuild the law from the scaled model. A refused
// build (config error) keeps the running law; it is reported by last_update() and never reaches the loop.
void ThetaAdapter::run_job() noexcept {
  built_.reset();  // the model parts the last swap retired
  const Buffer& b = buf_[job_buffer_];
  try {
    last_update_ = update_theta(s_, job_prior_, TrialData{b.x_m, b.command_Pa, b.valid, b.initial_pressure_Pa}, job_trial_);
    const core::ScaleFitResult& f = last_update_.fit;
    fit_done_ = pipeline::ThetaFitReport{job_trial_, interval(f.spring), interval(f.damping), interval(f.lag_s)};
    const Theta& t = last_update_.theta;
    if (t.spring_scale == job_prior_.spring_scale && t.damping_scale == job_prior_.damping_scale &&
        t.lag_s == job_prior_.lag_s) {
      state_.store(kIdle, std::memory_order_release);
      return;
    }
    std::unique_ptr<core::Controller> law = make_theta_law(s_, t, configured_.get());
    if (!dynamic_cast<core::SampledRcilc*>(law.get()) || law->memory().trial_length() != N_) {
      state_.store(kIdle, std::memory_order_release);
      return;
    }
    built_ = std::move(law);
    built_theta_ = t;
    state_.store(kBuilt, std::memory_order_release);
  } catch (...) {
    built_.reset();
    state_.store(kIdle, std::memory_order_release);
  }
}

void ThetaAdapter::worker_main() noexcept {
  while (!stop_.load(std::memory_order_relaxed)) {
    if (state_.load(std::memory_order_acquire) == kJob) run_job();
    else std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace pmilc::theta
