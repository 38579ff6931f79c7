// Projection of the learned quantities onto their bounds, (18) scalar and (19)
// per component: proj(v) = v if |v| ≤ v̄, else sgn(v)·v̄. Idempotent; keeps the
// constants C1, C2 of (31)/(32) finite. A NaN input maps to 0 (the neutral value,
// so a corrupt learning buffer cannot propagate NaN into the next trial).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace pmilc::core {

// (18). bound ≥ 0 (validated at configure time); a negative bound is treated as 0.
[[nodiscard]] inline double proj(double v, double bound) noexcept {
  if (std::isnan(v)) return 0.0;
  const double b = bound > 0.0 ? bound : 0.0;
  if (v > b) return b;
  if (v < -b) return -b;
  return v;
}

// (19): component j is projected onto [−bound_j, bound_j].
template <int Rows>
[[nodiscard]] inline Eigen::Matrix<double, Rows, 1> proj(const Eigen::Matrix<double, Rows, 1>& v,
                                                         const Eigen::Matrix<double, Rows, 1>& bound) noexcept {
  Eigen::Matrix<double, Rows, 1> out = v;
  for (Eigen::Index j = 0; j < v.size(); ++j) out(j) = proj(v(j), bound(j));
  return out;
}

}  // namespace pmilc::core
