// One control step of each law at N = 2000 (through the Controller interface, as the loop
// calls it), the trial-boundary call end_trial(), the velocity estimators and the supervisor.
// Construction happens once, outside the timed loop. NOILC and inverse ILC are also timed in
// their former forms (lifted_reference.hpp: dense O(N) NOILC row, O(k) convolution row) and
// NOILC's set-up old and new (law_setup/…), side by side in the same run (issue 8).
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "bench_setup.hpp"
#include "pmilc/core/discretize.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/gain_limit.hpp"
#include "pmilc/core/learning_limit.hpp"
#include "pmilc/core/lifted_reference.hpp"
#include "pmilc/core/q_filter_rows.hpp"
#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/supervisor/supervisor.hpp"

namespace {

using pmilc::core::ControllerKind;
constexpr std::size_t kN = 2000;  // ticks per trial for the law benchmarks (issue 8)

// One tick of the law at phase k; the boundary (k wraps) is included: end_trial() is O(1).
struct LawUnderTest {
  std::unique_ptr<pmilc::core::Controller> law;
  std::vector<pmilc::core::TickInput> in;
};

struct FormerLaw : LawUnderTest {};  // the former implementation (lifted_reference.hpp): its own cache

std::unique_ptr<pmilc::core::Controller> former_law(const pmilc::config::Scenario& s);

template <typename T>
T& law_of(ControllerKind kind) {
  return pmilc::bench::cached<T>(kind, [kind] {
    const pmilc::config::Scenario s = pmilc::bench::scenario(kind, kN);
    auto l = std::make_unique<T>();
    l->law = std::is_same_v<T, FormerLaw> ? former_law(s) : pmilc::laws::make_controller(s);
    l->in = pmilc::bench::near_reference_inputs(s);
    // Two warm trials so every law is past its cold-start branch (has a previous trial).
    pmilc::core::TickOutput out;
    for (int t = 0; t < 2; ++t) {
      for (const auto& i : l->in) l->law->step(i, out);
      l->law->end_trial();
    }
    return l;
  });
}

// The product law's learning row alone, side by side: the current 3 × (2W+1)-tap pass
// (SampledRcilc::inverse_of_error) and QFilterRows (coarse grid, cubic interpolation) on the
// same previous-trial column and per-phase coefficients, k in order over whole trials.
void BM_LearningRow(benchmark::State& st, bool grid) {
  LawUnderTest& l = law_of<LawUnderTest>(ControllerKind::rcilc_sampled);
  const auto* law = dynamic_cast<const pmilc::core::SampledRcilc*>(l.law.get());
  if (!law) {
    st.SkipWithError("the rcilc law is not a SampledRcilc");
    return;
  }
  const pmilc::core::SampledRcilcSettings& ss = law->settings();
  const double sigma_ticks = ss.q_sigma_s / pmilc::bench::scenario(ControllerKind::rcilc_sampled, kN).controller.dt_s;
  pmilc::core::QFilterRows rows = pmilc::core::QFilterRows::from_gaussian(
      law->q_filter(), ss.model_valve_lag_s, kN, ss.lead_ticks, pmilc::core::QFilterRows::grid_step_for(sigma_ticks));
  const double* e = law->memory().previous_trial().col(pmilc::core::SampledRcilc::kChannelZ1).data();
  // Per-phase K̄_k, B̄_k are private to the law; nominal constants stand in (same cost).
  const double Kbar = 1264.0, Bbar = 560.0, inv_c = 1.0 / law->learning_input_gain(0);
  std::size_t k = 0;
  for (auto _ : st) {
    const double r = grid ? rows.evaluate(k, e, Kbar, Bbar, inv_c) : law->inverse_of_error(k);
    benchmark::DoNotOptimize(r);
    if (++k == kN) k = 0;
  }
  st.counters["taps"] = static_cast<double>(law->q_filter().h0.size());
  st.counters["grid_step"] = grid ? rows.grid_step() : 1;
}

template <typename T>
void BM_LawStep(benchmark::State& st, ControllerKind kind) {
  LawUnderTest& l = law_of<T>(kind);
  pmilc::core::Controller* law = l.law.get();
  const auto& in = l.in;
  pmilc::core::TickOutput out;
  std::size_t k = 0;
  for (auto _ : st) {
    law->step(in[k], out);
    benchmark::DoNotOptimize(out);
    if (++k == kN) {
      law->end_trial();
      k = 0;
    }
  }
  // Leave the memory at a trial start, as the next run expects (k restarts at 0).
  if (k != 0) {
    for (; k < kN; ++k) law->step(in[k], out);
    law->end_trial();
  }
  st.counters["N"] = static_cast<double>(kN);
}

// The former NOILC / inverse-ILC implementations on the same scenario and inputs.
pmilc::core::DiscreteStateSpace<2> nominal(const pmilc::config::Scenario& s) {
  return pmilc::core::nominal_discrete_model(s.plant.params, s.plant.P0_Pa, pmilc::core::DampingBranch::inflation,
                                             s.controller.dt_s);  // as laws::make_controller
}
std::unique_ptr<pmilc::core::Controller> former_law(const pmilc::config::Scenario& s) {
  const pmilc::core::LiftedModel L(nominal(s), kN);
  if (s.controller.kind == ControllerKind::noilc)
    return std::make_unique<pmilc::core::reference::DenseNoilc>(
        L, pmilc::core::NoilcWeights{s.controller.noilc.rho, s.controller.noilc.lambda});
  pmilc::core::InverseIlcOptions o;
  o.Psi = s.controller.inverse_ilc.psi;
  return std::make_unique<pmilc::core::reference::ConvolutionInverseIlc>(L, o);
}
// NOILC's construction from the lifted model: state space (Riccati + block transitions,
// O(N n³)) vs the former dense law (Cholesky + N solves, O(N³)).
void BM_NoilcSetup(benchmark::State& st, bool dense) {
  const pmilc::config::Scenario s = pmilc::bench::scenario(ControllerKind::noilc, kN);
  const pmilc::core::LiftedModel L(nominal(s), kN);
  const pmilc::core::NoilcWeights w{s.controller.noilc.rho, s.controller.noilc.lambda};
  for (auto _ : st) {
    if (dense) {
      const pmilc::core::reference::DenseNoilc law(L, w);
      benchmark::DoNotOptimize(&law);
    } else {
      const pmilc::core::Noilc law(L, w);
      benchmark::DoNotOptimize(&law);
    }
  }
}

// The trial boundary as the loop sees it: end_trial() and the first tick of the next trial (where
// NOILC finishes its costate sweep), timed by hand around those two calls only; the other N−1
// ticks of each trial run untimed in between (manual time; ≈ 25 ns of clock reads included;
// 300 trials: the untimed ticks would otherwise stretch the run to minutes).
template <typename T>
void BM_TrialStart(benchmark::State& st, ControllerKind kind) {
  LawUnderTest& l = law_of<T>(kind);
  pmilc::core::Controller* law = l.law.get();
  pmilc::core::TickOutput out;
  for (auto _ : st) {
    for (std::size_t k = 1; k < kN; ++k) law->step(l.in[k], out);
    const auto t0 = std::chrono::steady_clock::now();
    law->end_trial();
    law->step(l.in[0], out);
    benchmark::DoNotOptimize(out);
    st.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  for (std::size_t k = 1; k < kN; ++k) law->step(l.in[k], out);  // back at a trial start
  law->end_trial();
}

// The trial-boundary call alone (pointer swap of the learning buffers).
void BM_LawEndTrial(benchmark::State& st, ControllerKind kind) {
  pmilc::core::Controller* law = law_of<LawUnderTest>(kind).law.get();
  for (auto _ : st) {
    law->end_trial();
    benchmark::ClobberMemory();
  }
}

// rcilc's construction pieces old and new, side by side (issue 8): one kv* search (eigenvalues at
// every tested gain vs Schur–Cohn on p0 + kv·p1) and one frozen-phase learning check (an LU per
// frequency vs the modal form), on the high branch of (44) at P0, κ1 = 3: plant-state loop of
// configs/default.toml and the rig's loop (FD 20 Hz, 10 ms lag, 1 tick); and the whole law set-up.
struct BenchLoop {
  pmilc::core::LoopPlant pl;
  pmilc::core::LoopTiming t;
  pmilc::core::LoopEstimator e;
};
BenchLoop bench_loop(bool rig) {
  const pmilc::core::PhysicalParams p;
  BenchLoop l{pmilc::core::local_plant(p, p.equilibrium_contraction(1.8e5), 0.0, 1.8e5,
                                       pmilc::core::DampingBranch::inflation),
              {1e-3, 0.0, 0}, {}};
  if (rig) {
    l.t = {1e-3, 0.01, 1};
    l.e.kind = pmilc::core::LoopEstimatorKind::filtered_difference;
    l.e.fd_alpha = pmilc::core::FilteredDifference(1e-3, 20.0).alpha();
  }
  return l;
}
void BM_GainLimit(benchmark::State& st, bool rig, bool eigen) {
  const BenchLoop l = bench_loop(rig);
  for (auto _ : st)
    benchmark::DoNotOptimize(eigen ? pmilc::core::velocity_gain_limit_by_eigenvalues(l.pl, l.t, l.e, 3.0).kv_max
                                   : pmilc::core::velocity_gain_limit(l.pl, l.t, l.e, 3.0).kv_max);
}
void BM_LearningCheck(benchmark::State& st, bool rig, bool lu) {
  const BenchLoop l = bench_loop(rig);
  const double kv = 8.0 / l.pl.c;
  for (auto _ : st)
    benchmark::DoNotOptimize(
        lu ? pmilc::core::learning_convergence_by_lu(l.pl, l.t, l.e, kv, 3.0, l.pl, l.t.valve_lag_s, l.pl.c, 0.3, 0.05)
                 .gamma_max
           : pmilc::core::learning_convergence(l.pl, l.t, l.e, kv, 3.0, l.pl, l.t.valve_lag_s, l.pl.c, 0.3, 0.05, 600,
                                               true)
                 .gamma_max);
}
// The check as the law's constructor runs it: one LearningGrid (pow, exp, sincos per frequency)
// shared by all its checks, built outside the timed loop.
void BM_LearningCheckGrid(benchmark::State& st, bool rig) {
  const BenchLoop l = bench_loop(rig);
  const double kv = 8.0 / l.pl.c;
  const pmilc::core::LearningGrid grid(l.t.dt_s, 0.05, 600, true);
  for (auto _ : st)
    benchmark::DoNotOptimize(
        pmilc::core::learning_convergence(grid, l.pl, l.t, l.e, kv, 3.0, l.pl, l.t.valve_lag_s, l.pl.c, 0.3).gamma_max);
}
void BM_RcilcSetup(benchmark::State& st) {
  const pmilc::config::Scenario s = pmilc::bench::scenario(ControllerKind::rcilc_sampled, kN);
  for (auto _ : st) benchmark::DoNotOptimize(pmilc::laws::make_controller(s));
}

void BM_FilteredDifference(benchmark::State& st) {
  pmilc::core::FilteredDifference est(1e-3, 100.0);
  est.reset(0.0);
  double x = 0.0;
  for (auto _ : st) {
    x += 1e-6;
    benchmark::DoNotOptimize(est.update(x, 100.0));
  }
}

void BM_SteadyStateKalman(benchmark::State& st) {
  const pmilc::config::Scenario s = pmilc::bench::scenario(ControllerKind::rcilc_sampled, kN);
  const auto m = pmilc::core::nominal_discrete_model(s.plant.params, s.plant.P0_Pa,
                                                      pmilc::core::DampingBranch::inflation, s.controller.dt_s);
  pmilc::core::SteadyStateKalman est(m, pmilc::core::KalmanNoise{});
  est.reset(0.0);
  double x = 0.0;
  for (auto _ : st) {
    x += 1e-6;
    benchmark::DoNotOptimize(est.update(x, 100.0));
  }
}

void BM_SupervisorStep(benchmark::State& st) {
  const pmilc::daemon::DaemonConfig cfg = pmilc::bench::load_config();
  pmilc::supervisor::Supervisor sup(cfg.supervisor);
  pmilc::supervisor::SupervisorInput in;
  in.p0_Pa = cfg.scenario.plant.P0_Pa;
  in.x = {0.01, 0.02};
  in.law.u = 2e4;
  in.sample.position_m = 0.01;
  std::int64_t now = 0;
  for (auto _ : st) {
    now += 1'000'000;
    in.now_ns = now;
    in.sample.stamp_ns = now;
    ++in.sample.sequence;  // a fresh sample every tick, as from the sim
    benchmark::DoNotOptimize(sup.step(in));
  }
  if (sup.tripped()) st.SkipWithError("supervisor tripped on in-range input");
}

void register_all() {
  for (ControllerKind k : pmilc::bench::kAllLaws) {
    const std::string name(pmilc::core::to_string(k));
    benchmark::RegisterBenchmark(("law_step/" + name).c_str(), BM_LawStep<LawUnderTest>, k);
    benchmark::RegisterBenchmark(("law_end_trial/" + name).c_str(), BM_LawEndTrial, k);
  }
  for (ControllerKind k : {ControllerKind::inverse_ilc, ControllerKind::noilc})
  {
    const std::string name(pmilc::core::to_string(k));
    benchmark::RegisterBenchmark(("law_step_former/" + name).c_str(), BM_LawStep<FormerLaw>, k);
    benchmark::RegisterBenchmark(("law_trial_start/" + name).c_str(), BM_TrialStart<LawUnderTest>, k)->UseManualTime()->Iterations(300);
    benchmark::RegisterBenchmark(("law_trial_start_former/" + name).c_str(), BM_TrialStart<FormerLaw>, k)->UseManualTime()->Iterations(300);
  }
  benchmark::RegisterBenchmark("law_setup/noilc", BM_NoilcSetup, false)->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("law_setup/noilc_former_dense", BM_NoilcSetup, true)->Unit(benchmark::kMillisecond);
}

}  // namespace

BENCHMARK_CAPTURE(BM_LearningRow, plain_3x601, false);
BENCHMARK_CAPTURE(BM_LearningRow, q_filter_rows, true);
BENCHMARK_CAPTURE(BM_GainLimit, default_eigenvalues, false, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_GainLimit, default_schur_cohn, false, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_GainLimit, rig_eigenvalues, true, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_GainLimit, rig_schur_cohn, true, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheck, default_lu, false, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheck, default_modal, false, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheck, rig_lu, true, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheck, rig_modal, true, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheckGrid, default_modal_shared_grid, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LearningCheckGrid, rig_modal_shared_grid, true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RcilcSetup)->Name("law_setup/rcilc")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FilteredDifference);
BENCHMARK(BM_SteadyStateKalman);
BENCHMARK(BM_SupervisorStep);

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
