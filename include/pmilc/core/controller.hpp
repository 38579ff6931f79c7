// The one interface every trial-learning law implements (RCILC, PD-ILC,
// inverse ILC, NOILC), so that the study runner, the daemon and replay drive
// them alike. Real-time contract: step() and end_trial() never allocate, lock,
// throw or do I/O; everything is sized at construction.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string_view>

#include "pmilc/core/reference.hpp"

namespace pmilc::core {

// rcilc_sampled: the product law (rcilc_sampled.hpp), user-facing name "rcilc"; rcilc_paper: (16)–(19) as
// printed (rcilc_paper.hpp), "rcilc-paper". The names are stable: configs, state files and logs carry them.
enum class ControllerKind { rcilc_sampled, rcilc_paper, pd_ilc, inverse_ilc, noilc };

[[nodiscard]] constexpr std::string_view to_string(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::rcilc_sampled: return "rcilc";
    case ControllerKind::rcilc_paper: return "rcilc-paper";
    case ControllerKind::pd_ilc: return "pd-ilc";
    case ControllerKind::inverse_ilc: return "inverse-ilc";
    case ControllerKind::noilc: return "noilc";
  }
  return "unknown";
}

// State the law sees: x = x_s − x0 [m] and its rate [m/s] (measured or estimated).
struct MeasuredState {
  double x1 = 0.0;
  double x2 = 0.0;
};

struct TickInput {
  std::size_t k = 0;        // phase index in the trial, 0..N−1
  MeasuredState x;          // measured/estimated state
  RefSample ref;            // reference at phase k
};

// Everything one tick produces; fields a law does not have stay 0/false.
struct TickOutput {
  double u = 0.0;             // commanded pressure deviation u = P − P0 [Pa], (16)
  double u_ilc = 0.0;         // learned part (16b) [Pa]
  double u_robust = 0.0;      // robust feedback part u^r (16a) [Pa]
  Eigen::Vector2d theta_hat = Eigen::Vector2d::Zero();  // θ̂ (16c)
  double z1 = 0.0;            // x1 − x_r1 [m]
  double z2 = 0.0;            // x2 − σ [m/s]
  double z1dot = 0.0;         // x2 − x_r2 [m/s]
  double sigma = 0.0;         // σ [m/s]
  double sigma_dot = 0.0;     // σ̇ (17) [m/s²]
  double barrier_margin1 = 1.0;  // 1 − |z1|/kb1 (≤ 0: breached)
  double barrier_margin2 = 1.0;  // 1 − |z2|/kb2
  bool barrier_breached = false;
};

// Learning memory: the previous trial's buffers (read at phase k) and the current
// trial's (written at phase k), N rows × C channels each. At the trial boundary
// they swap — Eigen's swap of dynamic matrices exchanges pointers: O(1), no copy.
class LearningMemory {
 public:
  LearningMemory() = default;
  LearningMemory(std::size_t trial_length, std::size_t channels)
      : previous_(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(trial_length), static_cast<Eigen::Index>(channels))),
        current_(previous_) {}

  [[nodiscard]] std::size_t trial_length() const noexcept { return static_cast<std::size_t>(previous_.rows()); }
  [[nodiscard]] std::size_t channels() const noexcept { return static_cast<std::size_t>(previous_.cols()); }
  [[nodiscard]] double previous(std::size_t k, std::size_t ch) const noexcept {
    return previous_(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch));
  }
  [[nodiscard]] double& current(std::size_t k, std::size_t ch) noexcept {
    return current_(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch));
  }
  [[nodiscard]] double current(std::size_t k, std::size_t ch) const noexcept {
    return current_(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(ch));
  }
  void swap_trials() noexcept { previous_.swap(current_); }

  // Whole-buffer access, for persistence, warm start and replay (not for the loop).
  [[nodiscard]] const Eigen::MatrixXd& previous_trial() const noexcept { return previous_; }
  [[nodiscard]] Eigen::MatrixXd& previous_trial_mutable() noexcept { return previous_; }
  [[nodiscard]] const Eigen::MatrixXd& current_trial() const noexcept { return current_; }

 private:
  Eigen::MatrixXd previous_;
  Eigen::MatrixXd current_;
};

class Controller {
 public:
  virtual ~Controller() = default;
  [[nodiscard]] virtual ControllerKind kind() const noexcept = 0;
  // One tick at phase in.k: reads previous-trial memory at k, writes current-trial memory at k.
  // Same inputs and same memory → bit-identical outputs.
  virtual void step(const TickInput& in, TickOutput& out) noexcept = 0;
  // Called once after phase N−1: current becomes previous (O(1)).
  virtual void end_trial() noexcept = 0;
  [[nodiscard]] virtual LearningMemory& memory() noexcept = 0;
  [[nodiscard]] virtual const LearningMemory& memory() const noexcept = 0;
  // Names of the memory channels, e.g. {"u_ilc", "theta_hat_1", "theta_hat_2"}.
  [[nodiscard]] virtual std::size_t channel_count() const noexcept = 0;
  [[nodiscard]] virtual std::string_view channel_name(std::size_t ch) const noexcept = 0;
};

}  // namespace pmilc::core
