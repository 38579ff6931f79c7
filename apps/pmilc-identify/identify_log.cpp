#include "identify_log.hpp"

#include <cmath>
#include <limits>

#include "pmilc/identify/fit_knowns.hpp"
#include "pmilc/replay/log_index.hpp"

namespace pmilc::identify_app {

IdentificationLog read_identification_log(const std::string& path) {
  const replay::LogIndex ix = replay::scan_log(path);
  if (!ix.config) throw replay::LogError(path + ": no CONFIG record (a log of pmilcd recorded from its start?)");
  IdentificationLog L;
  const config::Document doc = config::Document::parse(ix.config->text, ix.config->source_path + " (from the log)");
  L.scenario = config::read_scenario(doc);
  const std::size_t N = L.scenario.ticks_per_trial();
  if (ix.ticks.empty()) throw replay::LogError(path + ": no STATE messages");
  const std::int64_t first_trial = ix.ticks.begin()->first;
  const std::int64_t last_trial = ix.ticks.rbegin()->first;
  const auto ticks = static_cast<std::size_t>(last_trial - first_trial + 1) * N;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  L.x_m.assign(ticks, kNaN);
  L.command_Pa.assign(ticks, kNaN);
  L.valid.assign(ticks, 0);
  std::size_t end = 0;
  std::int64_t last_seq = -1;
  (void)replay::for_each_state(ix, [&](const pmilc_lcm::pmilc_state_t& m) {
    if (m.k < 0 || static_cast<std::size_t>(m.k) >= N || m.trial < first_trial) return true;
    const std::size_t t = static_cast<std::size_t>(m.trial - first_trial) * N + static_cast<std::size_t>(m.k);
    if (t >= ticks) return true;
    ++L.states;
    L.x_m[t] = m.x1_measured;
    L.command_Pa[t] = m.valve_pressure;
    const bool tripped = m.supervisor_state != pmilc_lcm::pmilc_state_t::SUPERVISOR_OK;
    const bool repeat = m.sample_sequence == last_seq;
    last_seq = m.sample_sequence;
    L.tripped_ticks += tripped ? 1 : 0;
    L.repeated_samples += repeat ? 1 : 0;
    // A repeated sample (the hw link's newest sample was the last tick's) is the position one tick late: within
    // noise at these speeds (≤ 0.09 mm at 0.09 m/s, mostly far less), kept — on the unix link at 1 kHz 12 % of the
    // ticks repeat, and dropping them emptied every 100 ms window of the fit.
    L.valid[t] = !tripped && std::isfinite(m.x1_measured) && std::isfinite(m.valve_pressure) ? 1 : 0;
    end = std::max(end, t + 1);
    return true;
  });
  // The run ends at its last STATE (the last trial is partial); a tick without one holds the command before it.
  L.x_m.resize(end);
  L.command_Pa.resize(end);
  L.valid.resize(end);
  // Ticks without a STATE (telemetry dropped it): a gap of ≤ kBridge ticks between two valid ones is bridged
  // linearly in x and in the command (the excitation is smooth at that scale but for its steps, rare); a longer
  // one stays invalid, its command held.
  constexpr std::size_t kBridge = 10;
  double hold = L.scenario.controller_model().P0_Pa;
  for (std::size_t t = 0; t < end; ++t) {
    if (!std::isnan(L.command_Pa[t])) {
      hold = L.command_Pa[t];
      continue;
    }
    std::size_t e = t;
    while (e < end && std::isnan(L.command_Pa[e])) ++e;
    L.missing_ticks += static_cast<std::int64_t>(e - t);
    const bool bridge = t > 0 && e < end && e - t <= kBridge && L.valid[t - 1] && L.valid[e];
    for (std::size_t j = t; j < e; ++j) {
      if (bridge) {
        const double w = static_cast<double>(j - t + 1) / static_cast<double>(e - t + 1);
        L.x_m[j] = (1 - w) * L.x_m[t - 1] + w * L.x_m[e];
        L.command_Pa[j] = (1 - w) * L.command_Pa[t - 1] + w * L.command_Pa[e];
        L.valid[j] = 1;
      } else {
        L.command_Pa[j] = hold;
      }
    }
    t = e - 1;
  }
  return L;
}

core::ModelFitData fit_data(const IdentificationLog& L) {
  core::ModelFitData d = identify::fit_knowns(L.scenario);
  d.x_m = L.x_m;
  d.command_Pa = L.command_Pa;
  d.valid = L.valid;
  d.initial_pressure_Pa = L.scenario.controller_model().P0_Pa;  // the experiment starts from P0
  return d;
}

core::ModelFitOptions fit_options(const IdentificationLog& L) {
  const config::ModelSection m = L.scenario.controller_model();
  core::ModelFitOptions o;
  o.switch_pressure_Pa = m.params.spring_threshold_Pa;
  o.force_zero_pressure_Pa = -m.params.force.offset / m.params.force.slope;
  return o;
}

}  // namespace pmilc::identify_app
