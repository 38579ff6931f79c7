// The simulated plant: one tick of (1)/(44) with its RK4 substeps, one read()+write() on
// SimBackend (valve, sensor, plant), and one whole control tick per law on the sim
// (tick_rig.hpp: read → estimate → law → supervisor → write, boundary included).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "bench_setup.hpp"
#include "pmilc/sim/plant.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "tick_rig.hpp"

namespace {

using pmilc::core::ControllerKind;

// A 1 s-period, ±0.3 bar pressure sine around P0, so the damping branch alternates as in a trial.
double pressure_at(std::size_t k, double P0) {
  return P0 + 3e4 * std::sin(2.0 * 3.14159265358979323846 * static_cast<double>(k % 1000) / 1000.0);
}

// reference = true: Plant::step_reference (each RK4 stage through the model's formula), the
// before of step()'s per-tick coefficients, timed in the same run for the ratio.
void BM_PlantStep(benchmark::State& st, bool reference) {
  const pmilc::config::Scenario s = pmilc::bench::load_config().scenario;
  const pmilc::sim::SimSettings ss = pmilc::study::make_sim_settings(s);
  pmilc::sim::Plant plant(ss.plant, ss.tick_s);
  std::size_t k = 0;
  for (auto _ : st) {
    const double P = pressure_at(k++, s.plant.P0_Pa);
    if (reference) plant.step_reference(P);
    else plant.step(P);
    benchmark::DoNotOptimize(plant.state());
  }
  st.counters["substeps"] = plant.substeps_per_tick();
}

void BM_SimBackendReadWrite(benchmark::State& st) {
  const pmilc::config::Scenario s = pmilc::bench::load_config().scenario;
  pmilc::sim::SimBackend sim(pmilc::study::make_sim_settings(s));
  std::string err;
  if (!sim.configure(&err) || !sim.activate(&err)) {
    st.SkipWithError(err.c_str());
    return;
  }
  pmilc::hal::SensorSample smp;
  std::int64_t now = 0;
  std::size_t k = 0;
  for (auto _ : st) {
    now += 1'000'000;
    (void)sim.read(now, smp);
    (void)sim.write(now, pmilc::hal::ValveCommand{pressure_at(k++, s.plant.P0_Pa), true});
    benchmark::DoNotOptimize(smp);
  }
}

void BM_WholeTick(benchmark::State& st, ControllerKind kind) {
  pmilc::bench::TickRig& rig = pmilc::bench::cached<pmilc::bench::TickRig>(kind, [kind] {
    pmilc::daemon::DaemonConfig cfg = pmilc::bench::load_config();
    pmilc::bench::widen_supervisor(cfg);  // no law trips: every tick takes the law's full path
    pmilc::config::Scenario s = cfg.scenario;
    s.controller.kind = kind;
    return std::make_unique<pmilc::bench::TickRig>(s, cfg.supervisor);
  });
  for (auto _ : st) benchmark::DoNotOptimize(rig.tick());
  if (rig.tripped()) st.SkipWithError("supervisor tripped during the benchmark");
  st.counters["N"] = static_cast<double>(rig.trial_length());
}

}  // namespace

BENCHMARK_CAPTURE(BM_PlantStep, fast, false);
BENCHMARK_CAPTURE(BM_PlantStep, reference, true);
BENCHMARK(BM_SimBackendReadWrite);

int main(int argc, char** argv) {
  for (ControllerKind k : pmilc::bench::kAllLaws)
    benchmark::RegisterBenchmark(("whole_tick/" + std::string(pmilc::core::to_string(k))).c_str(), BM_WholeTick, k);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
