// Three-element pneumatic-muscle model, paper eq. (1), with the identified
// parameters of eq. (44) as defaults. SI units throughout: pressure P in Pa,
// contraction x_s in m (absolute, positive = contraction), force in N.
#pragma once

#include <cmath>

namespace pmilc::core {

inline constexpr double kStandardGravity = 9.81;  // m/s², the value the paper's 49 N load implies

// An affine function of pressure: value(P) = slope·P + offset.
struct AffineInPressure {
  double slope = 0.0;   // [unit / Pa]
  double offset = 0.0;  // [unit]
  [[nodiscard]] constexpr double at(double pressure_Pa) const noexcept { return slope * pressure_Pa + offset; }
};

// Which damping coefficients of (1)/(44) apply: B depends on whether the muscle
// is being inflated (pressure rising) or deflated (pressure falling).
enum class DampingBranch { inflation, deflation };
// Which spring coefficients of (44) apply: low for P ≤ threshold, high above.
enum class SpringBranch { low, high };

struct PhysicalParams {
  // (44): B(P) [N·s/m], F(P) [N], K(P) [N/m] — affine in P [Pa].
  AffineInPressure damping_inflation{-1.52e-4, 2829.76};
  AffineInPressure damping_deflation{-1.25e-3, 3068.4};
  AffineInPressure force{0.0024, -146.8};
  AffineInPressure spring_low{-0.205, 39542.0};   // 0 < P ≤ spring_threshold_Pa
  AffineInPressure spring_high{0.025, 1819.6};    // spring_threshold_Pa < P ≤ 6e5 Pa
  double spring_threshold_Pa = 1.75528e5;
  double mass_kg = 49.0 / kStandardGravity;        // the paper's 49 N load
  double gravity_mps2 = kStandardGravity;

  [[nodiscard]] constexpr SpringBranch spring_branch(double pressure_Pa) const noexcept {
    return pressure_Pa <= spring_threshold_Pa ? SpringBranch::low : SpringBranch::high;
  }
  [[nodiscard]] constexpr const AffineInPressure& spring_coeffs(SpringBranch branch) const noexcept {
    return branch == SpringBranch::low ? spring_low : spring_high;
  }
  [[nodiscard]] constexpr const AffineInPressure& damping_coeffs(DampingBranch branch) const noexcept {
    return branch == DampingBranch::inflation ? damping_inflation : damping_deflation;
  }
  // K(P) of (1)/(44), piecewise by the pressure threshold.
  [[nodiscard]] constexpr double spring(double pressure_Pa) const noexcept {
    return spring_coeffs(spring_branch(pressure_Pa)).at(pressure_Pa);
  }
  // B(P) of (1)/(44) for the given inflation/deflation branch.
  [[nodiscard]] constexpr double damping(double pressure_Pa, DampingBranch branch) const noexcept {
    return damping_coeffs(branch).at(pressure_Pa);
  }
  // F(P) of (1)/(44).
  [[nodiscard]] constexpr double contraction_force(double pressure_Pa) const noexcept { return force.at(pressure_Pa); }
  [[nodiscard]] constexpr double load_weight_N() const noexcept { return mass_kg * gravity_mps2; }

  // Equilibrium (2): K(P0)·x0 = F(P0) − M·g  →  x0 [m].
  [[nodiscard]] constexpr double equilibrium_contraction(double pressure_Pa) const noexcept {
    return (contraction_force(pressure_Pa) - load_weight_N()) / spring(pressure_Pa);
  }
  // Static reach: the contraction the muscle settles at under a constant pressure — the same as (2).
  // Acceleration ẍ_s from (1): M ẍ_s = F(P) − M g − B(P) ẋ_s − K(P) x_s, plus an external force [N]
  // (e.g. friction, written so that a positive value accelerates contraction).
  [[nodiscard]] constexpr double acceleration(double x_s_m, double xdot_s_mps, double pressure_Pa,
                                              DampingBranch branch, double external_force_N = 0.0) const noexcept {
    return (contraction_force(pressure_Pa) - load_weight_N() - damping(pressure_Pa, branch) * xdot_s_mps -
            spring(pressure_Pa) * x_s_m + external_force_N) /
           mass_kg;
  }
};

// Builds the parameter set for another load: mass from the load's weight in N.
[[nodiscard]] constexpr PhysicalParams with_load_weight(PhysicalParams p, double load_weight_N) noexcept {
  p.mass_kg = load_weight_N / p.gravity_mps2;
  return p;
}
[[nodiscard]] constexpr PhysicalParams with_load_mass(PhysicalParams p, double mass_kg) noexcept {
  p.mass_kg = mass_kg;
  return p;
}

}  // namespace pmilc::core
