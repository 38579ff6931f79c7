#include "pmilc/sim/feedforward.hpp"

#include <cmath>
#include <limits>

namespace pmilc::sim {

using core::DampingBranch;
using core::SpringBranch;

double exact_tracking_pressure(const core::PhysicalParams& p, double x_s, double v, double a,
                               DampingBranch branch, double fa) {
  // (1) solved for P: P·(B1 v + K1 x_s − F1) = F0 − M g + M·fa − M a − B0 v − K0 x_s.
  const double M = p.mass_kg;
  const core::AffineInPressure& B = p.damping_coeffs(branch);
  auto solve = [&](SpringBranch sb) {
    const core::AffineInPressure& K = p.spring_coeffs(sb);
    const double den = B.slope * v + K.slope * x_s - p.force.slope;
    const double num = p.force.offset - p.load_weight_N() + M * fa - M * a - B.offset * v - K.offset * x_s;
    return den == 0.0 ? std::numeric_limits<double>::quiet_NaN() : num / den;
  };
  const double hi = solve(SpringBranch::high);
  if (!std::isnan(hi) && p.spring_branch(hi) == SpringBranch::high) return hi;
  const double lo = solve(SpringBranch::low);
  if (!std::isnan(lo) && p.spring_branch(lo) == SpringBranch::low) return lo;
  // K(P) jumps at the threshold: states in the gap are held by the threshold pressure itself.
  return (std::isnan(hi) && std::isnan(lo)) ? hi : p.spring_threshold_Pa;
}

FeedforwardTrace exact_tracking_pressures(const core::PhysicalParams& p, double x0_m,
                                          std::span<const core::RefSample> ref, const FrictionSettings& friction) {
  FeedforwardTrace t;
  const std::size_t n = ref.size();
  t.pressure_Pa.assign(n, 0.0);
  if (n == 0) return t;
  std::vector<DampingBranch> branch(n, DampingBranch::inflation);
  auto pass = [&] {
    for (std::size_t k = 0; k < n; ++k)
      t.pressure_Pa[k] = exact_tracking_pressure(p, x0_m + ref[k].x1, ref[k].x2, ref[k].x2dot, branch[k],
                                                 friction_acceleration(friction, ref[k].x2));
  };
  pass();
  for (int it = 0; it < 2; ++it) {
    // Branch from the sign of the pressure change (periodic: P_{−1} = P_{N−1}); unchanged keeps the last.
    DampingBranch last = DampingBranch::inflation;
    for (std::size_t k = 0; k < n; ++k) {
      const double dP = t.pressure_Pa[k] - t.pressure_Pa[(k + n - 1) % n];
      if (dP > 0.0) last = DampingBranch::inflation;
      else if (dP < 0.0) last = DampingBranch::deflation;
      branch[k] = last;
    }
    pass();
  }
  t.max_Pa = -std::numeric_limits<double>::infinity();
  t.min_Pa = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    if (t.pressure_Pa[k] > t.max_Pa) { t.max_Pa = t.pressure_Pa[k]; t.argmax = k; }
    if (t.pressure_Pa[k] < t.min_Pa) { t.min_Pa = t.pressure_Pa[k]; t.argmin = k; }
  }
  return t;
}

}  // namespace pmilc::sim
