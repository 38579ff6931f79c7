// The identification experiment as a law (issue 15 item 2): pmilcd --identify runs the excitation of
// core/excitation.hpp through the normal loop — the same read → estimate → law → supervisor → write →
// publish tick, the supervisor armed — with this in place of the learning law. It learns nothing: its
// memory is one zero channel that no one saves (the daemon neither loads nor writes a state file in this
// mode), so the learned buffers of the real law are untouched.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/controller.hpp"
#include "pmilc/core/excitation.hpp"

namespace pmilc::identify {

// The excitation for this scenario: its tick and operating point (the [model]'s P0), the valve range
// (P_min ≥ 1 bar: below it the low spring branch is steep and the muscle near its end stop), guards inside
// [constraints] — ramps turn back at 0.8·ks1 and above −0.7·x0 (the end stop is at −x0), pause while
// |x2| > 0.5·ks2 — and the prior model's spring switch for the low-branch ramps.
[[nodiscard]] core::ExcitationSettings excitation_settings(const config::Scenario& s);

// Trials (of the scenario's T) the experiment needs: its time bound plus one trial.
[[nodiscard]] std::int64_t identification_trials(const config::Scenario& s);

class IdentificationLaw final : public core::Controller {
 public:
  // reported: the kind the telemetry names (the config's law; nothing of it runs).
  IdentificationLaw(const core::ExcitationSettings& e, std::size_t N, core::ControllerKind reported);

  [[nodiscard]] core::ControllerKind kind() const noexcept override { return reported_; }
  // u = P_exc − P0 from the estimated state (the excitation's guards read x1, x2); z = 0: no reference.
  void step(const core::TickInput& in, core::TickOutput& out) noexcept override;
  void end_trial() noexcept override {}  // nothing learned, nothing swapped
  [[nodiscard]] core::LearningMemory& memory() noexcept override { return memory_; }
  [[nodiscard]] const core::LearningMemory& memory() const noexcept override { return memory_; }
  [[nodiscard]] std::size_t channel_count() const noexcept override { return 1; }
  [[nodiscard]] std::string_view channel_name(std::size_t) const noexcept override { return "unused"; }

  // The experiment has ended (at P0, held); read from any thread.
  [[nodiscard]] bool done() const noexcept { return done_.load(std::memory_order_acquire); }
  [[nodiscard]] double elapsed_s() const noexcept { return elapsed_s_.load(std::memory_order_relaxed); }

 private:
  core::Excitation ex_;
  double P0_Pa_;
  core::ControllerKind reported_;
  core::LearningMemory memory_;
  std::atomic<bool> done_{false};
  std::atomic<double> elapsed_s_{0.0};
};

[[nodiscard]] std::unique_ptr<IdentificationLaw> make_identification_law(const config::Scenario& s);

}  // namespace pmilc::identify
