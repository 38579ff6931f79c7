#include "pmilc/identify/identification_law.hpp"

#include <algorithm>
#include <cmath>

namespace pmilc::identify {

core::ExcitationSettings excitation_settings(const config::Scenario& s) {
  const config::ModelSection m = s.controller_model();
  core::ExcitationSettings e;
  e.dt_s = s.controller.dt_s;
  e.P0_Pa = m.P0_Pa;
  e.P_min_Pa = std::max(s.valve.min_Pa, std::min(1.0e5, m.P0_Pa));
  e.P_max_Pa = s.valve.max_Pa;
  e.switch_prior_Pa = m.params.spring_threshold_Pa;
  e.x_guard_hi_m = 0.8 * s.constraints.ks1_m;
  e.x_guard_lo_m = -std::min(0.7 * std::abs(m.params.equilibrium_contraction(m.P0_Pa)), 0.8 * s.constraints.ks1_m);
  e.v_guard_mps = 0.5 * s.constraints.ks2_mps;
  e.max_total_s = s.identify.max_total_s;
  e.segment_s = s.identify.segment_s;
  e.low_ramps = s.identify.low_ramps;
  e.ramp_rate_Pa_per_s = s.identify.ramp_rate_Pa_per_s;
  e.low_ramp_rate_Pa_per_s = s.identify.low_ramp_rate_Pa_per_s;
  e.amplitude_Pa = s.identify.amplitude_Pa;
  return e;
}

std::int64_t identification_trials(const config::Scenario& s) {
  return static_cast<std::int64_t>(std::ceil(excitation_settings(s).max_total_s / s.reference.T_s)) + 1;
}

IdentificationLaw::IdentificationLaw(const core::ExcitationSettings& e, std::size_t N, core::ControllerKind reported)
    : ex_(e), P0_Pa_(e.P0_Pa), reported_(reported), memory_(N, 1) {}

void IdentificationLaw::step(const core::TickInput& in, core::TickOutput& out) noexcept {
  const double P = ex_.command(in.x.x1, in.x.x2);
  out.u = P - P0_Pa_;
  elapsed_s_.store(ex_.elapsed_s(), std::memory_order_relaxed);
  if (ex_.done()) done_.store(true, std::memory_order_release);
}

std::unique_ptr<IdentificationLaw> make_identification_law(const config::Scenario& s) {
  return std::make_unique<IdentificationLaw>(excitation_settings(s), s.ticks_per_trial(), s.controller.kind);
}

}  // namespace pmilc::identify
