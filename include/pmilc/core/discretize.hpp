// Zero-order-hold (ZOH) discretisation of a continuous SISO LTI system
//   ẋ = A x + B u,  y = C x + D u
// at a sample period dt: u is held constant over each tick (what the valve
// command does), so the exact sampled model is
//   x[k+1] = Ad x[k] + Bd u[k],  y[k] = C x[k] + D u[k],
//   [Ad Bd; 0 I] = exp([A B; 0 0]·dt)                 (Van Loan's augmented matrix)
// The matrix exponential is Eigen's (unsupported/MatrixFunctions: scaling and
// squaring with Padé approximants), behind numerics::matrix_exponential: compiled once in the
// project's build, inline for a header-only user (compiled.hpp). Configure-time only; nothing here
// runs per tick. The model types are in state_space.hpp.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pmilc/core/numerics.hpp"
#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reduced_model.hpp"
#include "pmilc/core/state_space.hpp"

namespace pmilc::core {

// ZOH discretisation; throws on a non-positive or non-finite dt or a non-finite model.
template <int Nx>
[[nodiscard]] DiscreteStateSpace<Nx> discretize_zoh(const ContinuousLti<Nx>& c, double dt_s) {
  static_assert(Nx > 0, "discretize_zoh: the order must be fixed and positive");
  if (!(dt_s > 0.0) || !std::isfinite(dt_s))
    throw std::invalid_argument("discretize_zoh: sample period dt must be finite and > 0 (got " +
                                std::to_string(dt_s) + " s)");
  if (!c.A.allFinite() || !c.B.allFinite() || !c.C.allFinite() || !std::isfinite(c.D))
    throw std::invalid_argument("discretize_zoh: the continuous model has non-finite entries");
  Eigen::Matrix<double, Nx + 1, Nx + 1> M = Eigen::Matrix<double, Nx + 1, Nx + 1>::Zero();
  M.template topLeftCorner<Nx, Nx>() = c.A * dt_s;
  M.template topRightCorner<Nx, 1>() = c.B * dt_s;
  const Eigen::Matrix<double, Nx + 1, Nx + 1> E = numerics::matrix_exponential<Nx + 1>(M);
  DiscreteStateSpace<Nx> d;
  d.A = E.template topLeftCorner<Nx, Nx>();
  d.B = E.template topRightCorner<Nx, 1>();
  d.C = c.C;
  d.D = c.D;
  d.dt_s = dt_s;
  if (!d.A.allFinite() || !d.B.allFinite())
    throw std::invalid_argument("discretize_zoh: exp(A·dt) overflowed (dt too large for this A)");
  return d;
}

// The PM's nominal reduced model (3) about x = 0 (g ≈ c), y = x1, D = 0.
[[nodiscard]] inline ContinuousLti<2> to_lti(const ContinuousStateSpace& s) noexcept {
  ContinuousLti<2> c;
  c.A = s.A;
  c.B = s.B;
  c.C = s.C;
  c.D = 0.0;
  return c;
}

// nominal_state_space(reduce(params, P0, branch)) sampled with ZOH at the tick period.
[[nodiscard]] inline DiscreteStateSpace<2> nominal_discrete_model(const PhysicalParams& p, double P0_Pa,
                                                                  DampingBranch branch, double dt_s) {
  return discretize_zoh(to_lti(nominal_state_space(reduce(p, P0_Pa, branch))), dt_s);
}

}  // namespace pmilc::core
