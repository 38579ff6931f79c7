// The trial-domain θ̂ in the loop (issue 14 item 2): a pipeline::TrialObserver that
//   on_tick (RT, O(1), no allocation): records the measured sample, the valve command and whether the
//            sample is usable into one of two preallocated trial buffers;
//   on_trial_end (RT, O(1)): swaps in a law model built from θ̂ when it is due (SampledRcilc::exchange_model:
//            vector moves), then hands the ended trial's buffer to the fit;
//   the fit + law rebuild (update_theta, make_theta_law: allocates, ~1 s): inline in the study and replay
//            (ThetaMode::inline_fit, synchronous), or on a worker thread in the daemon (ThetaMode::worker).
// The rule (deterministic): θ̂ fitted from trial k is applied from trial k + apply_delay_trials
// ([controller.theta], ≥ 2, so the worker has one whole trial). A worker still busy at that boundary
// defers the swap to the first boundary after it finished (applied_trial records it), and a trial
// ended while the worker is busy is not fitted (counted). Only learned (clean) trials are fitted.
// Hand-over between the RT thread and the worker: one atomic state (release/acquire), no lock; the worker
// polls it every millisecond, so the RT thread makes no syscall.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/theta/theta.hpp"

namespace pmilc::theta {

enum class ThetaMode { inline_fit, worker };

class ThetaAdapter final : public pipeline::TrialObserver {
 public:
  // law: the running "rcilc" law, built from believed_scenario(s, start) (throws std::invalid_argument
  // for another law). Allocates both trial buffers; starts the worker in ThetaMode::worker.
  ThetaAdapter(const config::Scenario& s, core::Controller& law, const Theta& start, ThetaMode mode);
  ~ThetaAdapter() override;
  ThetaAdapter(const ThetaAdapter&) = delete;
  ThetaAdapter& operator=(const ThetaAdapter&) = delete;

  void on_tick(const pipeline::TickResult& r) noexcept override;
  void on_trial_end(const pipeline::TrialEnd& e, core::Controller& law) noexcept override;
  [[nodiscard]] pipeline::TrialReport report() const noexcept override;

  // The θ̂ the law runs with (RT thread, or any thread when nothing runs).
  [[nodiscard]] const Theta& current() const noexcept { return current_; }
  [[nodiscard]] std::uint64_t swaps() const noexcept { return swaps_; }
  [[nodiscard]] std::uint64_t skipped_trials() const noexcept { return skipped_; }  // ended while the fit was busy
  // The last fit's result (worker/inline side; read only when the fit is idle, e.g. in tests).
  [[nodiscard]] const ThetaUpdate& last_update() const noexcept { return last_update_; }
  // Blocks until the fit in flight (if any) has finished (tests, shutdown; never the RT thread).
  void wait_idle() const noexcept;

  // At the daemon's stop, after the RT loop has ended (never while it runs): waits at most `budget` for
  // the fit in flight, then swaps in a θ̂ built but not yet due, as the first trial of a resumed run
  // (next_trial) would get it, so the final state file carries the newest θ̂. The fit cannot be
  // interrupted: past the budget it is left to finish (the destructor joins it) and its θ̂ is not saved.
  enum class Settled { nothing_pending, applied, unchanged, timed_out };
  [[nodiscard]] Settled settle_at_stop(std::int64_t next_trial, std::chrono::milliseconds budget) noexcept;
  [[nodiscard]] std::int64_t pending_trial() const noexcept { return job_trial_; }  // the trial the last job fitted

 private:
  struct Buffer {
    std::vector<double> x_m, command_Pa;
    std::vector<std::uint8_t> valid;
    double initial_pressure_Pa = 0.0;
  };
  void run_job() noexcept;  // the fit + rebuild of job_ (worker thread or inline)
  void swap_in_built(std::int64_t first_trial) noexcept;  // RT (or after the loop): the built model in
  void worker_main() noexcept;

  config::Scenario s_;
  core::SampledRcilc& law_;
  ThetaMode mode_;
  std::size_t N_;
  Theta current_;
  Buffer buf_[2];
  int write_ = 0;                 // RT: the buffer on_tick fills
  std::size_t recorded_ = 0;      // RT: ticks recorded into buf_[write_] this trial
  std::uint64_t last_seq_ = 0;
  bool have_seq_ = false;
  double last_cmd_Pa_ = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t swaps_ = 0, skipped_ = 0;
  // Job hand-over: written by the RT thread in kIdle, read by the fit in kJob; the result written by
  // the fit, read by the RT thread in kBuilt.
  static constexpr int kIdle = 0, kJob = 1, kBuilt = 2;
  std::atomic<int> state_{kIdle};
  std::atomic<bool> stop_{false};
  int job_buffer_ = 0;
  std::int64_t job_trial_ = 0, apply_trial_ = 0;
  Theta job_prior_, built_theta_;
  std::unique_ptr<core::Controller> built_;  // the rebuilt law (after a swap: the old model parts)
  std::unique_ptr<core::Controller> configured_;  // the configured model's law (its switch guard), built once
  ThetaUpdate last_update_;
  // The last completed fit's intervals: written by the fit before it leaves kJob, copied by the RT thread
  // at a boundary where the state is not kJob (so never both at once), reported from the RT copy.
  pipeline::ThetaFitReport fit_done_, fit_seen_;
  std::thread worker_;
};

}  // namespace pmilc::theta
