// Shared harness of the feedforward-ILC tests (PD-ILC, inverse ILC, NOILC).
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "pmilc/core/controller.hpp"
#include "pmilc/core/discretize.hpp"
#include "pmilc/core/reference.hpp"

namespace ilc_harness {
// Drives a Controller over trials on a discrete SISO plant (ZOH PM model by default).
// Alignment (Assumption 3): each trial starts where the last ended. Identical initial
// condition (i.i.c.): the plant is reset to x0 at each trial start; the tick-0 sample
// handed to the law is still the end of the previous trial, y_{i−1}[N], which is what
// the laws read as the last lifted error sample (for a feedforward law the tick-0 sample
// does not move u[0], so the substitution is exact).
struct Plant {
  pmilc::core::DiscreteStateSpace<2> m;
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  Eigen::Vector2d x0 = Eigen::Vector2d::Zero();
  bool iic = false;
};
struct Trial {
  Eigen::VectorXd e;     // lifted error e[r] = x_r1[r+1] − x1[r+1], r = 0..N−1 [m]
  Eigen::VectorXd edot;  // x_r2[r+1] − x2[r+1] [m/s]
  Eigen::VectorXd u;     // applied u[0..N−1] [Pa]
};
inline Trial run_trial(pmilc::core::Controller& c, Plant& p, const pmilc::core::ReferenceTrajectory& ref) {
  const std::size_t N = ref.size();
  Trial t{Eigen::VectorXd(static_cast<Eigen::Index>(N)), Eigen::VectorXd(static_cast<Eigen::Index>(N)),
          Eigen::VectorXd(static_cast<Eigen::Index>(N))};
  pmilc::core::TickOutput out;
  for (std::size_t k = 0; k < N; ++k) {
    const pmilc::core::TickInput in{k, {p.x(0), p.x(1)}, ref[k]};
    if (k == 0 && p.iic) p.x = p.x0;
    c.step(in, out);
    p.x = p.m.next(p.x, out.u);
    const auto r = static_cast<Eigen::Index>(k);
    t.u(r) = out.u;
    t.e(r) = ref[(k + 1) % N].x1 - p.x(0);
    t.edot(r) = ref[(k + 1) % N].x2 - p.x(1);
  }
  c.end_trial();
  return t;
}
inline pmilc::core::DiscreteStateSpace<2> pm_model(double dt = 1e-3) {
  return pmilc::core::nominal_discrete_model(pmilc::core::PhysicalParams{}, 1.8e5,
                                             pmilc::core::DampingBranch::inflation, dt);
}
// Relative degree 2 (C B = 0, C A B ≠ 0): two lifted samples wrap into the next trial.
inline pmilc::core::DiscreteStateSpace<2> degree_two_model() {
  pmilc::core::DiscreteStateSpace<2> m;
  m.A << 0.9, 0.1, 0.0, 0.8;
  m.B << 0.0, 1.0;
  m.C << 1.0, 0.0;
  m.dt_s = 1e-3;
  return m;
}
// (45) at frequency f over one period, sampled at 1 ms: starts at rest at x_r1 = 0.
inline pmilc::core::ReferenceTrajectory paper_reference(double f_Hz) {
  pmilc::core::SineReference s;
  s.frequency_Hz = f_Hz;
  return pmilc::core::sample_sine(s, 1.0 / f_Hz, 1e-3);
}
}  // namespace ilc_harness
