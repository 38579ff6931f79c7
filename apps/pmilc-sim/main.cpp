// pmilc-sim: run a scenario's trials on the simulated PM and report per-trial metrics.
// Exit codes: 0 ok; 2 bad command line or config (one line on stderr); 3 infeasible
// scenario without --allow-infeasible; 4 plotting failed; 1 other failure.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>

#include "cli_parse.hpp"
#include "pmilc/config/scenario.hpp"
#include "pmilc/study/feasibility.hpp"
#include "pmilc/study/runner.hpp"

namespace {

std::set<int> parse_trials(const std::string& s) {
  std::set<int> out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(tok, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != tok.size() || v < 1)
      throw pmilc::config::ConfigError("config error: (command line): --csv-trials = " + s +
                                       ": comma-separated trial numbers >= 1, e.g. 1,5,20");
    out.insert(v);
  }
  return out;
}

// %g, not std::to_string's fixed 6 decimals (which prints 1e-7 as "0.000000").
std::string format_g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// CLI::Range for doubles, with a message that shows small bounds readably.
CLI::Validator range_g(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v)) return "Value " + text + " is not a number";
        if (!(v >= lo && v <= hi)) return "Value " + text + " not in range " + format_g(lo) + " to " + format_g(hi);
        return {};
      },
      "FLOAT in [" + format_g(lo) + " - " + format_g(hi) + "]");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilc-sim: run a scenario's trials back to back on the simulated pneumatic muscle and print one row\n"
               "of metrics per trial (on the true plant state). A feasibility report is printed first."};
  std::string config_path, controller, json_path, csv_dir, csv_trials = "1", plot_dir;
  int iterations = 20;
  double dt_override = 0.0;
  bool allow_infeasible = false, quiet = false;
  app.add_option("--config", config_path, "scenario TOML file (configs/*.toml)")->required();
  app.add_option("--controller", controller, "override controller.kind")
      ->check(CLI::IsMember({"rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"}));
  app.add_option("--iterations", iterations, "number of trials (default 20)")->check(CLI::Range(1, 100000));
  app.add_option("--dt", dt_override, "override controller.dt_s, the controller tick [s] (e.g. 2e-5)")
      ->check(range_g(1e-7, 1.0));
  app.add_option("--json", json_path, "write the per-trial metrics as JSON to FILE");
  app.add_option("--csv", csv_dir, "write per-tick signals of chosen trials to DIR");
  app.add_option("--csv-trials", csv_trials, "trials for --csv, e.g. 1,5,20 (default 1)");
  app.add_option("--plot", plot_dir, "after the run, plot with $PMILC_PYTHON -m pmilc_tools.plot_study into DIR");
  app.add_flag("--allow-infeasible", allow_infeasible, "run even if the feasibility report says INFEASIBLE");
  app.add_flag("--quiet", quiet, "no progress and no table (JSON/CSV still written)");
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilc-sim")) return *rc;

  try {
    const std::set<int> trials = parse_trials(csv_trials);
    if (!plot_dir.empty() && csv_dir.empty()) csv_dir = plot_dir;
    if (!plot_dir.empty() && json_path.empty()) json_path = plot_dir + "/study.json";

    pmilc::config::Scenario s = pmilc::config::load_scenario(config_path);
    for (const std::string& n : s.notices) std::fprintf(stderr, "%s\n", n.c_str());
    if (dt_override > 0.0) {
      s.controller.dt_s = dt_override;
      try {
        (void)s.ticks_per_trial();
        (void)s.sampled_reference();
      } catch (const std::invalid_argument&) {
        throw pmilc::config::ConfigError("config error: (command line): --dt = " + format_g(dt_override) +
                                         ": a tick period that divides reference.T_s = " +
                                         format_g(s.reference.T_s) + " s exactly (N·dt = T)");
      }
    }
    if (!controller.empty()) s.controller.kind = pmilc::config::parse_controller_kind(controller);

    const pmilc::study::FeasibilityReport fr = pmilc::study::assess(s);
    pmilc::study::print(std::cout, s, fr);
    if (!fr.feasible()) {
      if (!allow_infeasible) {
        std::fprintf(stderr, "pmilc-sim: %s is INFEASIBLE (see the report above); run with --allow-infeasible to run it anyway\n",
                     config_path.c_str());
        return 3;
      }
      std::cout << "  running an INFEASIBLE scenario (--allow-infeasible): no controller can meet the reference\n";
    }
    // Once the run is accepted (a refusal stays one line); --quiet: errors only.
    if (!quiet && !s.model_notice.empty()) std::fprintf(stderr, "%s\n", s.model_notice.c_str());
    std::cout << "controller " << pmilc::core::to_string(s.controller.kind) << ", dt = " << s.controller.dt_s
              << " s, N = " << s.ticks_per_trial() << " ticks per trial, " << iterations << " trials\n";

    pmilc::study::StudyOptions o;
    o.iterations = iterations;
    o.csv_dir = csv_dir;
    o.csv_trials = trials;
    o.progress = quiet ? nullptr : &std::cerr;
    const pmilc::study::StudyResult r = pmilc::study::run_study(s, o);
    if (!quiet) pmilc::study::print_table(std::cout, r.trials);
    std::printf("wall time %.3f s for %d trials (%zu ticks each)%s\n", r.wall_time_s, iterations, r.ticks_per_trial,
                fr.feasible() ? "" : " [INFEASIBLE scenario]");
    if (!json_path.empty()) {
      std::ofstream out(json_path, std::ios::binary);
      if (!out) throw pmilc::config::ConfigError("config error: (command line): --json = " + json_path + ": a writable file");
      out << pmilc::study::to_json(s, r.trials, !fr.feasible());
    }
    if (!plot_dir.empty()) {
      const char* py = std::getenv("PMILC_PYTHON");
      const std::string python = py && *py ? py : PMILC_PYTHON_DEFAULT;
      const std::string probe = "'" + python + "' -c 'import pmilc_tools.plot_study' >/dev/null 2>&1";
      if (std::system(probe.c_str()) != 0) {
        std::fprintf(stderr, "pmilc-sim: --plot needs the python module pmilc_tools.plot_study (%s cannot import it)\n",
                     python.c_str());
        return 4;
      }
      std::string cmd = "'" + python + "' -m pmilc_tools.plot_study --json '" + json_path + "' --out '" + plot_dir + "'";
      for (const std::string& f : r.csv_files) cmd += " --csv '" + f + "'";
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "pmilc-sim: plotting failed: %s\n", cmd.c_str());
        return 4;
      }
    }
    return 0;
  } catch (const pmilc::config::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-sim: %s\n", e.what());
    return 1;
  }
}
