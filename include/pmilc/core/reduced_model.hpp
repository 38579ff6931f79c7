// Reduced model (3)/(4): the physical model (1) linearised in the deviation
// variables u = P − P0 [Pa] and x = x_s − x0 [m] about the equilibrium (2).
//   ẍ + B̄ẋ + K̄x = (aẋ + bx + c)·u                              (3)
//   ẋ1 = x2,  ẋ2 = θᵀx + g(x)·u + d(x, t),  θ = [−K̄, −B̄]ᵀ        (4)
// (3) is exact while P stays on the branch of K(P) and B(P) it was derived for.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <limits>

#include "pmilc/core/physical_model.hpp"

namespace pmilc::core {

struct ReducedModel {
  double P0_Pa = 0.0;   // nominal pressure
  double x0_m = 0.0;    // equilibrium contraction at P0, from (2)
  double Bbar = 0.0;    // (B1·P0 + B0)/M  [1/s]
  double Kbar = 0.0;    // (K1·P0 + K0)/M  [1/s²]
  double a = 0.0;       // −B1/M           [1/(m·Pa)·m/s ⇒ (m/s²)/(Pa·m/s)]
  double b = 0.0;       // −K1/M           [(m/s²)/(Pa·m)]
  double c = 0.0;       // (F1 − K1·x0)/M  [(m/s²)/Pa]
  DampingBranch damping_branch = DampingBranch::inflation;
  SpringBranch spring_branch = SpringBranch::high;

  // θ of (4).
  [[nodiscard]] Eigen::Vector2d theta() const noexcept { return {-Kbar, -Bbar}; }
  // g(x) of (4): the state-dependent input gain [(m/s²)/Pa].
  [[nodiscard]] double input_gain(double x1_m, double x2_mps) const noexcept { return a * x2_mps + b * x1_m + c; }
  // ẋ2 of (3)/(4) without d.
  [[nodiscard]] double acceleration(double x1_m, double x2_mps, double u_Pa) const noexcept {
    return -Kbar * x1_m - Bbar * x2_mps + input_gain(x1_m, x2_mps) * u_Pa;
  }
};

// (3): reduce the physical model at P0 for one damping branch; the spring
// branch is the one P0 lies on.
[[nodiscard]] inline ReducedModel reduce(const PhysicalParams& p, double P0_Pa, DampingBranch damping_branch) noexcept {
  const SpringBranch spring_branch = p.spring_branch(P0_Pa);
  const AffineInPressure& K = p.spring_coeffs(spring_branch);
  const AffineInPressure& B = p.damping_coeffs(damping_branch);
  const double M = p.mass_kg;
  ReducedModel m;
  m.P0_Pa = P0_Pa;
  m.x0_m = p.equilibrium_contraction(P0_Pa);
  m.Bbar = B.at(P0_Pa) / M;
  m.Kbar = K.at(P0_Pa) / M;
  m.a = -B.slope / M;
  m.b = -K.slope / M;
  m.c = (p.force.slope - K.slope * m.x0_m) / M;
  m.damping_branch = damping_branch;
  m.spring_branch = spring_branch;
  return m;
}

struct Interval {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void include(double v) noexcept { lo = std::min(lo, v); hi = std::max(hi, v); }
  [[nodiscard]] bool contains(double v) const noexcept { return v >= lo && v <= hi; }
  [[nodiscard]] double abs_max() const noexcept { return std::max(std::abs(lo), std::abs(hi)); }
};

// Ranges of B̄, K̄, a, b, c (and of g over a state box) when the nominal
// pressure P0 is taken anywhere in [P_lo, P_hi] on either damping branch —
// the "uncertain parameters" of Section II.A. Not real-time (it scans a grid).
struct ReducedModelBounds {
  Interval Bbar, Kbar, a, b, c, x0;
  // g(x) = a·x2 + b·x1 + c over |x1| ≤ x1_max, |x2| ≤ x2_max for every model above.
  Interval g;
};

[[nodiscard]] inline ReducedModelBounds reduced_model_bounds(const PhysicalParams& p, double P_lo_Pa, double P_hi_Pa,
                                                             double x1_max_m, double x2_max_mps,
                                                             int grid_points = 2001) {
  ReducedModelBounds r;
  auto add = [&](double P) {
    for (DampingBranch db : {DampingBranch::inflation, DampingBranch::deflation}) {
      const ReducedModel m = reduce(p, P, db);
      r.Bbar.include(m.Bbar);
      r.Kbar.include(m.Kbar);
      r.a.include(m.a);
      r.b.include(m.b);
      r.c.include(m.c);
      r.x0.include(m.x0_m);
      for (double s1 : {-1.0, 1.0})
        for (double s2 : {-1.0, 1.0}) r.g.include(m.input_gain(s1 * x1_max_m, s2 * x2_max_mps));
    }
  };
  for (int i = 0; i < grid_points; ++i) add(P_lo_Pa + (P_hi_Pa - P_lo_Pa) * i / (grid_points - 1));
  // Both sides of the spring threshold, where the affine pieces end.
  if (p.spring_threshold_Pa >= P_lo_Pa && p.spring_threshold_Pa <= P_hi_Pa) {
    add(p.spring_threshold_Pa);
    add(std::nextafter(p.spring_threshold_Pa, std::numeric_limits<double>::infinity()));
  }
  return r;
}

// The nominal continuous-time LTI model of (3) about x = 0 (g ≈ c):
// ẋ = A x + B u, y = x1.  Used for lifted ILC models, estimators and gain limits.
struct ContinuousStateSpace {
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
  Eigen::RowVector2d C;
};
[[nodiscard]] inline ContinuousStateSpace nominal_state_space(const ReducedModel& m) noexcept {
  ContinuousStateSpace s;
  s.A << 0.0, 1.0, -m.Kbar, -m.Bbar;
  s.B << 0.0, m.c;
  s.C << 1.0, 0.0;
  return s;
}

}  // namespace pmilc::core
