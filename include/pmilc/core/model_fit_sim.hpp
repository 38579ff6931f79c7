// Open-loop simulation of model (1) along a known applied-pressure sequence: what the
// estimator's held-back residual compares the measured position with (output error).
// RK4 with a zero-order hold on P over each tick, friction with the physical sign
// (ẍ_s −= m·sgn(ẋ) + n·ẋ), the end stop x_s ≥ 0 (inelastic), as the sim's plant does.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>

#include "pmilc/core/physical_model.hpp"

namespace pmilc::core {

struct KnownFriction {
  double coulomb_mps2 = 0.0;  // m of Section V.B [m/s²]
  double viscous_per_s = 0.0; // n [1/s]
};

// x[j] = x_s − x0 at the start of tick first+j for j = 0 … count; starts from (x_start, v_start).
// P_Pa[k], branch[k]: applied pressure and damping branch during tick k.
inline void simulate_model(const PhysicalParams& p, double x0_m, const KnownFriction& f, std::span<const double> P_Pa,
                           std::span<const DampingBranch> branch, std::size_t first, std::size_t count, double dt_s,
                           double x_start_m, double v_start_mps, std::span<double> x_out, int substeps = 4) {
  double xs = x_start_m + x0_m, v = v_start_mps;
  const double h = dt_s / substeps;
  x_out[0] = x_start_m;
  for (std::size_t j = 0; j < count; ++j) {
    const double P = P_Pa[first + j];
    const DampingBranch b = branch[first + j];
    const double K = p.spring(P), B = p.damping(P, b) / p.mass_kg + f.viscous_per_s;
    const double c = (p.contraction_force(P) - p.load_weight_N()) / p.mass_kg;
    const double kx = K / p.mass_kg;
    auto acc = [&](double x, double vv) {
      const double sgn = vv > 0.0 ? 1.0 : (vv < 0.0 ? -1.0 : 0.0);
      return c - kx * x - B * vv - f.coulomb_mps2 * sgn;
    };
    for (int s = 0; s < substeps; ++s) {
      const double a1 = acc(xs, v);
      const double a2 = acc(xs + 0.5 * h * v, v + 0.5 * h * a1);
      const double a3 = acc(xs + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2);
      const double a4 = acc(xs + h * (v + 0.5 * h * a2), v + h * a3);
      xs += h * (v + h / 6.0 * (a1 + a2 + a3));
      v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
      if (xs < 0.0) {
        xs = 0.0;
        v = std::max(v, 0.0);
      }
    }
    x_out[j + 1] = xs - x0_m;
  }
}

}  // namespace pmilc::core
