// pmilc-sweep: issue 14's robustness box. Runs one law with one set of controller settings on
// every plant of a box of plant/model mismatches (corners, single-factor edges, seeded random
// interior points) for each scenario (load) and noise seed, over all cores, and prints one row
// per plant plus the box's worst case. Exit codes: 0 ok; 2 bad command line or config (one line);
// 5 --require-goals and a goal missed; 1 other failure.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_parse.hpp"
#include "pmilc/config/scenario.hpp"
#include "sweep.hpp"

namespace {

using pmilc::config::ConfigError;
namespace sw = pmilc::sweep;

[[noreturn]] void bad(const std::string& opt, const std::string& value, const std::string& want) {
  throw ConfigError("config error: (command line): " + opt + " = " + value + ": " + want);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, sep))
    if (!tok.empty()) out.push_back(tok);
  return out;
}

double number(const std::string& opt, const std::string& text) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) bad(opt, text, "a number");
  return v;
}

// --box F=0.95:1.05,K=0.9:1.1,B=0.8:1.2,lag=0.007:0.015,noise=2e-5:5e-5 (any subset).
sw::Box parse_box(const std::string& spec) {
  sw::Box b;
  const std::map<std::string, std::pair<double*, double*>> axes{{"F", {&b.force_lo, &b.force_hi}},
                                                                {"K", {&b.spring_lo, &b.spring_hi}},
                                                                {"B", {&b.damping_lo, &b.damping_hi}},
                                                                {"lag", {&b.lag_lo_s, &b.lag_hi_s}},
                                                                {"noise", {&b.noise_lo_m, &b.noise_hi_m}}};
  const std::string want = "comma-separated AXIS=LO:HI with AXIS in F, K, B (scale factors), lag [s], noise [m]; LO <= HI";
  for (const std::string& item : split(spec, ',')) {
    const auto eq = item.find('='), colon = item.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq) bad("--box", spec, want);
    const auto it = axes.find(item.substr(0, eq));
    if (it == axes.end()) bad("--box", spec, want);
    const double lo = number("--box", item.substr(eq + 1, colon - eq - 1)), hi = number("--box", item.substr(colon + 1));
    if (!(lo <= hi) || lo < 0.0) bad("--box", spec, want);
    *it->second.first = lo;
    *it->second.second = hi;
  }
  return b;
}

// --set KEY=VALUE for a [controller.sampled] key, or theta.KEY for [controller.theta] (the same law
// settings for every plant).
void apply_set(pmilc::config::ControllerSection& c, const std::string& kv) {
  pmilc::config::SampledRcilcGains& g = c.sampled;
  pmilc::config::ThetaSection& th = c.theta;
  const std::map<std::string, std::function<void(double)>> keys{
      {"theta.enabled", [&](double v) { th.enabled = v != 0.0; }},
      {"theta.max_step_scale", [&](double v) { th.max_step_scale = v; }},
      {"theta.max_step_lag_s", [&](double v) { th.max_step_lag_s = v; }},
      {"theta.apply_delay_trials", [&](double v) { th.apply_delay_trials = static_cast<int>(v); }},
      {"kappa2", [&](double v) { g.kappa2 = v; }},
      {"position_ratio", [&](double v) { g.position_ratio = v; }},
      {"beta", [&](double v) { g.beta = v; }},
      {"gain_margin", [&](double v) { g.gain_margin = v; }},
      {"learning_gain", [&](double v) { g.learning_gain = v; }},
      {"q_sigma_s", [&](double v) { g.q_sigma_s = v; }},
      {"lead_ticks", [&](double v) { g.lead_ticks = static_cast<int>(v); }},
      {"warm_start", [&](double v) { g.warm_start = v != 0.0; }},
      {"model_valve_lag_s", [&](double v) { g.model_valve_lag_s = v; }},
      {"learning_gain_window_s", [&](double v) { g.learning_gain_window_s = v; }},
      {"switch_guard_s", [&](double v) { g.switch_guard_s = v; }},
      {"switch_guard_after_s", [&](double v) { g.switch_guard_after_s = v; }},
      {"switch_side_margin_Pa", [&](double v) { g.switch_side_margin_Pa = v; }},
      {"switch_command_hold_s", [&](double v) { g.switch_command_hold_s = v; }},
      {"q_grid_ticks", [&](double v) { g.q_grid_ticks = static_cast<int>(v); }},
  };
  const auto eq = kv.find('=');
  std::string names;
  for (const auto& [k, f] : keys) names += (names.empty() ? "" : ", ") + k;
  if (eq == std::string::npos || !keys.count(kv.substr(0, eq))) bad("--set", kv, "KEY=VALUE with KEY one of " + names);
  keys.at(kv.substr(0, eq))(number("--set", kv.substr(eq + 1)));
}

void print_rows(const std::vector<sw::SweepRow>& rows) {
  std::printf("%-22s %-7s %-28s %5s %6s %7s %7s %7s %7s %8s %5s %s\n", "scenario", "kind", "plant", "viol", "br>=2",
              "z1 t1", "t5", "t10", "t20", "max20+", "TV", "goals");
  for (const sw::SweepRow& r : rows) {
    const std::vector<std::string> miss = sw::goal_misses(r);
    std::string m;
    for (const std::string& s : miss) m += (m.empty() ? "" : "; ") + s;
    std::printf("%-22s %-7s %-28s %5lld %6lld %7.3f %7.3f %7.3f %7.3f %8.3f %5.2f %s\n", r.run.scenario.c_str(),
                std::string(sw::to_string(r.run.plant.kind)).c_str(),
                (r.run.plant.label + "/s" + std::to_string(r.run.noise_seed)).c_str(),
                static_cast<long long>(r.violations), static_cast<long long>(r.breaches_from_2), r.z1_at(1) * 1e3,
                r.z1_at(5) * 1e3, r.z1_at(10) * 1e3, r.z1_at(20) * 1e3, r.worst_from_20_m * 1e3, r.tv_ratio,
                m.empty() ? "ok" : m.c_str());
  }
}

// The box's worst case: the largest of each figure over all rows, and the row it came from.
void print_worst(const std::vector<sw::SweepRow>& rows) {
  auto worst = [&](const char* what, const std::function<double(const sw::SweepRow&)>& f, double scale, const char* unit) {
    const sw::SweepRow* w = nullptr;
    for (const sw::SweepRow& r : rows)
      if (r.error.empty() && (!w || f(r) > f(*w))) w = &r;
    if (w)
      std::printf("  worst %-24s %10.4g %-4s (%s %s/s%llu)\n", what, f(*w) * scale, unit, w->run.scenario.c_str(),
                  w->run.plant.label.c_str(), static_cast<unsigned long long>(w->run.noise_seed));
  };
  std::printf("box worst case over %zu plants:\n", rows.size());
  worst("violations", [](const sw::SweepRow& r) { return static_cast<double>(r.violations); }, 1.0, "");
  worst("breaches from trial 2", [](const sw::SweepRow& r) { return static_cast<double>(r.breaches_from_2); }, 1.0, "");
  worst("max|z1| trial 1", [](const sw::SweepRow& r) { return r.z1_at(1); }, 1e3, "mm");
  worst("max|z1| trial 10", [](const sw::SweepRow& r) { return r.z1_at(10); }, 1e3, "mm");
  worst("max|z1| trials 20+", [](const sw::SweepRow& r) { return r.worst_from_20_m; }, 1e3, "mm");
  worst("TV ratio", [](const sw::SweepRow& r) { return r.tv_ratio; }, 1.0, "");
  std::size_t missed = 0, errors = 0;
  for (const sw::SweepRow& r : rows) {
    missed += !sw::goal_misses(r).empty();
    errors += !r.error.empty();
  }
  std::printf("  plants missing a goal: %zu of %zu (errors: %zu)\n", missed, rows.size(), errors);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilc-sweep: run one law (one set of settings) on a box of plant/model mismatches for each\n"
               "scenario (load) and noise seed, in parallel; one row per plant, measured on the true plant state."};
  std::vector<std::string> configs, sets;
  std::string box_spec, points = "nominal,edges,corners", seeds_s = "1", only_s, controller = "rcilc", json_path, csv_path;
  int trials = 100, n_random = 0, threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::uint64_t box_seed = 1;
  bool require_goals = false, quiet = false;
  app.add_option("--config", configs, "scenario TOML (one per load; repeat the option)")->required();
  app.add_option("--box", box_spec, "the box: AXIS=LO:HI,... (F, K, B scale factors; lag [s]; noise [m]); "
                                    "default F=0.95:1.05,K=0.9:1.1,B=0.8:1.2,lag=0.007:0.015,noise=2e-5:5e-5");
  app.add_option("--points", points, "which points: nominal,edges,corners,random (default nominal,edges,corners)");
  app.add_option("--random", n_random, "number of random interior points (implies 'random')")->check(CLI::Range(0, 1000000));
  app.add_option("--box-seed", box_seed, "seed of the random interior points (default 1)");
  app.add_option("--seeds", seeds_s, "sensor noise seeds, comma-separated (default 1)");
  app.add_option("--only", only_s, "run only the plants with these labels, comma-separated (e.g. K+,lag-)");
  app.add_option("--trials", trials, "trials per plant (default 100)")->check(CLI::Range(1, 100000));
  app.add_option("--threads", threads, "worker threads (default: the cores)")->check(CLI::Range(1, 256));
  app.add_option("--controller", controller, "law (default rcilc)")
      ->check(CLI::IsMember({"rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"}));
  app.add_option("--set", sets, "[controller.sampled] KEY=VALUE or theta.KEY=VALUE ([controller.theta]) for every plant (repeatable)");
  app.add_option("--json", json_path, "write every row (and max|z1| of every trial) as JSON");
  app.add_option("--csv", csv_path, "write one CSV row per plant");
  app.add_flag("--require-goals", require_goals, "exit 5 if any plant misses one of issue 14's goals");
  app.add_flag("--quiet", quiet, "print only the worst case");
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilc-sweep")) return *rc;

  try {
    const sw::Box box = box_spec.empty() ? sw::Box{} : parse_box(box_spec);
    sw::PointSet which;
    which.nominal = which.edges = which.corners = false;
    for (const std::string& p : split(points, ',')) {
      if (p == "nominal") which.nominal = true;
      else if (p == "edges") which.edges = true;
      else if (p == "corners") which.corners = true;
      else if (p == "random") which.n_random = std::max(which.n_random, 1);
      else bad("--points", points, "comma-separated nominal, edges, corners, random");
    }
    if (n_random > 0) which.n_random = n_random;
    which.seed = box_seed;
    std::vector<std::uint64_t> seeds;
    for (const std::string& t : split(seeds_s, ',')) {
      const double v = number("--seeds", t);
      if (v < 0 || v != std::floor(v)) bad("--seeds", seeds_s, "comma-separated integers >= 0");
      seeds.push_back(static_cast<std::uint64_t>(v));
    }
    if (seeds.empty()) bad("--seeds", seeds_s, "at least one seed");
    const std::vector<std::string> only = split(only_s, ',');

    sw::SweepOptions o;
    o.trials = trials;
    o.threads = threads;
    o.kind = pmilc::config::parse_controller_kind(controller);
    std::vector<pmilc::config::Scenario> scen;
    std::vector<sw::SweepRun> runs;
    for (const std::string& path : configs) {
      pmilc::config::Scenario s = pmilc::config::load_scenario(path);
      for (const std::string& kv : sets) apply_set(s.controller, kv);
      for (const auto& e : scen)
        if (e.name == s.name) bad("--config", path, "scenarios with distinct names (" + s.name + " twice)");
      const double model_lag = s.controller.sampled.model_valve_lag_s >= 0.0 ? s.controller.sampled.model_valve_lag_s : s.valve.lag_s;
      for (const sw::PlantPoint& p : sw::box_points(box, which, model_lag, s.sensor.noise_std_m)) {
        if (!only.empty() && std::find(only.begin(), only.end(), p.label) == only.end()) continue;
        for (const std::uint64_t seed : seeds) runs.push_back({s.name, p, seed});
      }
      scen.push_back(std::move(s));
    }
    if (runs.empty()) bad("--only", only_s, "labels of the chosen points (nominal, K+, F-K+B-lag+noise-, r1, ...)");
    std::printf("pmilc-sweep: %zu plants x %d trials, %s, %d threads\n", runs.size(), trials, controller.c_str(), threads);
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<sw::SweepRow> rows = sw::run_sweep(scen, runs, o);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!quiet) print_rows(rows);
    print_worst(rows);
    double cpu = 0.0;
    for (const sw::SweepRow& r : rows) cpu += r.wall_s;
    std::printf("wall time %.2f s for %zu plants x %d trials (%.3f s per plant per thread, %d threads)\n", wall,
                rows.size(), trials, rows.empty() ? 0.0 : cpu / static_cast<double>(rows.size()), threads);
    if (!json_path.empty()) {
      std::ofstream f(json_path, std::ios::binary);
      if (!f) bad("--json", json_path, "a writable file");
      f << sw::to_json(rows, o, wall);
    }
    if (!csv_path.empty()) {
      std::ofstream f(csv_path, std::ios::binary);
      if (!f) bad("--csv", csv_path, "a writable file");
      f << sw::to_csv(rows);
    }
    if (require_goals)
      for (const sw::SweepRow& r : rows)
        if (!sw::goal_misses(r).empty()) return 5;
    return 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-sweep: %s\n", e.what());
    return 1;
  }
}
