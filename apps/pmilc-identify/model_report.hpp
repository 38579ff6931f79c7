// pmilc-identify's outputs from a fit: the parameter table (each with its 95 % interval), the
// held-back residual, and the [model] block the config takes (config/scenario.hpp ModelSection).
#pragma once

#include <cstdio>
#include <string>

#include "identify_log.hpp"
#include "pmilc/core/model_fit.hpp"

namespace pmilc::identify_app {

void print_fit(std::FILE* out, const IdentificationLog& log, const core::ModelFitResult& r);
// The [model] section (full precision, round-trips through the config reader).
[[nodiscard]] std::string model_toml(const std::string& log_path, const IdentificationLog& log, const core::ModelFitResult& r);

}  // namespace pmilc::identify_app
