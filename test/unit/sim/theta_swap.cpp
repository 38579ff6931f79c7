// Issue 14 item 2: the θ̂ swap in the RT thread. The daemon's tick (TickPipeline) with the θ̂ observer
// in worker mode on the sim plant (configs/rig-realistic.toml, the plant's K 10 % above the model): the
// RT side — every tick's recording and the trial boundary with its model swap — allocates nothing
// (counted per thread, so the worker's fit and law rebuild do not count), and the swap is O(1).
// Timing figures are printed (this machine is shared and loaded: they are not asserted at 5 µs, which
// would measure the host; the bound asserted is 1 ms, 200× the budget, to catch an O(N) copy).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "test_support/alloc_counter.hpp"
#include "pmilc/config/scenario.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/pipeline/tick_pipeline.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/theta/theta_adapter.hpp"

namespace {

using Clock = std::chrono::steady_clock;

pmilc::config::Scenario scenario() {
  pmilc::config::Scenario s = pmilc::config::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");
  s.controller.sampled.model_valve_lag_s = s.valve.lag_s;
  s.controller.theta.enabled = true;
  s.plant.spring_scale = 1.1;
  return s;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

}  // namespace

TEST(ThetaSwap, RtSideAllocatesNothingAndTheBoundaryIsO1) {
  const pmilc::config::Scenario s = scenario();
  const pmilc::theta::Theta t0 = pmilc::theta::initial_theta(s);
  const auto law = pmilc::theta::make_theta_law(s, t0);
  pmilc::sim::SimBackend plant(pmilc::study::make_sim_settings(s));
  ASSERT_TRUE(plant.configure(nullptr) && plant.activate(nullptr));
  const auto est = pmilc::laws::make_estimator(s, &plant);
  pmilc::theta::ThetaAdapter theta(s, *law, t0, pmilc::theta::ThetaMode::worker);
  pmilc::pipeline::TickPipeline pipe(pmilc::pipeline::PipelineParts{law.get(), est.get(), nullptr, s.sampled_reference(),
                                                                    s.plant.P0_Pa, 1,
                                                                    pmilc::core::VelocityEstimator::kDefaultMaxGapTicks});
  pipe.set_observer(&theta);
  const std::size_t N = s.ticks_per_trial();
  pmilc::pipeline::TickIn in;
  std::int64_t now = 0;
  (void)plant.read(now, in.sample);
  pipe.start(in.sample);
  constexpr int kTrials = 6;
  std::uint64_t rt_allocations = 0;
  std::vector<double> boundary_ns, swap_boundary_ns;
  boundary_ns.reserve(kTrials);
  swap_boundary_ns.reserve(kTrials);
  double tick_max_ns = 0.0;
  for (int trial = 1; trial <= kTrials; ++trial) {
    for (std::size_t k = 0; k < N; ++k) {
      in.now_ns = now;
      (void)plant.read(now, in.sample);
      const std::uint64_t a0 = pmilc::test::thread_allocation_count();
      const auto t_a = Clock::now();
      const pmilc::pipeline::TickResult& r = pipe.step(in);
      const auto t_b = Clock::now();
      rt_allocations += pmilc::test::thread_allocation_count() - a0;
      tick_max_ns = std::max(tick_max_ns, std::chrono::duration<double, std::nano>(t_b - t_a).count());
      (void)plant.write(now, r.sup.cmd);
      now += s.period_ns();
    }
    theta.wait_idle();  // the worker has a whole trial in the daemon; here it is waited for, so every swap is due
    const std::uint64_t swaps0 = theta.swaps();
    const std::uint64_t a0 = pmilc::test::thread_allocation_count();
    const auto t_a = Clock::now();
    pipe.end_trial(true);
    const auto t_b = Clock::now();
    rt_allocations += pmilc::test::thread_allocation_count() - a0;
    const double ns = std::chrono::duration<double, std::nano>(t_b - t_a).count();
    (theta.swaps() > swaps0 ? swap_boundary_ns : boundary_ns).push_back(ns);
  }
  EXPECT_EQ(rt_allocations, 0u) << "ticks and boundaries allocated in the RT thread";
  ASSERT_GE(swap_boundary_ns.size(), 3u) << "θ̂ swapped at trials 3.." << kTrials;
  const double swap_max = *std::max_element(swap_boundary_ns.begin(), swap_boundary_ns.end());
  std::printf("trial boundary with a θ̂ swap: max %.0f ns over %zu swaps; without: max %.0f ns; max tick %.0f ns "
              "(loaded shared machine)\n",
              swap_max, swap_boundary_ns.size(),
              boundary_ns.empty() ? 0.0 : *std::max_element(boundary_ns.begin(), boundary_ns.end()), tick_max_ns);
  EXPECT_LT(swap_max, 1e6);
  EXPECT_NE(theta.current().spring_scale, 1.0);
  // The daemon's stop (loop ended): the fit of the last trial, in flight, is waited for and its θ̂ swapped in
  // for the resumed run's first trial, so the final state file carries it (daemon.cpp settle_theta).
  using Settled = pmilc::theta::ThetaAdapter::Settled;
  const Settled st = theta.settle_at_stop(kTrials + 1, std::chrono::seconds(5));
  EXPECT_TRUE(st == Settled::applied || st == Settled::unchanged) << static_cast<int>(st);
  EXPECT_EQ(theta.report().fit.trial, kTrials) << "the last trial's fit is reported after the stop";
  if (st == Settled::applied) {
    EXPECT_EQ(theta.current().fitted_trial, kTrials);
    EXPECT_EQ(theta.current().applied_trial, kTrials + 1);
  }
  EXPECT_EQ(theta.settle_at_stop(kTrials + 2, std::chrono::seconds(5)), Settled::nothing_pending);
}

TEST(ThetaSwap, ExchangeModelIsConstantTime) {
  // The swap alone, 2000 times back and forth between two built laws (of N = 2000 phases): median and
  // p99 [ns]; no allocation. An O(N) copy of the schedule (11 vectors of N doubles) would take ≳ 10 µs.
  const pmilc::config::Scenario s = scenario();
  const auto a = pmilc::theta::make_theta_law(s, pmilc::theta::initial_theta(s));
  pmilc::theta::Theta t1 = pmilc::theta::initial_theta(s);
  t1.spring_scale = 1.05;
  t1.lag_s = 0.012;
  const auto b = pmilc::theta::make_theta_law(s, t1);
  auto& la = dynamic_cast<pmilc::core::SampledRcilc&>(*a);
  auto& lb = dynamic_cast<pmilc::core::SampledRcilc&>(*b);
  const double lag_a = la.settings().model_valve_lag_s;
  std::vector<double> ns;
  ns.reserve(2000);
  const pmilc::test::AllocationScope scope;
  for (int i = 0; i < 2000; ++i) {
    const auto t_a = Clock::now();
    la.exchange_model(lb);
    const auto t_b = Clock::now();
    ns.push_back(std::chrono::duration<double, std::nano>(t_b - t_a).count());
  }
  const std::uint64_t allocs = scope.allocations();
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(la.settings().model_valve_lag_s, lag_a) << "an even number of swaps gives the model back";
  std::printf("exchange_model: median %.0f ns, p99 %.0f ns, max %.0f ns (loaded shared machine)\n", percentile(ns, 0.5),
              percentile(ns, 0.99), *std::max_element(ns.begin(), ns.end()));
  // The 5 µs bound is the product's (uninstrumented) figure, with a 25× margin over the 0.2 µs measured
  // beside four building sessions; under a sanitizer (counts_malloc() false) every access is
  // instrumented and the median measured 6 µs in the CI ASan pass, which measures the sanitizer, not the swap.
  if (pmilc::test::counts_malloc()) {
    EXPECT_LT(percentile(ns, 0.5), 5000.0);
  }
}
