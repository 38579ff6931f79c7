// Per-trial table and the JSON of issue 3 (hand-written: no JSON dependency, %.17g round-trips).
#include <cmath>
#include <cstdio>
#include <ostream>

#include "pmilc/study/runner.hpp"

namespace pmilc::study {

namespace {

std::string num(double v) {
  if (!std::isfinite(v)) return "null";  // JSON has no NaN/inf
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string str(std::string_view v) {
  std::string o = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') { o += '\\'; o += c; }
    else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); o += b; }
    else o += c;
  }
  return o + "\"";
}

}  // namespace

void print_table(std::ostream& os, const std::vector<TrialMetrics>& trials) {
  char b[400];
  std::snprintf(b, sizeof b, "%5s %10s %10s %10s %10s %6s %6s %10s %10s %6s %10s %11s %11s\n", "trial", "max|z1|",
                "max|z1dot|", "max|x1|", "max|x2|", "viol", "breach", "max|u|", "max|u|app", "sat", "TV(u)", "E(T)",
                "dE");
  os << b;
  os << "      " << "[m]        [m/s]      [m]        [m/s]      ticks  ticks  [Pa]       [Pa]       share  [Pa]\n";
  for (const TrialMetrics& m : trials) {
    char e[32] = "-", d[32] = "-";
    if (m.has_cef) std::snprintf(e, sizeof e, "%.4e", m.E_T);
    if (m.has_dE) std::snprintf(d, sizeof d, "%+.3e", m.dE);
    std::snprintf(b, sizeof b, "%5d %10.3e %10.3e %10.3e %10.3e %6lld %6lld %10.4g %10.4g %6.3f %10.4g %11s %11s%s\n",
                  m.iteration, m.max_abs_z1, m.max_abs_z1dot, m.max_abs_x1, m.max_abs_x2,
                  static_cast<long long>(m.constraint_violations), static_cast<long long>(m.barrier_breaches),
                  m.max_abs_u, m.max_abs_u_applied, m.saturated_fraction, m.tv_u, e, d,
                  m.non_finite ? "  NON-FINITE" : "");
    os << b;
  }
}

std::string to_json(const config::Scenario& s, const std::vector<TrialMetrics>& trials, bool infeasible_run) {
  std::string j = "{\n";
  j += "  \"scenario\": {\"name\": " + str(s.name) + ", \"file\": " + str(s.source_file) +
       ", \"dt_s\": " + num(s.controller.dt_s) + ", \"T_s\": " + num(s.reference.T_s) +
       ", \"ticks_per_trial\": " + std::to_string(s.ticks_per_trial()) + ", \"ks1\": " + num(s.constraints.ks1_m) +
       ", \"ks2\": " + num(s.constraints.ks2_mps) + ", \"kb1\": " + num(s.controller.barrier.kb1_m) +
       ", \"kb2\": " + num(s.controller.barrier.kb2_mps) + ", \"seed\": " + std::to_string(s.sensor.seed) +
       ", \"infeasible_run\": " + (infeasible_run ? "true" : "false") + "},\n";
  j += "  \"controller\": " + str(core::to_string(s.controller.kind)) + ",\n";
  j += "  \"iterations\": [";
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const TrialMetrics& m = trials[i];
    j += i ? ",\n    " : "\n    ";
    j += "{\"iteration\": " + std::to_string(m.iteration) + ", \"max_abs_z1\": " + num(m.max_abs_z1) +
         ", \"max_abs_z1dot\": " + num(m.max_abs_z1dot) + ", \"max_abs_z2\": " + num(m.max_abs_z2) +
         ", \"max_abs_x1\": " + num(m.max_abs_x1) + ", \"max_abs_x2\": " + num(m.max_abs_x2) +
         ", \"constraint_violations\": " + std::to_string(m.constraint_violations) +
         ", \"barrier_breaches\": " + std::to_string(m.barrier_breaches) + ", \"max_abs_u\": " + num(m.max_abs_u) +
         ", \"max_abs_u_applied\": " + num(m.max_abs_u_applied) + ", \"saturated_fraction\": " +
         num(m.saturated_fraction) + ", \"tv_u\": " + num(m.tv_u) + ", \"rms_z1\": " + num(m.rms_z1) +
         ", \"E_T\": " + (m.has_cef ? num(m.E_T) : "null") + ", \"dE\": " + (m.has_dE ? num(m.dE) : "null") +
         ", \"non_finite\": " + (m.non_finite ? "true" : "false") + "}";
  }
  j += "\n  ]\n}\n";
  return j;
}

}  // namespace pmilc::study
