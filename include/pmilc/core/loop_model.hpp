// The sampled loop the two configure-time limits are computed for: gain_limit.hpp (kv*, the
// largest stable velocity feedback gain) and learning_limit.hpp (γ*, the largest learning gain
// that decays every frequency at a frozen phase). One tick k, as the study runner and the daemon run it:
//   y[k]  = x1(t_{k−d})                            sensor, d ticks of delay
//   x̂[k]  = estimator(y[k], u[k−1])                plant-state | filtered FD | Kalman
//   u[k]  = −kv·(x̂2[k] + r·x̂1[k])                 the feedback under test (r = kp/kv [1/s])
//   over [t_k, t_{k+1}]: u held (ZOH) → valve lag τ Ṗa = u − Pa → plant
//   plant:  ẋ1 = x2,  ẋ2 = −K̄ x1 − B̄ x2 + c·Pa    (3) linearised on one branch of (44)
// The loop is linear in the stacked state ξ = [x1, x2, (Pa), y-delay line (d), estimator state
// (0 or 2), u[k−1]], ξ[k+1] = Φ(kv)·ξ[k] + Γ·u_ff[k]. Configure-time only (allocates): never per tick.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pmilc/core/discretize.hpp"
#include "pmilc/core/numerics.hpp"

namespace pmilc::core {

// Local linear model of (1) on one branch of (44): ẍ = −K̄ x − B̄ ẋ + c·Pa.
struct LoopPlant {
  double Kbar = 0.0;  // K(P)/M [1/s²]
  double Bbar = 0.0;  // B(P)/M [1/s]
  double c = 0.0;     // ∂ẍ/∂P = (F1 − K1 x_s − B1 ẋ_s)/M [(m/s²)/Pa]
};

// Local model of the physical plant (1) at an operating point (x_s, ẋ_s, P) on the given
// damping branch: the spring branch is the one P lies on.
[[nodiscard]] inline LoopPlant local_plant(const PhysicalParams& p, double x_s_m, double xdot_s_mps, double P_Pa,
                                           DampingBranch branch) noexcept {
  const AffineInPressure& K = p.spring_coeffs(p.spring_branch(P_Pa));
  const AffineInPressure& B = p.damping_coeffs(branch);
  return {K.at(P_Pa) / p.mass_kg, B.at(P_Pa) / p.mass_kg,
          (p.force.slope - K.slope * x_s_m - B.slope * xdot_s_mps) / p.mass_kg};
}

enum class LoopEstimatorKind { plant_state, filtered_difference, kalman };

// The velocity estimator in the loop, as a linear map (matches core/estimator.hpp).
struct LoopEstimator {
  LoopEstimatorKind kind = LoopEstimatorKind::plant_state;
  double fd_alpha = 1.0;                                  // FilteredDifference::alpha()
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();        // Kalman model (ZOH at dt), may differ from the plant
  Eigen::Vector2d B = Eigen::Vector2d::Zero();
  Eigen::Vector2d K = Eigen::Vector2d::Zero();            // SteadyStateKalman::gain()
};

struct LoopTiming {
  double dt_s = 1e-3;          // tick [s]
  double valve_lag_s = 0.0;    // first-order valve lag τ [s]; 0 = none
  int sensor_delay_ticks = 0;  // d
};

namespace detail {
// The plant's ZOH (2 states, 3 with the valve lag): fixed-capacity storage, no heap per loop.
using PlantMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;
using PlantVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;
// ZOH of the plant with the valve lag as a third state (or without it when τ = 0).
inline void plant_zoh(const LoopPlant& pl, const LoopTiming& t, PlantMatrix& Ad, PlantVector& Bd) {
  if (t.valve_lag_s > 0.0) {
    ContinuousLti<3> c;
    c.A << 0.0, 1.0, 0.0, -pl.Kbar, -pl.Bbar, pl.c, 0.0, 0.0, -1.0 / t.valve_lag_s;
    c.B << 0.0, 0.0, 1.0 / t.valve_lag_s;
    const DiscreteStateSpace<3> d = discretize_zoh(c, t.dt_s);
    Ad = d.A;
    Bd = d.B;
  } else {
    ContinuousLti<2> c;
    c.A << 0.0, 1.0, -pl.Kbar, -pl.Bbar;
    c.B << 0.0, pl.c;
    const DiscreteStateSpace<2> d = discretize_zoh(c, t.dt_s);
    Ad = d.A;
    Bd = d.B;
  }
}
}  // namespace detail

namespace detail {
// Φ(kv) from the plant's ZOH (Ad, Bd): the columns advance each unit vector through one tick (the
// map is linear). Two work vectors for all columns (was two allocations per column).
inline Eigen::MatrixXd closed_loop_matrix_from(const PlantMatrix& Ad, const PlantVector& Bd, const LoopTiming& t,
                                               const LoopEstimator& est, double kv, double r) {
  const Eigen::Index np = Ad.rows();
  const Eigen::Index nd = t.sensor_delay_ticks;
  const Eigen::Index ne = est.kind == LoopEstimatorKind::plant_state ? 0 : 2;
  const Eigen::Index iy = np, ie = np + nd, iu = np + nd + ne, n = iu + 1;
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(n), next(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j > 0) xi(j - 1) = 0.0;
    xi(j) = 1.0;
    const double y = nd == 0 ? xi(0) : xi(iy + nd - 1);  // x1(t_{k−d})
    const double u_prev = xi(iu);
    Eigen::Vector2d xhat = Eigen::Vector2d::Zero(), est_next = Eigen::Vector2d::Zero();
    switch (est.kind) {
      case LoopEstimatorKind::plant_state: xhat << xi(0), xi(1); break;
      case LoopEstimatorKind::filtered_difference: {  // estimator state [y[k−1], v[k−1]]
        const double v = xi(ie + 1) + est.fd_alpha * ((y - xi(ie)) / t.dt_s - xi(ie + 1));
        xhat << y, v;
        est_next << y, v;
        break;
      }
      case LoopEstimatorKind::kalman: {  // estimator state x̂[k−1]
        const Eigen::Vector2d prior = est.A * xi.segment<2>(ie) + est.B * u_prev;
        xhat = prior + est.K * (y - prior(0));
        est_next = xhat;
        break;
      }
    }
    const double u = -kv * (xhat(1) + r * xhat(0));
    next.setZero();
    next.head(np) = Ad * xi.head(np) + Bd * u;
    if (nd > 0) {
      next(iy) = xi(0);
      for (Eigen::Index m = 1; m < nd; ++m) next(iy + m) = xi(iy + m - 1);
    }
    if (ne > 0) next.segment<2>(ie) = est_next;
    next(iu) = u;
    Phi.col(j) = next;
  }
  return Phi;
}
}  // namespace detail

// Φ(kv) of the loop above for u = −kv·(x̂2 + r·x̂1).
[[nodiscard]] inline Eigen::MatrixXd closed_loop_matrix(const LoopPlant& pl, const LoopTiming& t,
                                                        const LoopEstimator& est, double kv, double r) {
  if (t.sensor_delay_ticks < 0) throw std::invalid_argument("gain limit: sensor delay must be >= 0 ticks");
  detail::PlantMatrix Ad;
  detail::PlantVector Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  return detail::closed_loop_matrix_from(Ad, Bd, t, est, kv, r);
}

// Φ balanced by a diagonal similarity of powers of 2 (Osborne / Parlett–Reinsch, as LAPACK's
// dgebal without permutations: exact in floating point, same eigenvalues). Φ mixes entries of
// ~1e-11 (ZOH terms) with kv·(…) ~ 1e7 in the u row; unbalanced, the QR eigenvalues near
// |z| = 1 scatter by ~1e-3 from gain to gain (measured against numpy's balanced dgeev).
// scale (optional): D with the result = D⁻¹·A·D.
[[nodiscard]] inline Eigen::MatrixXd balanced(Eigen::MatrixXd A, Eigen::VectorXd* scale = nullptr) {
  const Eigen::Index n = A.rows();
  if (scale) scale->setOnes(n);
  for (bool done = false; !done;) {
    done = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;  // off-diagonal column / row 1-norms
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          c += std::abs(A(j, i));
          r += std::abs(A(i, j));
        }
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      while (c < r / 2.0) { f *= 2.0; c *= 4.0; }
      while (c >= r * 2.0) { f /= 2.0; c /= 4.0; }
      if ((c + r) / f < 0.95 * s) {
        done = false;
        A.row(i) /= f;
        A.col(i) *= f;
        if (scale) (*scale)(i) *= f;
      }
    }
  }
  return A;
}

[[nodiscard]] inline double spectral_radius(const Eigen::MatrixXd& Phi) {
  Eigen::VectorXcd lambda;
  if (!numerics::eigenvalues(balanced(Phi), lambda))
    throw std::invalid_argument("gain limit: eigenvalue computation failed");
  return lambda.cwiseAbs().maxCoeff();
}

namespace detail {
// Γ of the loop above from the plant's ZOH input column Bd.
inline Eigen::VectorXd closed_loop_input_from(const PlantVector& Bd, const LoopTiming& t, const LoopEstimator& est) {
  const Eigen::Index ne = est.kind == LoopEstimatorKind::plant_state ? 0 : 2;
  const Eigen::Index n = Bd.size() + t.sensor_delay_ticks + ne + 1;
  Eigen::VectorXd G = Eigen::VectorXd::Zero(n);
  G.head(Bd.size()) = Bd;
  G(n - 1) = 1.0;
  return G;
}
}  // namespace detail

// Feed-forward input of the loop above: ξ[k+1] = Φ ξ[k] + Γ u_ff[k], u = u_ff − kv(x̂2 + r x̂1)
// (u_ff enters the valve like u and the u[k−1] register the Kalman filter reads).
[[nodiscard]] inline Eigen::VectorXd closed_loop_input(const LoopPlant& pl, const LoopTiming& t, const LoopEstimator& est) {
  detail::PlantMatrix Ad;
  detail::PlantVector Bd;
  detail::plant_zoh(pl, t, Ad, Bd);
  return detail::closed_loop_input_from(Bd, t, est);
}

}  // namespace pmilc::core
