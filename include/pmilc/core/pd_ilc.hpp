// PD-type ILC (46), feedforward only (as in the paper):
//   u_i[k] = u_{i−1}[k] + s·(Γ e_{i−1}[k+d] + Υ ė_{i−1}[k+d]),  e = x_r1 − x1, ė = x_r2 − x2
// with s = +1 (LearningSign::error, converges) or s = −1 (the printed sign on z = −e,
// LearningSign::paper_printed, diverges). The shift d (default 1) is the relative
// degree of the sampled plant: with ZOH, u[k] is held over [k, k+1) and first moves
// x1, x2 at tick k+1, so the error at k+1 is the first one u[k] is responsible for;
// learning from e[k] instead would correct u[k] with an error it could not cause.
// Per tick O(1); the trial boundary is a buffer swap.
#pragma once

#include <cmath>
#include <stdexcept>

#include "pmilc/core/lifted_model.hpp"

namespace pmilc::core {

struct PdIlcGains {
  double Gamma_Pa_per_m = 0.0;      // Γ of (46)
  double Upsilon_Pa_per_mps = 0.0;  // Υ of (46)
};

struct PdIlcOptions {
  std::size_t shift = 1;  // relative degree d of the sampled plant (1 for the ZOH PM model)
  LearningSign sign = LearningSign::error;
  PdFeedback feedback{};
};

// One row of (46): u_prev + s·(Γ e + Υ ė), shared by PdIlc and the batch law (ilc/batch_ilc.hpp).
[[nodiscard]] inline double pd_ilc_update(double u_prev, const PdIlcGains& g, double sign, double e,
                                          double edot) noexcept {
  return u_prev + sign * (g.Gamma_Pa_per_m * e + g.Upsilon_Pa_per_mps * edot);
}

class PdIlc final : public FeedforwardIlcBase {
 public:
  PdIlc(std::size_t trial_length, PdIlcGains gains, PdIlcOptions opt = {})
      : FeedforwardIlcBase(trial_length, opt.shift, 3, opt.feedback, "PD-ILC"),
        gains_(gains),
        sign_(opt.sign == LearningSign::error ? 1.0 : -1.0) {
    if (!std::isfinite(gains.Gamma_Pa_per_m) || !std::isfinite(gains.Upsilon_Pa_per_mps) ||
        gains.Gamma_Pa_per_m < 0.0 || gains.Upsilon_Pa_per_mps < 0.0)
      throw std::invalid_argument("PD-ILC: gains Γ and Υ must be finite and ≥ 0");
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::pd_ilc; }
  [[nodiscard]] const PdIlcGains& gains() const noexcept { return gains_; }

 private:
  [[nodiscard]] double learned_input(std::size_t k) const noexcept override {
    // (46) with the one-tick (d-tick) shift.
    return pd_ilc_update(memory_.previous(k, ch_u), gains_, sign_, lifted_previous(ch_e, k),
                         lifted_previous(ch_edot, k));
  }
  PdIlcGains gains_;
  double sign_;
};

}  // namespace pmilc::core
