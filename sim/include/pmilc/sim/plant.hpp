// The simulated pneumatic muscle: the physical three-element model (1) with the
// identified parameters (44), or the reduced model (3)/(4), plus friction d(x) and
// mechanical end stops, integrated by fixed-step RK4 with S substeps per tick and
// a zero-order hold on the pressure over the tick.
//
// State: absolute contraction x_s [m] and ẋ_s [m/s]; reported as x = x_s − x0 with x0
// from (2) at P0. The plant knows nothing of trials (alignment condition, Assumption 3:
// every tick starts where the last ended).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/reduced_model.hpp"

namespace pmilc::sim {

enum class PlantModel {
  physical,  // (1) with (44): piecewise B by inflation/deflation, piecewise K by the threshold
  reduced,   // (3)/(4) linearised at P0, for the current damping branch (K̄, B̄, a, b, c fixed)
};
// "physical" | "reduced"; throws std::invalid_argument.
[[nodiscard]] PlantModel parse_plant_model(std::string_view s);

// Sign with which d(x) = m·sgn(x2) + n·x2 enters ẋ2.
//   physical: ẋ2 = … − d   (friction opposes motion: it removes energy)
//   paper:    ẋ2 = … + d   (literally as printed in (4); this is anti-friction, it feeds energy in)
enum class FrictionSign { physical, paper };
// "physical" | "paper"; throws std::invalid_argument.
[[nodiscard]] FrictionSign parse_friction_sign(std::string_view s);

struct FrictionSettings {
  bool enabled = true;
  double coulomb_mps2 = 0.02;  // m of Section V.B [m/s²] (d is an acceleration term of (4))
  double viscous_per_s = 2.0;  // n of Section V.B [1/s]
  FrictionSign sign = FrictionSign::physical;
};

// The friction term added to ẋ2 [m/s²]: ∓(m·sgn(v) + n·v), sgn(0) = 0 (no stiction model).
[[nodiscard]] inline double friction_acceleration(const FrictionSettings& f, double v_mps) noexcept {
  if (!f.enabled) return 0.0;
  const double sgn = (v_mps > 0.0) ? 1.0 : (v_mps < 0.0 ? -1.0 : 0.0);
  const double d = f.coulomb_mps2 * sgn + f.viscous_per_s * v_mps;  // d(x) of Section V.B
  return f.sign == FrictionSign::physical ? -d : d;
}

// Mechanical end stops on the absolute contraction x_s [m]. A state that would leave
// [min, max] is put on the stop with the velocity into the stop removed (a perfectly
// inelastic stop). Default min = 0: the muscle is not stretched beyond its rest length
// (with (44) and 49 N, P = 0 would otherwise settle at x_s ≈ −4.9 mm, outside the
// model's identified range). No upper stop by default: the valve range limits x_s to
// (2) at 6e5 Pa ≈ 0.074 m.
struct EndStopSettings {
  double min_contraction_m = 0.0;
  double max_contraction_m = std::numeric_limits<double>::infinity();
};

struct PlantSettings {
  PlantModel model = PlantModel::physical;
  core::PhysicalParams params{};          // (44); params.mass_kg is overwritten from the load below
  double load_weight_N = 49.0;            // M = load_weight_N / g
  std::optional<double> mass_override_kg; // e.g. 0.1 kg for the "no load" scenario (then M·g = 0.98 N)
  double nominal_pressure_Pa = 1.8e5;     // P0: defines x0 by (2) and u = P − P0
  FrictionSettings friction{};
  EndStopSettings end_stop{};
  int substeps_per_tick = 0;              // S; 0 = automatic (see auto_substeps)
  double initial_x_m = 0.0;               // x(0) = x_s(0) − x0
  double initial_velocity_mps = 0.0;
  double initial_pressure_Pa = std::numeric_limits<double>::quiet_NaN();  // NaN = P0
  core::DampingBranch initial_damping_branch = core::DampingBranch::inflation;
};

// Automatic S: the smallest S with dt/S · |λ_max| ≤ kAutoSubstepTarget, where λ_max is
// the fastest pole of (1) over 0…6e5 Pa and both damping branches (≈ −614 s⁻¹ for 49 N,
// ≈ −3.1e4 s⁻¹ for a 0.1 kg override). The target was chosen from the convergence
// measurement in test/unit/sim/test_plant_convergence.cpp.
inline constexpr double kAutoSubstepTarget = 0.15;
inline constexpr int kMaxSubsteps = 100000;

struct PlantState {
  double x_s_m = 0.0;        // absolute contraction [m]
  double v_mps = 0.0;        // ẋ_s = ẋ [m/s]
  double pressure_Pa = 0.0;  // pressure applied during the last tick [Pa]
  core::DampingBranch damping_branch = core::DampingBranch::inflation;
  bool at_end_stop = false;  // the last tick ended on an end stop
  std::uint64_t ticks = 0;   // ticks integrated so far
};

class Plant {
 public:
  // Throws std::invalid_argument with one line on bad settings.
  Plant(const PlantSettings& settings, double tick_s);

  // One tick of length tick_s under the constant pressure P [Pa] (zero-order hold).
  // The damping branch follows the sign of P − P_previous; an unchanged P keeps the
  // branch (remembered across ticks and trials). P must be finite (the valve ensures it).
  void step(double pressure_Pa) noexcept;
  // The same tick, each RK4 stage through acceleration() (the model's formula as written,
  // ≈ 4× slower): the reference step() is tested and benchmarked against.
  void step_reference(double pressure_Pa) noexcept;

  [[nodiscard]] const PlantState& state() const noexcept { return state_; }
  [[nodiscard]] double x_m() const noexcept { return state_.x_s_m - x0_m_; }  // x = x_s − x0
  [[nodiscard]] double x0_m() const noexcept { return x0_m_; }
  [[nodiscard]] double nominal_pressure_Pa() const noexcept { return P0_Pa_; }
  [[nodiscard]] const core::PhysicalParams& params() const noexcept { return params_; }
  // The plant's F, K, B of (44) (slope and offset) set to these multiples of those it was built
  // with (a drifting muscle, [plant.drift]); x0, the substep count and the reduced model keep
  // their construction values (x stays measured from the same origin). Physical model only.
  void scale_parameters(double force, double spring, double damping) noexcept;
  [[nodiscard]] int substeps_per_tick() const noexcept { return substeps_; }
  [[nodiscard]] double tick_s() const noexcept { return tick_s_; }
  // ẍ_s [m/s²] of the selected model (with friction) at a state, pressure and branch, written
  // as the model's formula; step() evaluates the same per-tick affine form (reassociated).
  [[nodiscard]] double acceleration(double x_s_m, double v_mps, double pressure_Pa,
                                    core::DampingBranch branch) const noexcept;
  [[nodiscard]] const FrictionSettings& friction() const noexcept { return friction_; }

 private:
  // ẍ_s = c0 + kx·x_s + kv·v − coulomb·sgn(v) for one tick's P and branch (friction included).
  struct TickCoefficients {
    double c0 = 0.0;       // [m/s²]
    double kx = 0.0;       // [1/s²]
    double kv = 0.0;       // [1/s]
    double coulomb = 0.0;  // [m/s²]
  };
  [[nodiscard]] TickCoefficients tick_coefficients(double pressure_Pa, core::DampingBranch branch) const noexcept;

  core::PhysicalParams params_;
  core::PhysicalParams built_params_;  // params_ as constructed (scale_parameters' base)
  core::ReducedModel reduced_inflation_{}, reduced_deflation_{};
  PlantModel model_;
  FrictionSettings friction_;
  EndStopSettings end_stop_;
  double P0_Pa_;
  double x0_m_;
  double tick_s_;
  int substeps_;
  PlantState state_{};
};

// Fastest pole magnitude |λ| [1/s] of (1) over [P_lo, P_hi] and both damping branches,
// viscous friction included (configure time).
[[nodiscard]] double fastest_pole_magnitude(const core::PhysicalParams& p, double P_lo_Pa, double P_hi_Pa,
                                            double viscous_per_s);
[[nodiscard]] int auto_substeps(const core::PhysicalParams& p, double tick_s, double viscous_per_s);

}  // namespace pmilc::sim
