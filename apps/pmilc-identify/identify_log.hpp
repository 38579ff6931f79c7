// pmilc-identify's input: the per-tick samples of a pmilcd --identify LCM log (lcm-logger), on one
// tick grid, with the config the daemon ran (its <prefix>CONFIG record) — what core::fit_model needs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/model_fit.hpp"

namespace pmilc::identify_app {

struct IdentificationLog {
  config::Scenario scenario;        // from the log's CONFIG record
  std::vector<double> x_m;          // x1_measured per tick (NaN: no STATE for that tick)
  std::vector<double> command_Pa;   // valve_pressure (after the supervisor) per tick
  std::vector<std::uint8_t> valid;  // 0: no STATE (beyond a short bridged gap) or the supervisor tripped
  std::int64_t states = 0;          // STATE messages read
  std::int64_t missing_ticks = 0;   // ticks of the grid without a STATE (telemetry drops; ≤ 10 in a row bridged)
  std::int64_t tripped_ticks = 0;
  std::int64_t repeated_samples = 0;  // the same sensor sample as the tick before (kept: one tick late)
  [[nodiscard]] double duration_s() const { return static_cast<double>(x_m.size()) * scenario.controller.dt_s; }
};

// Throws replay::LogError or config::ConfigError (one line) for a log it cannot use.
[[nodiscard]] IdentificationLog read_identification_log(const std::string& path);

// The fit's data and options for this log: dt, known load and friction and valve from the config's
// model ([model], or [plant] without it), the sensor delay, the prior's spring switch and F's zero-force
// pressure (model_fit.hpp: a one-load experiment cannot fix the common scale of F − Mg, K and B).
[[nodiscard]] core::ModelFitData fit_data(const IdentificationLog& log);
[[nodiscard]] core::ModelFitOptions fit_options(const IdentificationLog& log);

}  // namespace pmilc::identify_app
