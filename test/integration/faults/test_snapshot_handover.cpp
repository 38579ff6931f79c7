// The learned-buffer hand-over between the RT thread and the persistence worker
// (ControlLoop::acquire_snapshot / release_snapshot, issue 7): every snapshot equals,
// bit for bit, the previous-trial buffers at its boundary; a held snapshot is never
// written; boundaries that pass while it is held are skipped and counted. Under TSan
// (build-*/tsan) it also shows the hand-over has no data race (no suppression).
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <limits>
#include <thread>
#include <vector>

#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/study/sim_settings.hpp"

#ifndef PMILC_TEST_CONFIG
#error "PMILC_TEST_CONFIG must name test/integration/short-trial.toml"
#endif

namespace {

constexpr std::int64_t kTrials = 10;

// Filled by the RT thread's probe: the previous-trial buffers right after boundary b.
struct Truth {
  const pmilc::core::Controller* law = nullptr;
  std::size_t N = 0;
  std::vector<std::vector<double>> after;  // [boundary 1..kTrials], preallocated
};

void probe(std::uint64_t tick, void* ctx) noexcept {
  auto* t = static_cast<Truth*>(ctx);
  if ((tick + 1) % t->N != 0) return;
  const std::size_t b = (tick + 1) / t->N;
  if (b >= t->after.size()) return;
  const auto& m = t->law->memory().previous_trial();
  std::memcpy(t->after[b].data(), m.data(), t->after[b].size() * sizeof(double));
}

struct Taken {
  pmilc::daemon::BoundarySnapshot meta;
  std::vector<double> data;
};

}  // namespace

TEST(SnapshotHandover, SnapshotsAreExactHeldOnesUntouchedAndSkipsCounted) {
  const pmilc::daemon::DaemonConfig c = pmilc::daemon::load_daemon_config(PMILC_TEST_CONFIG);
  const auto law = pmilc::laws::make_controller(c.scenario);
  pmilc::sim::SimBackend sim(pmilc::study::make_sim_settings(c.scenario));
  ASSERT_TRUE(sim.configure(nullptr) && sim.activate(nullptr));
  // No timing trip: at a 200 µs period a thread that gets 1/15 of a CPU (stress-ng beside 6 builds,
  // issue 17) overruns every tick and tripped overrun-run / sensor-stale, so "every trial learned"
  // measured the host. The hand-over is what this test is about; the trips have their own tests.
  pmilc::supervisor::SupervisorConfig sc = c.supervisor;
  sc.overrun_run_limit = std::numeric_limits<std::uint32_t>::max();
  sc.stale_after_ns = 3'600'000'000'000;  // 1 h
  pmilc::supervisor::Supervisor sup(sc);
  const auto est = pmilc::laws::make_estimator(c.scenario, &sim);  // short-trial.toml: "plant-state", the sim's truth

  Truth truth;
  truth.law = law.get();
  truth.N = c.scenario.ticks_per_trial();
  const std::size_t values = static_cast<std::size_t>(law->memory().previous_trial().size());
  truth.after.assign(kTrials + 1, std::vector<double>(values, 0.0));

  pmilc::daemon::LoopSetup ls;
  ls.backend = &sim;
  ls.law = law.get();
  ls.estimator = est.get();
  ls.supervisor = &sup;
  ls.reference = c.scenario.sampled_reference();
  ls.p0_Pa = c.scenario.plant.P0_Pa;
  ls.period_ns = 200'000;  // 5 kHz wall rate: 10 trials of 500 ticks in ≈ 1 s (the sim steps per tick)
  ls.max_trials = kTrials;
  ls.probe = &probe;
  ls.probe_ctx = &truth;
  pmilc::daemon::ControlLoop loop(std::move(ls));
  ASSERT_TRUE(loop.start().ok);

  std::vector<Taken> taken;
  taken.reserve(kTrials);
  bool held_once = false;
  std::uint64_t held_seq = 0;
  bool held_unchanged = true;
  while (!loop.finished()) {
    pmilc::daemon::BoundarySnapshot b;
    if (!loop.acquire_snapshot(b)) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    Taken t{b, std::vector<double>(b.data, b.data + b.size)};
    if (!held_once && b.seq >= 2) {
      // Hold this one across three more boundaries (by count, not time: a slow box only delays it).
      held_once = true;
      held_seq = b.seq;
      while (!loop.finished() && loop.trials_done() < static_cast<std::int64_t>(b.seq) + 3)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      held_unchanged = std::memcmp(t.data.data(), b.data, b.size * sizeof(double)) == 0;
    }
    loop.release_snapshot();
    taken.push_back(std::move(t));
  }
  loop.join();

  ASSERT_TRUE(held_once) << "a snapshot at boundary ≥ 2 was taken";
  EXPECT_TRUE(held_unchanged) << "the RT thread wrote a snapshot the worker held";
  EXPECT_GE(loop.skipped_snapshots(), 3u) << "boundaries " << held_seq + 1 << ".." << held_seq + 3 << " passed while held";
  ASSERT_GE(taken.size(), 3u);
  for (const Taken& t : taken) {
    ASSERT_GE(t.meta.seq, 1u);
    ASSERT_LE(t.meta.seq, static_cast<std::uint64_t>(kTrials));
    EXPECT_EQ(t.meta.learned_trial, static_cast<std::int64_t>(t.meta.seq)) << "no trip: every trial learned";
    EXPECT_EQ(t.meta.next_trial, static_cast<std::int64_t>(t.meta.seq) + 1);
    // Bit-exact: a copy of the same doubles.
    EXPECT_EQ(std::memcmp(t.data.data(), truth.after[t.meta.seq].data(), t.data.size() * sizeof(double)), 0)
        << "snapshot of boundary " << t.meta.seq << " differs from the buffers at that boundary";
  }
  // Learning moved the buffers, so "equal to its own boundary" is a real check.
  EXPECT_NE(truth.after[1], truth.after[kTrials]);
  for (std::size_t i = 1; i < taken.size(); ++i) EXPECT_GT(taken[i].meta.seq, taken[i - 1].meta.seq);
}
