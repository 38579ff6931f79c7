// pmilc-identify's figure (SVG, no plotting library): measured against the identified model —
// the static map x(P) (equilibrium (2) of the model over the measured points) and the dynamics (the
// model simulated open loop along the logged valve commands, over the whole run and a 4 s zoom).
#pragma once

#include <string>

#include "identify_log.hpp"
#include "pmilc/core/model_fit.hpp"

namespace pmilc::identify_app {

// Writes the figure; returns "" or why it could not be written.
[[nodiscard]] std::string write_fit_figure(const std::string& path, const IdentificationLog& log,
                                           const core::ModelFitResult& r);

}  // namespace pmilc::identify_app
