// The valve as the parameter estimator sees it (what the sim's valve does, sim/src/valve.cpp):
// clamp → dead time → first-order lag τ → rate limit, per tick, the plant seeing the applied
// pressure as a zero-order hold. τ is the one unknown (searched by model_fit.hpp); the rest
// comes from the config. Also the damping branch of (1): inflation while the applied pressure
// rises, deflation while it falls, unchanged pressure keeps the branch (the sim's rule).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "pmilc/core/physical_model.hpp"

namespace pmilc::core {

struct FitValve {
  double min_Pa = 0.0;
  double max_Pa = 6e5;
  int dead_time_ticks = 0;
  double rate_limit_Pa_per_s = 0.0;  // 0 = none
};

// Applied pressure P[k] over tick k for commands cmd[k] and lag τ [s]; the valve starts at
// initial_Pa (lagged state and dead-time line). branch[k]: the damping branch during tick k.
inline void applied_pressures(std::span<const double> cmd_Pa, double dt_s, const FitValve& v, double lag_s,
                              double initial_Pa, std::vector<double>& P_Pa, std::vector<DampingBranch>& branch) {
  const std::size_t n = cmd_Pa.size();
  P_Pa.resize(n);
  branch.resize(n);
  const double alpha = lag_s > 0.0 ? 1.0 - std::exp(-dt_s / lag_s) : 1.0;
  const double max_step = v.rate_limit_Pa_per_s * dt_s;
  const double p0 = std::clamp(initial_Pa, v.min_Pa, v.max_Pa);
  const auto d = static_cast<std::size_t>(std::max(0, v.dead_time_ticks));
  double lagged = p0, applied = p0;
  DampingBranch b = DampingBranch::inflation;
  for (std::size_t k = 0; k < n; ++k) {
    const double c = k >= d ? cmd_Pa[k - d] : p0;
    const double in = std::isfinite(c) ? std::clamp(c, v.min_Pa, v.max_Pa) : v.min_Pa;
    lagged += alpha * (in - lagged);
    const double before = applied;
    applied = max_step > 0.0 ? applied + std::clamp(lagged - applied, -max_step, max_step) : lagged;
    if (applied > before) b = DampingBranch::inflation;
    else if (applied < before) b = DampingBranch::deflation;
    P_Pa[k] = applied;
    branch[k] = b;
  }
}

}  // namespace pmilc::core
