// The physical model (1)/(44) inverted along a reference: the pressure P_k that makes
// the model follow x_r exactly, the branch of (44) it lies on, and the local linear
// model there. The sampled RCILC warm-starts its learned input from it and schedules
// its gains with the local input gain (the low-K branch has a ~9× larger c).
// Configure-time only (allocates).
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

#include "pmilc/core/gain_limit.hpp"
#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reference.hpp"

namespace pmilc::core {

// (1) solved for P with the damping branch given: M a + (B1 P + B0) v + (K1 P + K0) x_s = F1 P + F0 − M g
// ⇒ P = (M a + B0 v + K0 x_s − F0 + M g)/(F1 − B1 v − K1 x_s). The spring branch is the one
// consistent with the solution (high if both or neither are). NaN where P is undetermined.
[[nodiscard]] inline double exact_pressure(const PhysicalParams& p, double x_s_m, double v_mps, double a_mps2,
                                           DampingBranch branch) noexcept {
  const AffineInPressure& B = p.damping_coeffs(branch);
  auto solve = [&](const AffineInPressure& K) {
    const double den = p.force.slope - B.slope * v_mps - K.slope * x_s_m;
    if (std::abs(den) < 1e-300) return std::numeric_limits<double>::quiet_NaN();
    return (p.mass_kg * a_mps2 + B.offset * v_mps + K.offset * x_s_m - p.force.offset + p.load_weight_N()) / den;
  };
  const double Ph = solve(p.spring_high), Pl = solve(p.spring_low);
  const bool h_ok = Ph > p.spring_threshold_Pa, l_ok = Pl <= p.spring_threshold_Pa;
  if (l_ok && !h_ok) return Pl;
  return Ph;
}

struct InverseTrace {
  std::vector<double> P_Pa;               // exact pressure P_k [Pa]
  std::vector<DampingBranch> damping;     // branch used at k
  std::vector<LoopPlant> local;           // local linear model of (1) at (x_r(k), P_k)
};

// Along one trial of a periodic reference in x = x_s − x0 (x0 from (2) at P0). The damping
// branch at k follows the sign of P_k − P_{k−1} (periodic), iterated to a fixed point.
[[nodiscard]] inline InverseTrace invert_along_reference(const PhysicalParams& p, double P0_Pa,
                                                         const ReferenceTrajectory& ref) {
  const std::size_t N = ref.size();
  const double x0 = p.equilibrium_contraction(P0_Pa);
  InverseTrace tr;
  tr.P_Pa.assign(N, P0_Pa);
  tr.damping.assign(N, DampingBranch::inflation);
  for (int pass = 0; pass < 4; ++pass) {
    for (std::size_t k = 0; k < N; ++k)
      tr.P_Pa[k] = exact_pressure(p, ref[k].x1 + x0, ref[k].x2, ref[k].x2dot, tr.damping[k]);
    for (std::size_t k = 0; k < N; ++k) {
      const double dP = tr.P_Pa[k] - tr.P_Pa[(k + N - 1) % N];
      if (dP != 0.0) tr.damping[k] = dP > 0.0 ? DampingBranch::inflation : DampingBranch::deflation;
    }
  }
  tr.local.resize(N);
  for (std::size_t k = 0; k < N; ++k) {
    if (!std::isfinite(tr.P_Pa[k]))
      throw std::invalid_argument("model inverse: the pressure along the reference is undetermined at tick " +
                                  std::to_string(k));
    tr.local[k] = local_plant(p, ref[k].x1 + x0, ref[k].x2, tr.P_Pa[k], tr.damping[k]);
  }
  return tr;
}

}  // namespace pmilc::core
