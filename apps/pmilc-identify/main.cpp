// pmilc-identify LOG: fits model (1) to a pmilcd --identify LCM log (core::fit_model), prints each
// parameter with its 95 % interval and the held-back residual, writes the [model] block and a figure.
// Exit: 0 identified; 2 bad command line, unusable log, or a log that does not identify every parameter
// (one line naming what is missing, e.g. "the deflation branch was never excited").
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "cli_parse.hpp"
#include "fit_plot.hpp"
#include "identify_log.hpp"
#include "model_report.hpp"
#include "pmilc/replay/log_index.hpp"

int main(int argc, char** argv) {
  CLI::App app{"pmilc-identify: fits the muscle model (1) — F, K per spring branch and the switch, B per\n"
               "damping branch, the valve lag — to the LCM log of `pmilcd --identify` and writes its [model]."};
  std::string log_path, toml_path, plot_path;
  app.add_option("LOG", log_path, "the lcm-logger file of a pmilcd --identify run")->required();
  app.add_option("--toml", toml_path, "write the [model] block to this file (default: print it)");
  app.add_option("--plot", plot_path, "write the figure (measured vs model: static map, dynamics) to this .svg");
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilc-identify")) return *rc;
  using namespace pmilc::identify_app;
  IdentificationLog log;
  try {
    log = read_identification_log(log_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-identify: %s\n", e.what());
    return 2;
  }
  std::printf("pmilc-identify: %s: %zu ticks (%.1f s at %.3g ms), %lld ticks without STATE, %lld repeated samples, "
              "%lld tripped ticks\n",
              log_path.c_str(), log.x_m.size(), log.duration_s(), 1e3 * log.scenario.controller.dt_s,
              static_cast<long long>(log.missing_ticks), static_cast<long long>(log.repeated_samples),
              static_cast<long long>(log.tripped_ticks));
  const auto t0 = std::chrono::steady_clock::now();
  const pmilc::core::ModelFitResult r = pmilc::core::fit_model(fit_data(log), fit_options(log));
  const double fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!r.complete()) {
    std::fprintf(stderr, "pmilc-identify: %s: not identified: %s (the search ended at τ̂ = %.2f ms, switch %.0f Pa, x0 = %.2f mm)\n",
                 log_path.c_str(), r.error().c_str(), 1e3 * r.lag_s.value, r.switch_pressure_Pa.value, 1e3 * r.x0_m.value);
    return 2;
  }
  print_fit(stdout, log, r);
  std::printf(" fit time %.2f s (wall)\n", fit_s);
  const std::string toml = model_toml(log_path, log, r);
  if (toml_path.empty()) {
    std::printf("\n%s", toml.c_str());
  } else {
    std::ofstream f(toml_path);
    f << toml;
    if (!f) {
      std::fprintf(stderr, "pmilc-identify: --toml %s: cannot write\n", toml_path.c_str());
      return 2;
    }
    std::printf(" [model] written to %s\n", toml_path.c_str());
  }
  if (!plot_path.empty()) {
    if (const std::string why = write_fit_figure(plot_path, log, r); !why.empty()) {
      std::fprintf(stderr, "pmilc-identify: --plot %s: %s\n", plot_path.c_str(), why.c_str());
      return 2;
    }
    std::printf(" figure written to %s\n", plot_path.c_str());
  }
  return 0;
}
