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
  built_params_ = params_;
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

namespace {
// One classical RK4 substep of (x_s, v) under ẍ_s = acc(x, v); also returns the velocities
// at which stages 2–4 evaluate acc (where a Coulomb sgn(v) is read).
struct Substep {
  double x, v, v2, v3, v4;
};
template <typename Acc>
// Always inlined: the three basis substeps of Plant::step then fold their constant 0/1 inputs
// (GCC kept it out of line: 7.5 % of a 20-trial rcilc study, issue 8).
[[gnu::always_inline]] inline Substep rk4_substep(double x, double v, double h, Acc acc) noexcept {
  const double h2 = 0.5 * h;
  const double k1x = v, k1v = acc(x, v);
  const double k2x = v + h2 * k1v, k2v = acc(x + h2 * k1x, k2x);
  const double k3x = v + h2 * k2v, k3v = acc(x + h2 * k2x, k3x);
  const double k4x = v + h * k3v, k4v = acc(x + h * k3x, k4x);
  return {x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
          k2x, k3x, k4x};
}
// Perfectly inelastic end stops: sit on the stop, no velocity into it.
void clamp_to_stops(double& x, double& v, double lo, double hi) noexcept {
  if (x < lo) {
    x = lo;
    v = std::max(v, 0.0);
  } else if (x > hi) {
    x = hi;
    v = std::min(v, 0.0);
  }
}
}  // namespace

void Plant::step_reference(double P) noexcept {
  if (P > state_.pressure_Pa) state_.damping_branch = DampingBranch::inflation;
  else if (P < state_.pressure_Pa) state_.damping_branch = DampingBranch::deflation;
  state_.pressure_Pa = P;
  const DampingBranch br = state_.damping_branch;
  const auto acc = [&](double x, double v) noexcept { return acceleration(x, v, P, br); };
  const double h = tick_s_ / substeps_;
  const double lo = end_stop_.min_contraction_m, hi = end_stop_.max_contraction_m;
  for (int i = 0; i < substeps_; ++i) {
    const Substep r = rk4_substep(state_.x_s_m, state_.v_mps, h, acc);
    state_.x_s_m = r.x;
    state_.v_mps = r.v;
    clamp_to_stops(state_.x_s_m, state_.v_mps, lo, hi);
  }
  state_.at_end_stop = state_.x_s_m <= lo || state_.x_s_m >= hi;
  ++state_.ticks;
}

Plant::TickCoefficients Plant::tick_coefficients(double P, DampingBranch br) const noexcept {
  // Within a tick P and the branch are fixed, so both models' ẍ_s is affine in (x_s, v)
  // plus the Coulomb sgn term: a = c0 + kx·x_s + kv·v − coulomb·sgn(v). Computing c0, kx,
  // kv once per tick (instead of F, B, K, the branch test and a division at each of the
  // 4·S RK4 stages) is what makes the step cheap; it only reassociates the arithmetic.
  TickCoefficients c;
  if (model_ == PlantModel::physical) {  // (1) with (44): (F − Mg − B·v − K·x_s)/M
    const double inv_M = 1.0 / params_.mass_kg;
    c.c0 = (params_.contraction_force(P) - params_.load_weight_N()) * inv_M;
    c.kx = -params_.spring(P) * inv_M;
    c.kv = -params_.damping(P, br) * inv_M;
  } else {  // (4): −K̄x1 − B̄x2 + (a·x2 + b·x1 + c)·u with x1 = x_s − x0, u = P − P0
    const core::ReducedModel& m = br == DampingBranch::inflation ? reduced_inflation_ : reduced_deflation_;
    const double u = P - P0_Pa_;
    c.kx = -m.Kbar + m.b * u;
    c.kv = -m.Bbar + m.a * u;
    c.c0 = m.c * u - c.kx * x0_m_;
  }
  if (friction_.enabled) {  // d of Section V.B: ∓(m·sgn(v) + n·v)
    const double s = friction_.sign == FrictionSign::physical ? -1.0 : 1.0;
    c.kv += s * friction_.viscous_per_s;
    c.coulomb = -s * friction_.coulomb_mps2;
  }
  return c;
}


void Plant::scale_parameters(double force, double spring, double damping) noexcept {
  auto scaled = [](core::AffineInPressure a, double f) { return core::AffineInPressure{a.slope * f, a.offset * f}; };
  params_.force = scaled(built_params_.force, force);
  params_.spring_low = scaled(built_params_.spring_low, spring);
  params_.spring_high = scaled(built_params_.spring_high, spring);
  params_.damping_inflation = scaled(built_params_.damping_inflation, damping);
  params_.damping_deflation = scaled(built_params_.damping_deflation, damping);
}

void Plant::step(double P) noexcept {
  // Piecewise B of (1): inflation while the pressure rises, deflation while it falls;
  // an unchanged pressure keeps the branch.
  if (P > state_.pressure_Pa) state_.damping_branch = DampingBranch::inflation;
  else if (P < state_.pressure_Pa) state_.damping_branch = DampingBranch::deflation;
  state_.pressure_Pa = P;
  const TickCoefficients c = tick_coefficients(P, state_.damping_branch);
  const auto sgn = [](double v) noexcept { return (v > 0.0) ? 1.0 : (v < 0.0 ? -1.0 : 0.0); };
  const auto acc = [&](double x, double v) noexcept { return c.c0 + c.kx * x + c.kv * v - c.coulomb * sgn(v); };

  // Classical RK4 on (x_s, v), P held over the tick (zero-order hold). While sgn(v) is the
  // same s at all four stages, ẍ_s = kx·x + kv·v + g with g = c0 − coulomb·s is affine, so
  // the substep is the affine map (x, v, g) ↦ x·X + v·V + g·G of three basis substeps
  // computed once per tick: the same RK4 step, without the 4-stage dependency chain.
  // Stage velocities are part of the map, so the sign condition is checked exactly; any
  // substep where it fails (a velocity reversal, v = 0) runs stage by stage.
  const double h = tick_s_ / substeps_;
  const auto lin = [&c](double x, double v) noexcept { return c.kx * x + c.kv * v; };
  const Substep X = rk4_substep(1.0, 0.0, h, lin);
  const Substep V = rk4_substep(0.0, 1.0, h, lin);
  const Substep G = rk4_substep(0.0, 0.0, h, [&lin](double x, double v) noexcept { return lin(x, v) + 1.0; });
  double x = state_.x_s_m, v = state_.v_mps;
  const double lo = end_stop_.min_contraction_m, hi = end_stop_.max_contraction_m;
  for (int i = 0; i < substeps_; ++i) {
    const double s = sgn(v);
    const double g = c.c0 - c.coulomb * s;
    const bool affine = c.coulomb == 0.0 ||
                        (s != 0.0 && (x * X.v2 + v * V.v2 + g * G.v2) * s > 0.0 &&
                         (x * X.v3 + v * V.v3 + g * G.v3) * s > 0.0 && (x * X.v4 + v * V.v4 + g * G.v4) * s > 0.0);
    if (affine) {
      const double xn = x * X.x + v * V.x + g * G.x;
      v = x * X.v + v * V.v + g * G.v;
      x = xn;
    } else {
      const Substep r = rk4_substep(x, v, h, acc);
      x = r.x;
      v = r.v;
    }
    clamp_to_stops(x, v, lo, hi);
  }
  state_.x_s_m = x;
  state_.v_mps = v;
  state_.at_end_stop = x <= lo || x >= hi;
  ++state_.ticks;
}

}  // namespace pmilc::sim
