// The pressure that makes the physical model (1)/(44) follow a trajectory exactly
// (inverse dynamics, friction included): the feasibility check of a reference against
// the valve range, and a reference input for the plant tests. Not real-time.
#pragma once

#include <span>
#include <vector>

#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reference.hpp"
#include "pmilc/sim/plant.hpp"

namespace pmilc::sim {

// Solves (1) for P at one state: M a + B(P) v + K(P) x_s = F(P) − M g + M·s·d(v), with the
// given damping branch; the spring branch is the one consistent with the solution
// (the high branch if both or neither are). Returns NaN where P is undetermined
// (B1 v + K1 x_s − F1 = 0).
[[nodiscard]] double exact_tracking_pressure(const core::PhysicalParams& p, double x_s_m, double v_mps,
                                             double a_mps2, core::DampingBranch branch,
                                             double friction_accel_mps2);

struct FeedforwardTrace {
  std::vector<double> pressure_Pa;  // P_k for each reference sample
  double max_Pa = 0.0, min_Pa = 0.0;
  std::size_t argmax = 0, argmin = 0;
};

// P_k along a periodic reference in the deviation variable (x_r1 = x_s − x0); the damping
// branch at k follows the sign of P_k − P_{k−1} (two fixed-point passes, periodic wrap).
// Friction as configured in `friction` (pass enabled = false to ignore it).
[[nodiscard]] FeedforwardTrace exact_tracking_pressures(const core::PhysicalParams& p, double x0_m,
                                                        std::span<const core::RefSample> reference,
                                                        const FrictionSettings& friction);

}  // namespace pmilc::sim
