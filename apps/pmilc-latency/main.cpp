// pmilc-latency: runs the daemon's real-time loop (pmilc::daemon::ControlLoop, the loop
// pmilcd runs) against the sim backend for a given time, with per-tick telemetry
// publishing on and (optionally) a subscriber attached, and prints wake-up lateness and
// compute time (min/p50/p99/p99.9/max + histogram), overruns, CPU use (getrusage) and the
// resident size over time. Exit: 0 ok, 2 bad command line/config, 3 realtime refused, 1 other.
#include <CLI/CLI.hpp>
#include <sys/resource.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli_parse.hpp"
#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/study/sim_settings.hpp"
#include "pmilc/supervisor/supervisor.hpp"
#include "pmilc/telemetry/publisher.hpp"
#include "timing_probe.hpp"

namespace {

double process_cpu_s() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

long rss_kB() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

struct Stats {
  std::int64_t min = 0, p50 = 0, p99 = 0, p999 = 0, max = 0;
};

// Exact order statistics (nearest rank) of the kept samples.
Stats stats_of(std::vector<std::int64_t> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  s.min = v.front();
  s.p50 = q(0.5);
  s.p99 = q(0.99);
  s.p999 = q(0.999);
  s.max = v.back();
  return s;
}

void print_stats(const char* what, const Stats& s) {
  std::printf("%-22s min %8.2f  p50 %8.2f  p99 %8.2f  p99.9 %8.2f  max %8.2f  [us]\n", what, 1e-3 * double(s.min),
              1e-3 * double(s.p50), 1e-3 * double(s.p99), 1e-3 * double(s.p999), 1e-3 * double(s.max));
}

// Histogram with bins of `bin_ns`, empty bins omitted, the tail above `last_ns` in one bin.
void print_histogram(const char* what, const std::vector<std::int64_t>& v, std::int64_t bin_ns, std::int64_t last_ns) {
  const std::size_t nb = static_cast<std::size_t>(last_ns / bin_ns) + 1;
  std::vector<std::uint64_t> bins(nb + 1, 0);
  for (std::int64_t x : v) {
    const std::int64_t b = std::max<std::int64_t>(0, x) / bin_ns;
    ++bins[std::min<std::size_t>(static_cast<std::size_t>(b), nb)];
  }
  std::printf("%s histogram (bin %.1f us; count):\n", what, 1e-3 * double(bin_ns));
  for (std::size_t i = 0; i < nb; ++i)
    if (bins[i]) std::printf("  [%7.1f, %7.1f) %10llu\n", 1e-3 * double(i) * double(bin_ns),
                             1e-3 * double(i + 1) * double(bin_ns), static_cast<unsigned long long>(bins[i]));
  if (bins[nb]) std::printf("  [%7.1f,     inf) %10llu\n", 1e-3 * double(nb) * double(bin_ns), static_cast<unsigned long long>(bins[nb]));
}

void json_stats(std::FILE* f, const char* name, const Stats& s) {
  std::fprintf(f, "\"%s\": {\"min_ns\": %lld, \"p50_ns\": %lld, \"p99_ns\": %lld, \"p999_ns\": %lld, \"max_ns\": %lld}", name,
               static_cast<long long>(s.min), static_cast<long long>(s.p50), static_cast<long long>(s.p99),
               static_cast<long long>(s.p999), static_cast<long long>(s.max));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilc-latency: the daemon's RT loop on the sim backend for a given time; prints wake-up lateness,\n"
               "compute time, overruns, CPU use and resident size."};
  std::string config_path = "configs/default.toml", controller, lcm_url, json_path, dump_path;
  double duration_s = 10.0;
  int priority = 0, cpu = -1;
  bool mlock = false, no_telemetry = false, subscriber = false, quiet_hist = false, dma_zero = false;
  app.add_option("--config", config_path, "daemon config (TOML), default configs/default.toml");
  app.add_option("--controller", controller, "override controller.kind")
      ->check(CLI::IsMember({"rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"}));
  app.add_option("--duration", duration_s, "seconds to run (default 10)")->check(CLI::Range(0.1, 86400.0));
  app.add_option("--priority", priority, "SCHED_FIFO priority 1..90 for the loop thread (0: normal scheduling)")
      ->check(CLI::Range(0, 90));
  app.add_option("--cpu", cpu, "pin the loop thread to this CPU (-1: no pinning)");
  app.add_flag("--mlock", mlock, "mlockall(MCL_CURRENT|MCL_FUTURE)");
  app.add_flag("--cpu-dma-latency-zero", dma_zero,
               "hold /dev/cpu_dma_latency at 0 while running (no deep C-states; what cyclictest does by default)");
  app.add_option("--lcm-url", lcm_url, "telemetry LCM URL (default: [telemetry] url of the config)");
  app.add_flag("--no-telemetry", no_telemetry, "do not publish per-tick telemetry");
  app.add_flag("--subscriber", subscriber, "attach a PMILC_STATE subscriber (own LCM instance, own thread)");
  app.add_option("--json", json_path, "write the figures as JSON to FILE");
  app.add_option("--dump", dump_path, "write every kept tick's lateness_ns,compute_ns to FILE (CSV)");
  app.add_flag("--no-histogram", quiet_hist, "print the figures only");
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilc-latency")) return *rc;

  // PM QoS request: stays in force while the fd is open (closed at exit).
  if (dma_zero) {
    const int fd = open("/dev/cpu_dma_latency", O_WRONLY);
    const std::int32_t zero = 0;
    if (fd < 0 || write(fd, &zero, sizeof zero) != static_cast<ssize_t>(sizeof zero)) {
      std::fprintf(stderr, "pmilc-latency: cannot hold /dev/cpu_dma_latency at 0 (needs root)\n");
      return 3;
    }
  }
  pmilc::daemon::DaemonConfig cfg;
  std::unique_ptr<pmilc::core::Controller> law;
  std::unique_ptr<pmilc::core::VelocityEstimator> est;
  try {
    cfg = pmilc::daemon::load_daemon_config(config_path);
    for (const std::string& n : cfg.scenario.notices) std::fprintf(stderr, "%s\n", n.c_str());
    if (!controller.empty()) cfg.scenario.controller.kind = pmilc::config::parse_controller_kind(controller);
    law = pmilc::laws::make_controller(cfg.scenario);
    est = pmilc::laws::make_estimator(cfg.scenario);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-latency: %s\n", e.what());
    return 2;
  }
  const pmilc::config::Scenario& s = cfg.scenario;
  pmilc::sim::SimBackend sim(pmilc::study::make_sim_settings(s));
  pmilc::latency::TimedBackend backend(sim);
  std::string err;
  if (!backend.configure(&err) || !backend.activate(&err)) {
    std::fprintf(stderr, "pmilc-latency: sim backend: %s\n", err.c_str());
    return 1;
  }
  pmilc::supervisor::Supervisor sup(cfg.supervisor);

  std::unique_ptr<pmilc::telemetry::Publisher> pub;
  const std::string url = lcm_url.empty() ? cfg.telemetry.url : lcm_url;
  if (!no_telemetry) {
    try {
      pmilc::telemetry::PublisherConfig pc;
      pc.url = url;
      pc.channel_prefix = cfg.telemetry.channel_prefix;
      pc.decimation = cfg.telemetry.decimation;
      pc.ring_capacity = cfg.telemetry.ring_capacity;
      pub = std::make_unique<pmilc::telemetry::Publisher>(pc);
      pub->start();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pmilc-latency: telemetry: %s\n", e.what());
      return 2;
    }
  }
  // Subscriber: its own LCM instance (own socket), handling in its own thread.
  std::atomic<bool> sub_run{true};
  std::atomic<std::uint64_t> received{0};
  std::thread sub_thread;
  std::unique_ptr<lcm::LCM> sub_lcm;
  if (subscriber && pub) {
    sub_lcm = std::make_unique<lcm::LCM>(url);
    if (!sub_lcm->good()) {
      std::fprintf(stderr, "pmilc-latency: subscriber: cannot open %s\n", url.c_str());
      return 2;
    }
    sub_lcm->subscribeFunction(cfg.telemetry.channel_prefix + "STATE",
                               +[](const lcm::ReceiveBuffer*, const std::string&, std::atomic<std::uint64_t>* n) {
                                 n->fetch_add(1, std::memory_order_relaxed);
                               },
                               &received);
    sub_thread = std::thread([&] {
      while (sub_run.load(std::memory_order_relaxed)) (void)sub_lcm->handleTimeout(50);
    });
  }

  const std::int64_t period_ns = s.period_ns();
  const auto capacity = static_cast<std::size_t>(duration_s * 1e9 / static_cast<double>(period_ns)) + 1000;
  pmilc::latency::TickSamples samples(capacity, period_ns, &backend);

  pmilc::daemon::LoopSetup ls;
  ls.backend = &backend;
  ls.law = law.get();
  ls.estimator = est.get();
  ls.truth = &sim;
  ls.supervisor = &sup;
  ls.publisher = pub.get();
  ls.reference = s.sampled_reference();
  ls.p0_Pa = s.plant.P0_Pa;
  ls.period_ns = period_ns;
  ls.ks1_m = s.constraints.ks1_m;
  ls.ks2_mps = s.constraints.ks2_mps;
  ls.kb1_m = s.controller.barrier.kb1_m;
  ls.kb2_mps = s.controller.barrier.kb2_mps;
  ls.kappa1 = s.controller.barrier.kappa1;
  ls.realtime_requested = priority > 0 || cpu >= 0 || mlock;
  ls.realtime.lock_memory = mlock;
  ls.realtime.priority = priority;
  ls.realtime.cpu = cpu;
  ls.realtime.policy = pmilc::runtime::RealtimePolicy::enforce;
  ls.probe = &pmilc::latency::probe;
  ls.probe_ctx = &samples;

  std::printf("pmilc-latency: %s, law %s, period %.0f us, %.1f s, priority %d, cpu %d, mlock %s, cpu_dma_latency %s, telemetry %s%s\n",
              config_path.c_str(), std::string(pmilc::core::to_string(s.controller.kind)).c_str(), 1e-3 * double(period_ns),
              duration_s, priority, cpu, mlock ? "on" : "off", dma_zero ? "0" : "default", pub ? url.c_str() : "off",
              sub_lcm ? " + subscriber" : "");
  std::unique_ptr<pmilc::daemon::ControlLoop> loop;
  try {
    loop = std::make_unique<pmilc::daemon::ControlLoop>(std::move(ls));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-latency: %s\n", e.what());
    return 2;
  }
  const double cpu0 = process_cpu_s();
  const auto wall0 = std::chrono::steady_clock::now();
  const pmilc::runtime::RealtimeReport rep = loop->start();
  for (const auto& g : rep.granted) std::printf("realtime: %s\n", g.c_str());
  for (const auto& r : rep.refusals) std::fprintf(stderr, "realtime: %s\n", r.c_str());
  if (!rep.ok) return 3;

  // Main thread: drain trial summaries (as the daemon's worker would) and sample RSS.
  struct RssPoint { double t_s; long kB; };
  std::vector<RssPoint> rss;
  const double checkpoints[] = {10, 60, 120, 300, 600, 1200, 1800, 3600};
  std::size_t next_cp = 0;
  pmilc::daemon::TrialStats ts;
  pmilc::daemon::EventSlot* ev = nullptr;
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    while (loop->pop_trial(ts)) {
    }
    // Trip events (the daemon's worker logs them): one line each, so a trip in a long run says why.
    while (loop->pop_event(ev)) {
      std::printf("trip: trial %lld, k %d, reason %s, %.1f s into the run\n", static_cast<long long>(ev->trial), ev->k,
                  std::string(pmilc::supervisor::to_string(static_cast<pmilc::supervisor::TripReason>(ev->reason))).c_str(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
      loop->release_event(ev);
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    while (next_cp < std::size(checkpoints) && t >= checkpoints[next_cp] && checkpoints[next_cp] < duration_s) {
      rss.push_back({checkpoints[next_cp], rss_kB()});
      ++next_cp;
    }
    if (t >= duration_s || loop->finished()) break;
  }
  rss.push_back({std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(), rss_kB()});
  loop->request_stop();
  loop->join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double cpu_used = process_cpu_s() - cpu0;
  if (pub) pub->stop();
  sub_run.store(false);
  if (sub_thread.joinable()) sub_thread.join();

  const std::size_t n = samples.n;
  std::vector<std::int64_t> lat(samples.lateness_ns.begin(), samples.lateness_ns.begin() + static_cast<long>(n));
  std::vector<std::int64_t> comp(samples.compute_ns.begin(), samples.compute_ns.begin() + static_cast<long>(n));
  const Stats L = stats_of(lat), C = stats_of(comp);
  const auto& rl = loop->run_lateness();
  const double rt_cpu = samples.rt_thread_cpu_s.load();
  const double rt_span = 1e-9 * double(samples.rt_cpu_stamp_ns.load());

  std::printf("ticks %llu (%zu kept), trials %lld, overruns %llu, trips %llu, wall %.2f s\n",
              static_cast<unsigned long long>(loop->ticks()), n, static_cast<long long>(loop->trials_done()),
              static_cast<unsigned long long>(loop->overruns()), static_cast<unsigned long long>(loop->trip_count()), wall);
  print_stats("wake-up lateness", L);
  std::printf("%-22s p50 %8.2f  p99 %8.2f  p99.9 %8.2f  max %8.2f  [us] (loop's own histogram, 1 us bins)\n", "  cross-check",
              1e-3 * double(rl.p50()), 1e-3 * double(rl.p99()), 1e-3 * double(rl.p999()), 1e-3 * double(rl.max()));
  print_stats("compute (wake->end)", C);
  std::printf("CPU (user+sys): process %.4f s per s of loop (all threads); RT thread %.4f s per s\n", cpu_used / wall,
              rt_span > 0 ? rt_cpu / rt_span : 0.0);
  if (pub)
    std::printf("telemetry: %llu states published, %llu dropped; subscriber received %llu\n",
                static_cast<unsigned long long>(pub->published_states()), static_cast<unsigned long long>(pub->drops()),
                static_cast<unsigned long long>(received.load()));
  std::printf("resident size:");
  for (const auto& p : rss) std::printf("  %.0f s: %ld kB", p.t_s, p.kB);
  std::printf("\n");
  if (!quiet_hist) {
    print_histogram("wake-up lateness", lat, 5000, 200000);
    print_histogram("compute", comp, 500, 50000);
  }
  if (!dump_path.empty()) {
    std::FILE* f = std::fopen(dump_path.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "pmilc-latency: cannot write %s\n", dump_path.c_str());
      return 1;
    }
    std::fputs("lateness_ns,compute_ns\n", f);
    for (std::size_t i = 0; i < n; ++i) std::fprintf(f, "%lld,%lld\n", static_cast<long long>(lat[i]), static_cast<long long>(comp[i]));
    std::fclose(f);
  }
  if (!json_path.empty()) {
    std::FILE* f = std::fopen(json_path.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "pmilc-latency: cannot write %s\n", json_path.c_str());
      return 1;
    }
    std::fprintf(f, "{\"benchmark\": \"pmilc-latency\", \"law\": \"%s\", \"period_ns\": %lld, \"duration_s\": %.3f, \"priority\": %d, "
                    "\"mlock\": %s, \"cpu_dma_latency_zero\": %s, \"telemetry\": %s, \"subscriber\": %s, \"ticks\": %llu, "
                    "\"kept\": %zu, \"trials\": %lld, \"overruns\": %llu, \"trips\": %llu, ",
                 std::string(pmilc::core::to_string(s.controller.kind)).c_str(), static_cast<long long>(period_ns), wall, priority,
                 mlock ? "true" : "false", dma_zero ? "true" : "false", pub ? "true" : "false", sub_lcm ? "true" : "false",
                 static_cast<unsigned long long>(loop->ticks()), n, static_cast<long long>(loop->trials_done()),
                 static_cast<unsigned long long>(loop->overruns()), static_cast<unsigned long long>(loop->trip_count()));
    json_stats(f, "lateness", L);
    std::fputs(", ", f);
    json_stats(f, "compute", C);
    std::fprintf(f, ", \"cpu_per_s\": %.6f, \"rt_thread_cpu_per_s\": %.6f, \"published\": %llu, \"dropped\": %llu, "
                    "\"received\": %llu, \"rss_kB\": [",
                 cpu_used / wall, rt_span > 0 ? rt_cpu / rt_span : 0.0,
                 static_cast<unsigned long long>(pub ? pub->published_states() : 0), static_cast<unsigned long long>(pub ? pub->drops() : 0),
                 static_cast<unsigned long long>(received.load()));
    for (std::size_t i = 0; i < rss.size(); ++i) std::fprintf(f, "%s[%.1f, %ld]", i ? ", " : "", rss[i].t_s, rss[i].kB);
    std::fputs("]}\n", f);
    std::fclose(f);
  }
  return 0;
}
