// Issue 15's goals, end to end on the sim backend: random muscles in the goal box (F ×[0.90, 1.10],
// K ×[0.85, 1.15], B ×[0.70, 1.30] of (44), valve lag 5–20 ms, load 30–70 N), each run through
// pmilcd --identify's excitation (identify::excitation_settings of configs/rig-realistic.toml, its
// sensor: 0.01 mm steps, 0.02 mm noise, 1 tick late), fitted (core::fit_model, as pmilc-identify), then
// the product law on the identified [model] against the true muscle for 100 trials.
// ctest: three fixed muscles of the box, one seed (tolerances: the issue's — every function within 2 % over its excited
// span, lag within 0.5 ms, 0 violations in the experiment; then max|z1| ≤ 0.05 mm in trials 20–100, 0
// violations, 0 breaches from trial 2, where the reference is feasible for the identified model).
// PMILC_IDENTIFY_GOALS=M (muscles) and PMILC_IDENTIFY_SEEDS=S print the table of docs/results-identify.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "identify_run.hpp"
#include "pmilc/config/scenario.hpp"
#include "pmilc/identify/identification_law.hpp"
#include "pmilc/study/feasibility.hpp"
#include "pmilc/study/runner.hpp"
#include "pmilc/study/sim_settings.hpp"

namespace pc = pmilc::core;
namespace pt = pmilc::test;

namespace {

struct Outcome {
  double worst_fn_err = 0.0;  // max over F, K_low, K_high, B_infl, B_defl of the function's rel. error
  double fn_err[5] = {};
  double lag_err_ms = 0.0;
  double exp_s = 0.0, max_x1 = 0.0, max_x2 = 0.0;
  bool complete = false, feasible = false;
  double max_z1_20_100 = 0.0;
  long long violations = 0, breaches_from_2 = 0;
  std::string why;
};

pt::Muscle sample(std::mt19937_64& g) {
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); };
  return {U(0.90, 1.10), U(0.85, 1.15), U(0.70, 1.30), U(0.005, 0.020), U(30.0, 70.0)};
}

Outcome run(const pt::Muscle& m, std::uint64_t seed, int trials) {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  const pmilc::config::ModelSection prior = s.controller_model();  // (44), what the user starts from
  s.plant.params = pt::muscle_params(m);                          // the true muscle (the sim's plant)
  s.valve.lag_s = m.lag_s;
  s.sensor.seed = seed;
  // The experiment starts from the prior [model] with the experiment's known load.
  s.has_model = true;
  s.model = prior;
  s.model.params = pc::with_load_mass(prior.params, s.plant.params.mass_kg);
  const pmilc::sim::SimSettings ss = pmilc::study::make_sim_settings(s);
  const pc::ExcitationSettings es = pmilc::identify::excitation_settings(s);
  pc::Excitation ex(es);
  const pt::Recording r = pt::run_on_sim(
      ss, [&](std::size_t, double x1, double x2) { return ex.done() ? std::nan("") : ex.command(x1, x2); },
      static_cast<std::size_t>(95.0 / ss.tick_s));
  Outcome o;
  o.exp_s = static_cast<double>(r.x_m.size()) * ss.tick_s;
  o.max_x1 = r.max_abs_x1;
  o.max_x2 = r.max_abs_x2;
  pc::ModelFitData d = pt::fit_data(r, ss);
  d.mass_kg = s.model.params.mass_kg;
  pc::ModelFitOptions fo;
  fo.switch_pressure_Pa = prior.params.spring_threshold_Pa;
  fo.force_zero_pressure_Pa = -prior.params.force.offset / prior.params.force.slope;
  const pc::ModelFitResult f = pc::fit_model(d, fo);
  o.complete = f.complete();
  if (!o.complete) {
    char at[128];
    std::snprintf(at, sizeof at, " (search ended at lag %.2f ms, switch %.0f Pa, x0 %.2f mm)", 1e3 * f.lag_s.value,
                  f.switch_pressure_Pa.value, 1e3 * f.x0_m.value);
    o.why = f.error() + at;
    return o;
  }
  const pc::PhysicalParams tr = pt::muscle_params(m);
  const pc::AffineFit* fits[5] = {&f.force, &f.spring_low, &f.spring_high, &f.damping_inflation, &f.damping_deflation};
  const pc::AffineInPressure* truths[5] = {&tr.force, &tr.spring_low, &tr.spring_high, &tr.damping_inflation,
                                           &tr.damping_deflation};
  for (int i = 0; i < 5; ++i) {
    o.fn_err[i] = pt::affine_rel_error(*fits[i], *truths[i]);
    o.worst_fn_err = std::max(o.worst_fn_err, o.fn_err[i]);
  }
  o.lag_err_ms = 1e3 * (f.lag_s.value - m.lag_s);
  // The product law on the identified model ([model] as pmilc-identify writes it) against the true muscle.
  s.model.params = f.params;
  s.model.valve_lag_s = f.lag_s.value;
  const pmilc::study::FeasibilityReport fr = pmilc::study::assess(s);
  o.feasible = fr.trackable();
  if (!o.feasible) {
    o.why = pmilc::study::reach_line(s, fr);
    return o;
  }
  pmilc::study::StudyOptions so;
  so.iterations = trials;
  const auto res = pmilc::study::run_study(s, so);
  for (const auto& t : res.trials) {
    if (t.iteration >= 20) o.max_z1_20_100 = std::max(o.max_z1_20_100, t.max_abs_z1);
    o.violations += t.constraint_violations;
    if (t.iteration >= 2) o.breaches_from_2 += t.barrier_breaches;
  }
  return o;
}

void print_row(int i, std::uint64_t seed, const pt::Muscle& m, const Outcome& o) {
  std::printf("| %d | %llu | %.3f | %.3f | %.3f | %.1f | %.1f | %.1f | %.2f %.2f %.2f %.2f %.2f | %+.2f | %.3f / %.1f | %s | %s |\n",
              i, static_cast<unsigned long long>(seed), m.F, m.K, m.B, 1e3 * m.lag_s, m.load_N, o.exp_s,
              100 * o.fn_err[0], 100 * o.fn_err[1], 100 * o.fn_err[2], 100 * o.fn_err[3], 100 * o.fn_err[4], o.lag_err_ms,
              1e3 * o.max_x1, 1e3 * o.max_x2,
              !o.complete ? ("not identified: " + o.why).c_str()
              : !o.feasible ? "refused (infeasible)"
                            : (std::to_string(1e3 * o.max_z1_20_100).substr(0, 6) + " mm").c_str(),
              o.complete && o.feasible ? (std::to_string(o.violations) + " / " + std::to_string(o.breaches_from_2)).c_str() : "-");
  std::fflush(stdout);
}

}  // namespace

TEST(IdentifyGoals, ThreeMusclesOneSeed) {
  const pt::Muscle muscles[3] = {{1.0, 1.0, 1.0, 0.010, 49.0}, {1.08, 0.88, 1.25, 0.016, 62.0}, {0.95, 1.10, 0.80, 0.007, 55.0}};
  for (int i = 0; i < 3; ++i) {
    const pt::Muscle m = muscles[i];
    const Outcome o = run(m, 100 + i, 100);
    SCOPED_TRACE("muscle F " + std::to_string(m.F) + " K " + std::to_string(m.K) + " B " + std::to_string(m.B));
    print_row(i, 100 + i, m, o);
    ASSERT_TRUE(o.complete) << o.why;
    EXPECT_LE(o.exp_s, 90.0);
    EXPECT_LT(o.max_x1, 0.05);  // ks1, ks2 of rig-realistic
    EXPECT_LT(o.max_x2, 0.1);
    EXPECT_LT(o.worst_fn_err, 0.02);
    EXPECT_LT(std::abs(o.lag_err_ms), 0.5);
    if (!o.feasible) continue;  // refused before the first trial: the goal holds where the reference is feasible
    EXPECT_LE(o.max_z1_20_100, 0.05e-3);
    EXPECT_EQ(o.violations, 0);
    EXPECT_EQ(o.breaches_from_2, 0);
  }
}

TEST(IdentifyGoals, Table) {
  const char* M = std::getenv("PMILC_IDENTIFY_GOALS");
  if (!M) GTEST_SKIP() << "PMILC_IDENTIFY_GOALS=muscles [PMILC_IDENTIFY_SEEDS=3] [PMILC_IDENTIFY_DRAW=7] prints the results table";
  const int muscles = std::atoi(M), seeds = std::getenv("PMILC_IDENTIFY_SEEDS") ? std::atoi(std::getenv("PMILC_IDENTIFY_SEEDS")) : 3;
  std::printf("| # | seed | F× | K× | B× | lag ms | load N | exp s | err %% F Klo Khi Binf Bdef | lag err ms | max|x1| mm / |x2| mm/s | "
              "max|z1| tr 20-100 | viol / breaches tr>=2 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  // PMILC_IDENTIFY_DRAW: the muscles' random draw (default 7, the table of session 6).
  std::mt19937_64 g(std::getenv("PMILC_IDENTIFY_DRAW") ? std::strtoull(std::getenv("PMILC_IDENTIFY_DRAW"), nullptr, 10) : 7);
  for (int i = 0; i < muscles; ++i) {
    const pt::Muscle m = sample(g);
    for (int sd = 0; sd < seeds; ++sd) print_row(i, 1000 + 10 * i + sd, m, run(m, 1000 + 10 * i + sd, 100));
  }
}
