// pmilc_bench_ticks: the per-tick compute-time DISTRIBUTION of the whole control tick on
// the sim backend (tick_rig.hpp), per law, trial boundary included — the p99.9 target of
// issue 8 (≤ 5 µs) is about the tail, which Google Benchmark's means cannot show.
// Each tick is timed with CLOCK_MONOTONIC (≈ 20–30 ns of clock overhead included) into a
// LatencyHistogram with 10 ns bins; boundary ticks also go to their own histogram. The
// thread's CPU time per tick (CLOCK_THREAD_CPUTIME_ID, excludes time the thread was
// preempted) goes to a third: on a shared machine the wall-clock tail is mostly other
// processes. --priority P runs the loop SCHED_FIFO (mlockall too) so they cannot preempt it.
// The boundary tick (k = N−1, end_trial) and the first tick of the next trial (k = 0, where
// NOILC starts its costate sweep) are reported apart ("boundary", "tick0"). After the timed
// trials, trials/2 (≥ 1) times: one trial held (no end_trial, as a supervisor trip or
// pause_learning in the daemon), then tick 0 of each of the next two trials is timed
// ("held_tick0"; a law that lost its running state may rebuild at either).
// The supervisor's position/velocity limits are widened so no law trips: a tripped tick
// takes the short safe path and would understate the law's cost.
//
// usage: pmilc_bench_ticks [--trials T] [--ticks N] [--priority P] [--json FILE]
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_setup.hpp"
#include "pmilc/runtime/latency_histogram.hpp"
#include "pmilc/runtime/periodic_clock.hpp"
#include "pmilc/runtime/realtime.hpp"
#include "tick_rig.hpp"

namespace {

std::int64_t thread_cpu_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct LawResult {
  std::string law;
  pmilc::runtime::LatencyHistogram all{10, 100000};       // 10 ns bins up to 1 ms
  pmilc::runtime::LatencyHistogram boundary{10, 100000};
  pmilc::runtime::LatencyHistogram cpu{10, 100000};       // thread CPU time per tick
  pmilc::runtime::LatencyHistogram tick0{10, 100000};     // k = 0 after a learned boundary
  pmilc::runtime::LatencyHistogram held_tick0{10, 100000};      // k = 0 after a held trial
  pmilc::runtime::LatencyHistogram held_tick0_cpu{10, 100000};  // its thread CPU time
  bool tripped = false;
  std::string trip_reason;
};

void print_row(const LawResult& r) {
  const auto& h = r.all;
  std::printf("%-12s %9llu %7lld %7lld %7lld %7lld %8lld | boundary max %7lld | cpu p50 %6lld p99.9 %6lld max %7lld"
              " | tick0 max %7lld | held tick0 min %6lld p50 %6lld max %7lld cpu max %7lld%s\n",
              r.law.c_str(), static_cast<unsigned long long>(h.count()), static_cast<long long>(h.min()),
              static_cast<long long>(h.p50()), static_cast<long long>(h.p99()), static_cast<long long>(h.p999()),
              static_cast<long long>(h.max()), static_cast<long long>(r.boundary.max()), static_cast<long long>(r.cpu.p50()),
              static_cast<long long>(r.cpu.p999()), static_cast<long long>(r.cpu.max()), static_cast<long long>(r.tick0.max()),
              static_cast<long long>(r.held_tick0.min()), static_cast<long long>(r.held_tick0.p50()),
              static_cast<long long>(r.held_tick0.max()), static_cast<long long>(r.held_tick0_cpu.max()),
              r.tripped ? ("  (supervisor tripped: " + r.trip_reason + ")").c_str() : "");
}

void json_hist(std::FILE* f, const char* name, const pmilc::runtime::LatencyHistogram& h) {
  std::fprintf(f, "\"%s\": {\"count\": %llu, \"min_ns\": %lld, \"p50_ns\": %lld, \"p99_ns\": %lld, \"p999_ns\": %lld, \"max_ns\": %lld}",
               name, static_cast<unsigned long long>(h.count()), static_cast<long long>(h.min()),
               static_cast<long long>(h.p50()), static_cast<long long>(h.p99()), static_cast<long long>(h.p999()),
               static_cast<long long>(h.max()));
}

}  // namespace

int run(int trials, long ticks, int priority, const std::string& json);

int main(int argc, char** argv) {
  int trials = 50;
  int priority = 0;
  long ticks = 2000;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--trials" && i + 1 < argc) trials = std::atoi(argv[++i]);
    else if (a == "--ticks" && i + 1 < argc) ticks = std::atol(argv[++i]);
    else if (a == "--json" && i + 1 < argc) json = argv[++i];
    else if (a == "--priority" && i + 1 < argc) priority = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "pmilc_bench_ticks: unknown argument %s (usage: [--trials T] [--ticks N] [--priority P] [--json FILE])\n", argv[i]);
      return 2;
    }
  }
  if (trials < 1 || ticks < 2) {
    std::fprintf(stderr, "pmilc_bench_ticks: need --trials ≥ 1 and --ticks ≥ 2\n");
    return 2;
  }
  try {
    return run(trials, ticks, priority, json);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc_bench_ticks: %s\n", e.what());
    return 2;
  }
}

int run(int trials, long ticks, int priority, const std::string& json) {
  pmilc::daemon::DaemonConfig cfg = pmilc::bench::load_config();
  pmilc::bench::widen_supervisor(cfg);  // never trip (see above)
  if (priority > 0) {
    pmilc::runtime::RealtimeRequest rq;
    rq.priority = priority;
    rq.policy = pmilc::runtime::RealtimePolicy::enforce;
    const pmilc::runtime::RealtimeReport rep = pmilc::runtime::apply_realtime(rq);
    for (const auto& l : rep.refusals) std::fprintf(stderr, "pmilc_bench_ticks: realtime: %s\n", l.c_str());
    if (!rep.ok) return 3;
  }
  std::vector<LawResult> results;
  std::printf("whole tick on the sim backend, compute time [ns], N = %ld, %d trials per law (+1 warm-up), SCHED_FIFO %d\n",
              ticks, trials, priority);
  std::printf("%-12s %9s %7s %7s %7s %7s %7s\n", "law", "ticks", "min", "p50", "p99", "p99.9", "max");
  for (pmilc::core::ControllerKind kind : pmilc::bench::kAllLaws) {
    pmilc::config::Scenario s = pmilc::bench::scenario(kind, static_cast<std::size_t>(ticks));
    s.plant = cfg.scenario.plant;
    pmilc::bench::TickRig rig(s, cfg.supervisor);
    results.emplace_back();
    LawResult& r = results.back();
    r.law = std::string(pmilc::core::to_string(kind));
    for (std::size_t i = 0; i < rig.trial_length(); ++i) (void)rig.tick();  // warm-up trial
    const std::size_t total = rig.trial_length() * static_cast<std::size_t>(trials);
    bool first = false;  // this tick is k = 0 of a trial after a learned boundary
    for (std::size_t i = 0; i < total; ++i) {
      const std::int64_t c0 = thread_cpu_ns();
      const std::int64_t t0 = pmilc::runtime::monotonic_now_ns();
      const bool boundary = rig.tick();
      const std::int64_t dt = pmilc::runtime::monotonic_now_ns() - t0;
      r.cpu.record(thread_cpu_ns() - c0);
      r.all.record(dt);
      if (boundary) r.boundary.record(dt);
      if (first) r.tick0.record(dt);
      first = boundary;
    }
    for (int h = 0; h < std::max(1, trials / 2); ++h) {  // held pairs (in held_tick0 only)
      rig.hold_learning(true);
      for (std::size_t i = 0; i < rig.trial_length(); ++i) (void)rig.tick();
      rig.hold_learning(false);
      for (int t = 0; t < 2; ++t) {  // the two trial starts after the held trial
        const std::int64_t c0 = thread_cpu_ns();
        const std::int64_t t0 = pmilc::runtime::monotonic_now_ns();
        (void)rig.tick();
        r.held_tick0.record(pmilc::runtime::monotonic_now_ns() - t0);
        r.held_tick0_cpu.record(thread_cpu_ns() - c0);
        for (std::size_t i = 1; i < rig.trial_length(); ++i) (void)rig.tick();
      }
    }
    r.tripped = rig.tripped();
    r.trip_reason = std::string(pmilc::supervisor::to_string(rig.trip_reason()));
    print_row(r);
  }
  if (!json.empty()) {
    std::FILE* f = std::fopen(json.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "pmilc_bench_ticks: cannot write %s: %s\n", json.c_str(), std::strerror(errno));
      return 1;
    }
    std::fprintf(f, "{\"benchmark\": \"tick_distribution\", \"ticks_per_trial\": %ld, \"trials\": %d, \"priority\": %d, \"laws\": [\n",
                 ticks, trials, priority);
    for (std::size_t i = 0; i < results.size(); ++i) {
      std::fprintf(f, "  {\"law\": \"%s\", \"tripped\": %s, ", results[i].law.c_str(), results[i].tripped ? "true" : "false");
      json_hist(f, "tick", results[i].all);
      std::fputs(", ", f);
      json_hist(f, "boundary", results[i].boundary);
      std::fputs(", ", f);
      json_hist(f, "thread_cpu", results[i].cpu);
      std::fputs(", ", f);
      json_hist(f, "tick0", results[i].tick0);
      std::fputs(", ", f);
      json_hist(f, "held_tick0", results[i].held_tick0);
      std::fputs(", ", f);
      json_hist(f, "held_tick0_thread_cpu", results[i].held_tick0_cpu);
      std::fprintf(f, "}%s\n", i + 1 < results.size() ? "," : "");
    }
    std::fputs("]}\n", f);
    std::fclose(f);
  }
  return 0;
}
