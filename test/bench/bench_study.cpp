// A 20-trial study per law (study::run_study, as pmilc-sim runs it) on the default
// scenario (T = 1 s, 1 kHz). Counter realtime_x = simulated time / wall time.
// Law construction is inside the study (NOILC's O(N³) set-up at N = 1000 included).
#include <benchmark/benchmark.h>

#include <string>

#include "bench_setup.hpp"
#include "pmilc/study/runner.hpp"

namespace {

using pmilc::core::ControllerKind;
constexpr int kTrials = 20;

void BM_Study20(benchmark::State& st, ControllerKind kind) {
  pmilc::config::Scenario s = pmilc::bench::load_config().scenario;
  s.controller.kind = kind;
  pmilc::study::StudyOptions o;
  o.iterations = kTrials;
  double first_max_z1 = 0.0, last_max_z1 = 0.0;
  bool non_finite = false;
  for (auto _ : st) {
    const pmilc::study::StudyResult r = pmilc::study::run_study(s, o);
    first_max_z1 = r.trials.front().max_abs_z1;
    last_max_z1 = r.trials.back().max_abs_z1;
    for (const auto& m : r.trials) non_finite = non_finite || m.non_finite;
    benchmark::DoNotOptimize(last_max_z1);
  }
  if (non_finite) st.SkipWithError("a NaN/inf reached the plant command or state");
  const double sim_s = kTrials * s.reference.T_s;
  st.counters["sim_time_s"] = sim_s;
  // Simulated seconds per wall second (kIsIterationInvariantRate: × iterations / elapsed).
  st.counters["realtime_x"] = benchmark::Counter(sim_s, benchmark::Counter::kIsIterationInvariantRate);
  // Tracking figures in mm so the console's 3 significant digits show them.
  st.counters["trial1_max_abs_z1_mm"] = 1e3 * first_max_z1;
  st.counters["trial20_max_abs_z1_mm"] = 1e3 * last_max_z1;
}

}  // namespace

int main(int argc, char** argv) {
  for (ControllerKind k : pmilc::bench::kAllLaws)
    benchmark::RegisterBenchmark(("study20/" + std::string(pmilc::core::to_string(k))).c_str(), BM_Study20, k)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
