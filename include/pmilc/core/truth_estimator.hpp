// estimator.kind = "plant-state": the law sees the TRUE state (the paper's full-state feedback), as
// a VelocityEstimator, so the tick pipeline and the control loop see only the estimator interface
// and never the simulator (issue 16). The source is whatever knows the truth: the simulated plant
// (sim::SimBackend), or in pmilc-replay the logged state the law saw. Every call returns the
// source's state now, whatever the sample (a repeat or a bad sample changes nothing).
#pragma once

#include "pmilc/core/estimator.hpp"

namespace pmilc::core {

class TrueStateSource {
 public:
  virtual ~TrueStateSource() = default;
  // x = x_s − x0 [m] and ẋ [m/s] now (the state the next command acts on). RT-safe.
  [[nodiscard]] virtual StateEstimate true_state_now() const noexcept = 0;
};

class TruthEstimator final : public VelocityEstimator {
 public:
  explicit TruthEstimator(const TrueStateSource& source) noexcept : source_(&source) {}
  StateEstimate update(double, double) noexcept override { return source_->true_state_now(); }

 protected:
  void restart(double) noexcept override {}
  [[nodiscard]] StateEstimate estimate() const noexcept override { return source_->true_state_now(); }
  [[nodiscard]] bool accepts(double, double) const noexcept override { return true; }
  StateEstimate predict(double) noexcept override { return source_->true_state_now(); }
  StateEstimate correct(double, double, std::uint32_t) noexcept override { return source_->true_state_now(); }

 private:
  const TrueStateSource* source_;
};

}  // namespace pmilc::core
