#include "model_report.hpp"

#include <cmath>

namespace pmilc::identify_app {

namespace {

void row(std::FILE* out, const char* name, const core::FitParameter& p, double scale, const char* unit) {
  const double rel = std::abs(p.value) > 0.0 ? 100.0 * p.stderr_ / std::abs(p.value) : NAN;
  std::fprintf(out, "  %-28s %14.6g %-9s 95 %% [%.6g, %.6g]  (1σ %.2g %%)\n", name, scale * p.value, unit, scale * p.lo,
               scale * p.hi, rel);
}

void affine(std::FILE* out, const char* name, const core::AffineFit& f, const char* slope_unit, const char* off_unit) {
  std::fprintf(out, " %s  (excited %.3g–%.3g bar, %zu windows, 1σ of the function ≤ %.2g %%)\n", name, 1e-5 * f.P_lo_Pa,
               1e-5 * f.P_hi_Pa, f.windows, 100.0 * f.rel_stderr);
  row(out, "slope", f.slope, 1.0, slope_unit);
  row(out, "offset", f.offset, 1.0, off_unit);
}

std::string pair(const core::AffineInPressure& a) {
  char b[96];
  std::snprintf(b, sizeof b, "[%.17g, %.17g]", a.slope, a.offset);
  return b;
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

void print_fit(std::FILE* out, const IdentificationLog& log, const core::ModelFitResult& r) {
  affine(out, "F(P) = F1·P + F0", r.force, "N/Pa", "N");
  affine(out, "K(P), low branch", r.spring_low, "N/(m·Pa)", "N/m");
  affine(out, "K(P), high branch", r.spring_high, "N/(m·Pa)", "N/m");
  affine(out, "B(P), inflation", r.damping_inflation, "N·s/(m·Pa)", "N·s/m");
  affine(out, "B(P), deflation", r.damping_deflation, "N·s/(m·Pa)", "N·s/m");
  std::fprintf(out, " switch, lag, rest position\n");
  row(out, "spring switch pressure", r.switch_pressure_Pa, 1.0, "Pa");
  row(out, "valve lag τ̂", r.lag_s, 1e3, "ms");
  row(out, "x0 (rest under P0)", r.x0_m, 1e3, "mm");
  std::fprintf(out, " known: load %.4g kg, friction m = %.3g m/s², n = %.3g 1/s, sensor delay %d ticks, P0 = %.4g Pa\n",
               log.scenario.controller_model().params.mass_kg, log.scenario.controller_model().friction_m_mps2,
               log.scenario.controller_model().friction_n_per_s, log.scenario.sensor.delay_ticks,
               log.scenario.controller_model().P0_Pa);
  std::fprintf(out,
               " residual: equation error %.3g N·s RMS on %zu fit windows, %.3g N·s on %zu held-back windows; held-back "
               "output error (model open loop) %.4f mm RMS, %.4f mm max\n",
               r.residual.fit_rms_Ns, r.residual.fit_windows, r.residual.heldback_rms_Ns, r.residual.heldback_windows,
               1e3 * r.residual.heldback_rms_m, 1e3 * r.residual.heldback_max_m);
}

std::string model_toml(const std::string& log_path, const IdentificationLog& log, const core::ModelFitResult& r) {
  const core::PhysicalParams& p = r.params;
  const config::ModelSection known = log.scenario.controller_model();
  char head[512];
  std::snprintf(head, sizeof head,
                "# identified by pmilc-identify from %s (%.1f s); held-back output error %.4f mm RMS.\n"
                "# Replace the [model] section of the rig's config with this one (docs/hardware.md, first rig).\n",
                log_path.c_str(), log.duration_s(), 1e3 * r.residual.heldback_rms_m);
  std::string t = head;
  t += "[model]\n";
  t += "force = " + pair(p.force) + "  # F(P) = F1·P + F0 [N/Pa, N]\n";
  t += "spring_low = " + pair(p.spring_low) + "  # K(P), P ≤ spring_switch_Pa [N/(m·Pa), N/m]\n";
  t += "spring_high = " + pair(p.spring_high) + "  # K(P), P > spring_switch_Pa\n";
  t += "spring_switch_Pa = " + num(p.spring_threshold_Pa) + "\n";
  t += "damping_inflation = " + pair(p.damping_inflation) + "  # B(P) while P rises [N·s/(m·Pa), N·s/m]\n";
  t += "damping_deflation = " + pair(p.damping_deflation) + "  # B(P) while P falls\n";
  t += "valve_lag_s = " + num(r.lag_s.value) + "  # τ̂ [s]\n";
  t += "load_mass_kg = " + num(p.mass_kg) + "  # the known load of the experiment [kg]\n";
  t += "P0_Pa = " + num(known.P0_Pa) + "  # operating point (2) [Pa]\n";
  t += "[model.friction]  # known, not fitted (physical sign)\n";
  t += "m = " + num(known.friction_m_mps2) + "\n";
  t += "n = " + num(known.friction_n_per_s) + "\n";
  return t;
}

}  // namespace pmilc::identify_app
