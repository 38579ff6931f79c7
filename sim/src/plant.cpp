#include "pmilc/sim/plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pmilc::sim {

using core::DampingBranch;

PlantModel parse_plant_model(std::string_view s) {
  if (s == "physical") return PlantModel::physical;
  if (s == "reduced") return PlantModel::reduced;
  throw std::invalid_argument("plant model must be \"physical\" or \"reduced\", got \"" + std::string(s) + "\"");
}

FrictionSign parse_friction_sign(std::string_view s) {
  if (s == "physical") return FrictionSign::physical;
  if (s == "paper") return FrictionSign::paper;
  throw std::invalid_argument("friction_sign must be \"physical\" or \"paper\", got \"" + std::string(s) + "\"");
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sim plant: " + what);
}
bool finite(double v) { return std::isfinite(v); }
}  // namespace

double fastest_pole_magnitude(const core::PhysicalParams& p, double P_lo_Pa, double P_hi_Pa, double viscous_per_s) {
  // Poles of M s² + (B + M n) s + K = 0 (viscous friction adds M·n of damping; counted
  // with |n| so that either sign convention is covered).
  const double M = p.mass_kg;
  double worst = 0.0;
  auto add = [&](double P) {
    for (DampingBranch br : {DampingBranch::inflation, DampingBranch::deflation}) {
      const double B = std::abs(p.damping(P, br)) + M * std::abs(viscous_per_s);
      const double K = p.spring(P);
      const double disc = B * B - 4.0 * M * K;
      const double mag = disc >= 0.0 ? (B + std::sqrt(disc)) / (2.0 * M) : std::sqrt(K / M);
      worst = std::max(worst, mag);
    }
  };
  constexpr int kGrid = 601;
  for (int i = 0; i < kGrid; ++i) add(P_lo_Pa + (P_hi_Pa - P_lo_Pa) * i / (kGrid - 1));
  add(std::nextafter(p.spring_threshold_Pa, 1e300));
  return worst;
}

int auto_substeps(const core::PhysicalParams& p, double tick_s, double viscous_per_s) {
  const double lambda = fastest_pole_magnitude(p, 0.0, 6.0e5, viscous_per_s);
  const double s = std::ceil(tick_s * lambda / kAutoSubstepTarget);
  return static_cast<int>(std::clamp(s, 1.0, static_cast<double>(kMaxSubsteps)));
}

Plant::Plant(const PlantSettings& s, double tick_s)
    : params_(core::with_load_weight(s.params, s.load_weight_N)),
      model_(s.model),
      friction_(s.friction),
      end_stop_(s.end_stop),
      P0_Pa_(s.nominal_pressure_Pa),
      x0_m_(0.0),
      tick_s_(tick_s),
      substeps_(s.substeps_per_tick) {
  require(finite(tick_s) && tick_s > 0.0, "tick_s must be a finite time > 0 s, got " + std::to_string(tick_s));
  if (s.mass_override_kg) {
    require(finite(*s.mass_override_kg) && *s.mass_override_kg > 0.0,
            "mass_override_kg must be > 0 kg, got " + std::to_string(*s.mass_override_kg));
    params_ = core::with_load_mass(params_, *s.mass_override_kg);
  } else {
    require(finite(s.load_weight_N) && s.load_weight_N > 0.0,
            "load_weight_N must be > 0 N (use mass_override_kg for a near-zero load), got " +
                std::to_string(s.load_weight_N));
  }
  require(finite(params_.gravity_mps2) && params_.gravity_mps2 > 0.0, "gravity must be > 0 m/s²");
  require(finite(P0_Pa_) && P0_Pa_ > 0.0, "nominal_pressure_Pa must be > 0 Pa, got " + std::to_string(P0_Pa_));
  require(params_.spring(P0_Pa_) > 0.0, "K(P0) must be > 0 N/m for an equilibrium (2) to exist");
  x0_m_ = params_.equilibrium_contraction(P0_Pa_);  // (2)
  require(finite(x0_m_), "x0 from (2) is not finite");
  require(finite(friction_.coulomb_mps2) && friction_.coulomb_mps2 >= 0.0 && finite(friction_.viscous_per_s) &&
              friction_.viscous_per_s >= 0.0,
          "friction coefficients m [m/s²] and n [1/s] must be finite and ≥ 0");
  require(!std::isnan(end_stop_.min_contraction_m) && !std::isnan(end_stop_.max_contraction_m) &&
              end_stop_.min_contraction_m < end_stop_.max_contraction_m,
          "end stops need min_contraction_m < max_contraction_m");
  require(x0_m_ >= end_stop_.min_contraction_m && x0_m_ <= end_stop_.max_contraction_m,
          "x0 = " + std::to_string(x0_m_) + " m from (2) lies outside the end stops");
  require(substeps_ >= 0 && substeps_ <= kMaxSubsteps,
          "substeps_per_tick must be 0 (auto) … " + std::to_string(kMaxSubsteps));
  if (substeps_ == 0) substeps_ = auto_substeps(params_, tick_s_, friction_.viscous_per_s);

  reduced_inflation_ = core::reduce(params_, P0_Pa_, DampingBranch::inflation);  // (3)
  reduced_deflation_ = core::reduce(params_, P0_Pa_, DampingBranch::deflation);

  const double P_init = std::isnan(s.initial_pressure_Pa) ? P0_Pa_ : s.initial_pressure_Pa;
  require(finite(P_init) && P_init >= 0.0, "initial_pressure_Pa must be ≥ 0 Pa");
  require(finite(s.initial_x_m) && finite(s.initial_velocity_mps), "initial state must be finite");
  state_.x_s_m = x0_m_ + s.initial_x_m;
  require(state_.x_s_m >= end_stop_.min_contraction_m && state_.x_s_m <= end_stop_.max_contraction_m,
          "initial_x_m puts x_s outside the end stops");
  state_.v_mps = s.initial_velocity_mps;
  state_.pressure_Pa = P_init;
  state_.damping_branch = s.initial_damping_branch;
}

double Plant::acceleration(double x_s_m, double v_mps, double pressure_Pa, DampingBranch branch) const noexcept {
  const double d = friction_acceleration(friction_, v_mps);
  if (model_ == PlantModel::physical) {
    // (1) with (44); d enters as a force M·d.
    return params_.acceleration(x_s_m, v_mps, pressure_Pa, branch, params_.mass_kg * d);
  }
  // (3)/(4): ẋ2 = θᵀx + g(x)u + d, x = x_s − x0, u = P − P0.
  const core::ReducedModel& m = branch == DampingBranch::inflation ? reduced_inflation_ : reduced_deflation_;
  return m.acceleration(x_s_m - x0_m_, v_mps, pressure_Pa - P0_Pa_) + d;
}

void Plant::apply_end_stops() noexcept {
  // Perfectly inelastic stop: sit on the stop, no velocity into it.
  if (state_.x_s_m < end_stop_.min_contraction_m) {
    state_.x_s_m = end_stop_.min_contraction_m;
    state_.v_mps = std::max(state_.v_mps, 0.0);
  } else if (state_.x_s_m > end_stop_.max_contraction_m) {
    state_.x_s_m = end_stop_.max_contraction_m;
    state_.v_mps = std::min(state_.v_mps, 0.0);
  }
}

void Plant::step(double P) noexcept {
  // Piecewise B of (1): inflation while the pressure rises, deflation while it falls;
  // an unchanged pressure keeps the branch.
  if (P > state_.pressure_Pa) state_.damping_branch = DampingBranch::inflation;
  else if (P < state_.pressure_Pa) state_.damping_branch = DampingBranch::deflation;
  state_.pressure_Pa = P;
  const DampingBranch br = state_.damping_branch;

  // Classical RK4 on (x_s, v), P held over the tick (zero-order hold).
  const double h = tick_s_ / substeps_;
  for (int i = 0; i < substeps_; ++i) {
    const double x = state_.x_s_m, v = state_.v_mps;
    const double k1x = v, k1v = acceleration(x, v, P, br);
    const double k2x = v + 0.5 * h * k1v, k2v = acceleration(x + 0.5 * h * k1x, k2x, P, br);
    const double k3x = v + 0.5 * h * k2v, k3v = acceleration(x + 0.5 * h * k2x, k3x, P, br);
    const double k4x = v + h * k3v, k4v = acceleration(x + h * k3x, k4x, P, br);
    state_.x_s_m = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    state_.v_mps = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    apply_end_stops();
  }
  state_.at_end_stop =
      state_.x_s_m <= end_stop_.min_contraction_m || state_.x_s_m >= end_stop_.max_contraction_m;
  ++state_.ticks;
}

}  // namespace pmilc::sim
