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
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cli_parse.hpp"
#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/daemon/loop_setup.hpp"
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

struct Options {
  std::string config_path = "configs/default.toml", controller, lcm_url, json_path, dump_path;
  double duration_s = 10.0;
  int priority = 0, cpu = -1;
  bool mlock = false, no_telemetry = false, subscriber = false, quiet_hist = false, dma_zero = false;
};

// Parses the command line; a return value is the exit code (help, or a bad flag).
std::optional<int> parse_options(int argc, char** argv, Options& o) {
  CLI::App app{"pmilc-latency: the daemon's RT loop on the sim backend for a given time; prints wake-up lateness,\n"
               "compute time, overruns, CPU use and resident size."};
  app.add_option("--config", o.config_path, "daemon config (TOML), default configs/default.toml");
  app.add_option("--controller", o.controller, "override controller.kind")
      ->check(CLI::IsMember({"rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"}));
  app.add_option("--duration", o.duration_s, "seconds to run (default 10)")->check(CLI::Range(0.1, 86400.0));
  app.add_option("--priority", o.priority, "SCHED_FIFO priority 1..90 for the loop thread (0: normal scheduling)")
      ->check(CLI::Range(0, 90));
  app.add_option("--cpu", o.cpu, "pin the loop thread to this CPU (-1: no pinning)");
  app.add_flag("--mlock", o.mlock, "mlockall(MCL_CURRENT|MCL_FUTURE)");
  app.add_flag("--cpu-dma-latency-zero", o.dma_zero,
               "hold /dev/cpu_dma_latency at 0 while running (no deep C-states; what cyclictest does by default)");
  app.add_option("--lcm-url", o.lcm_url, "telemetry LCM URL (default: [telemetry] url of the config)");
  app.add_flag("--no-telemetry", o.no_telemetry, "do not publish per-tick telemetry");
  app.add_flag("--subscriber", o.subscriber, "attach a PMILC_STATE subscriber (own LCM instance, own thread)");
  app.add_option("--json", o.json_path, "write the figures as JSON to FILE");
  app.add_option("--dump", o.dump_path, "write every kept tick's lateness_ns,compute_ns to FILE (CSV)");
  app.add_flag("--no-histogram", o.quiet_hist, "print the figures only");
  return pmilc::apps::parse_cli(app, argc, argv, "pmilc-latency");
}

// The PMILC_STATE subscriber: its own LCM instance (own socket), handling in its own thread.
struct Subscriber {
  std::atomic<bool> run{true};
  std::atomic<std::uint64_t> received{0};
  std::unique_ptr<lcm::LCM> lcm;
  std::thread thread;
  bool start(const std::string& url, const std::string& channel) {
    lcm = std::make_unique<lcm::LCM>(url);
    if (!lcm->good()) return false;
    lcm->subscribeFunction(channel,
                           +[](const lcm::ReceiveBuffer*, const std::string&, std::atomic<std::uint64_t>* n) {
                             n->fetch_add(1, std::memory_order_relaxed);
                           },
                           &received);
    thread = std::thread([this] {
      while (run.load(std::memory_order_relaxed)) (void)lcm->handleTimeout(50);
    });
    return true;
  }
  void stop() {
    run.store(false);
    if (thread.joinable()) thread.join();
  }
};

struct RssPoint {
  double t_s;
  long kB;
};

// Main thread while the loop runs: drain trial summaries (as the daemon's worker would), print trip
// events, sample the resident size at the checkpoints; returns the RSS points.
std::vector<RssPoint> watch(pmilc::daemon::ControlLoop& loop, double duration_s,
                            std::chrono::steady_clock::time_point wall0) {
  std::vector<RssPoint> rss;
  const double checkpoints[] = {10, 60, 120, 300, 600, 1200, 1800, 3600};
  std::size_t next_cp = 0;
  pmilc::daemon::TrialStats ts;
  pmilc::daemon::EventSlot* ev = nullptr;
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    while (loop.pop_trial(ts)) {
    }
    // Trip events (the daemon's worker logs them): one line each, so a trip in a long run says why.
    while (loop.pop_event(ev)) {
      std::printf("trip: trial %lld, k %d, reason %s, %.1f s into the run\n", static_cast<long long>(ev->trial), ev->k,
                  std::string(pmilc::supervisor::to_string(static_cast<pmilc::supervisor::TripReason>(ev->reason))).c_str(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
      loop.release_event(ev);
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    while (next_cp < std::size(checkpoints) && t >= checkpoints[next_cp] && checkpoints[next_cp] < duration_s) {
      rss.push_back({checkpoints[next_cp], rss_kB()});
      ++next_cp;
    }
    if (t >= duration_s || loop.finished()) break;
  }
  rss.push_back({std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(), rss_kB()});
  return rss;
}

// What the run measured, for the report and the JSON.
struct Figures {
  std::vector<std::int64_t> lat, comp;
  Stats L, C;
  double wall = 0.0, cpu_used = 0.0, rt_cpu = 0.0, rt_span = 0.0;
  std::vector<RssPoint> rss;
  std::uint64_t published = 0, dropped = 0, received = 0;
};

void print_report(const Options& o, const pmilc::daemon::ControlLoop& loop, const Figures& f, bool telemetry) {
  std::printf("ticks %llu (%zu kept), trials %lld, overruns %llu, trips %llu, wall %.2f s\n",
              static_cast<unsigned long long>(loop.ticks()), f.lat.size(), static_cast<long long>(loop.trials_done()),
              static_cast<unsigned long long>(loop.overruns()), static_cast<unsigned long long>(loop.trip_count()), f.wall);
  print_stats("wake-up lateness", f.L);
  const auto& rl = loop.run_lateness();
  std::printf("%-22s p50 %8.2f  p99 %8.2f  p99.9 %8.2f  max %8.2f  [us] (loop's own histogram, 1 us bins)\n", "  cross-check",
              1e-3 * double(rl.p50()), 1e-3 * double(rl.p99()), 1e-3 * double(rl.p999()), 1e-3 * double(rl.max()));
  print_stats("compute (wake->end)", f.C);
  std::printf("CPU (user+sys): process %.4f s per s of loop (all threads); RT thread %.4f s per s\n", f.cpu_used / f.wall,
              f.rt_span > 0 ? f.rt_cpu / f.rt_span : 0.0);
  if (telemetry)
    std::printf("telemetry: %llu states published, %llu dropped; subscriber received %llu\n",
                static_cast<unsigned long long>(f.published), static_cast<unsigned long long>(f.dropped),
                static_cast<unsigned long long>(f.received));
  std::printf("resident size:");
  for (const auto& p : f.rss) std::printf("  %.0f s: %ld kB", p.t_s, p.kB);
  std::printf("\n");
  if (!o.quiet_hist) {
    print_histogram("wake-up lateness", f.lat, 5000, 200000);
    print_histogram("compute", f.comp, 500, 50000);
  }
}

bool write_dump(const std::string& path, const Figures& f) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (!out) return false;
  std::fputs("lateness_ns,compute_ns\n", out);
  for (std::size_t i = 0; i < f.lat.size(); ++i)
    std::fprintf(out, "%lld,%lld\n", static_cast<long long>(f.lat[i]), static_cast<long long>(f.comp[i]));
  std::fclose(out);
  return true;
}

bool write_json(const std::string& path, const Options& o, const std::string& law, std::int64_t period_ns,
                const pmilc::daemon::ControlLoop& loop, const Figures& f, bool telemetry, bool subscriber) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (!out) return false;
  std::fprintf(out, "{\"benchmark\": \"pmilc-latency\", \"law\": \"%s\", \"period_ns\": %lld, \"duration_s\": %.3f, \"priority\": %d, "
                    "\"mlock\": %s, \"cpu_dma_latency_zero\": %s, \"telemetry\": %s, \"subscriber\": %s, \"ticks\": %llu, "
                    "\"kept\": %zu, \"trials\": %lld, \"overruns\": %llu, \"trips\": %llu, ",
               law.c_str(), static_cast<long long>(period_ns), f.wall, o.priority, o.mlock ? "true" : "false",
               o.dma_zero ? "true" : "false", telemetry ? "true" : "false", subscriber ? "true" : "false",
               static_cast<unsigned long long>(loop.ticks()), f.lat.size(), static_cast<long long>(loop.trials_done()),
               static_cast<unsigned long long>(loop.overruns()), static_cast<unsigned long long>(loop.trip_count()));
  json_stats(out, "lateness", f.L);
  std::fputs(", ", out);
  json_stats(out, "compute", f.C);
  std::fprintf(out, ", \"cpu_per_s\": %.6f, \"rt_thread_cpu_per_s\": %.6f, \"published\": %llu, \"dropped\": %llu, "
                    "\"received\": %llu, \"rss_kB\": [",
               f.cpu_used / f.wall, f.rt_span > 0 ? f.rt_cpu / f.rt_span : 0.0, static_cast<unsigned long long>(f.published),
               static_cast<unsigned long long>(f.dropped), static_cast<unsigned long long>(f.received));
  for (std::size_t i = 0; i < f.rss.size(); ++i) std::fprintf(out, "%s[%.1f, %ld]", i ? ", " : "", f.rss[i].t_s, f.rss[i].kB);
  std::fputs("]}\n", out);
  std::fclose(out);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const auto rc = parse_options(argc, argv, o)) return *rc;
  // PM QoS request: stays in force while the fd is open (closed at exit).
  if (o.dma_zero) {
    const int fd = open("/dev/cpu_dma_latency", O_WRONLY);
    const std::int32_t zero = 0;
    if (fd < 0 || write(fd, &zero, sizeof zero) != static_cast<ssize_t>(sizeof zero)) {
      std::fprintf(stderr, "pmilc-latency: cannot hold /dev/cpu_dma_latency at 0 (needs root)\n");
      return 3;
    }
  }
  pmilc::daemon::DaemonConfig cfg;
  std::unique_ptr<pmilc::core::Controller> law;
  try {
    cfg = pmilc::daemon::load_daemon_config(o.config_path);
    for (const std::string& n : cfg.scenario.notices) std::fprintf(stderr, "%s\n", n.c_str());
    if (!o.controller.empty()) cfg.scenario.controller.kind = pmilc::config::parse_controller_kind(o.controller);
    law = pmilc::laws::make_controller(cfg.scenario);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-latency: %s\n", e.what());
    return 2;
  }
  const pmilc::config::Scenario& s = cfg.scenario;
  pmilc::sim::SimBackend sim(pmilc::study::make_sim_settings(s));
  std::unique_ptr<pmilc::core::VelocityEstimator> est;
  try {
    est = pmilc::laws::make_estimator(s, &sim);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-latency: %s\n", e.what());
    return 2;
  }
  pmilc::latency::TimedBackend backend(sim);
  std::string err;
  if (!backend.configure(&err) || !backend.activate(&err)) {
    std::fprintf(stderr, "pmilc-latency: sim backend: %s\n", err.c_str());
    return 1;
  }
  pmilc::supervisor::Supervisor sup(cfg.supervisor);

  std::unique_ptr<pmilc::telemetry::Publisher> pub;
  const std::string url = o.lcm_url.empty() ? cfg.telemetry.url : o.lcm_url;
  if (!o.no_telemetry) {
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
  Subscriber sub;
  const bool subscribed = o.subscriber && pub;
  if (subscribed && !sub.start(url, cfg.telemetry.channel_prefix + "STATE")) {
    std::fprintf(stderr, "pmilc-latency: subscriber: cannot open %s\n", url.c_str());
    return 2;
  }

  const std::int64_t period_ns = s.period_ns();
  const auto capacity = static_cast<std::size_t>(o.duration_s * 1e9 / static_cast<double>(period_ns)) + 1000;
  pmilc::latency::TickSamples samples(capacity, period_ns, &backend);
  // The daemon's own set-up of the loop (sim backend: one estimator period per tick), then this tool's
  // realtime flags and its timing probe; no trial limit (it runs for --duration).
  pmilc::daemon::LoopSetup ls =
      pmilc::daemon::make_loop_setup(cfg, pmilc::daemon::LoopParts{&backend, law.get(), est.get(), &sup, pub.get(), true});
  ls.max_trials = 0;
  ls.realtime_requested = o.priority > 0 || o.cpu >= 0 || o.mlock;
  ls.realtime.lock_memory = o.mlock;
  ls.realtime.priority = o.priority;
  ls.realtime.cpu = o.cpu;
  ls.realtime.policy = pmilc::runtime::RealtimePolicy::enforce;
  ls.realtime.cpu_dma_latency_zero = false;  // --cpu-dma-latency-zero holds it here, for the whole process
  ls.probe = &pmilc::latency::probe;
  ls.probe_ctx = &samples;

  const std::string law_name(pmilc::core::to_string(s.controller.kind));
  std::printf("pmilc-latency: %s, law %s, period %.0f us, %.1f s, priority %d, cpu %d, mlock %s, cpu_dma_latency %s, telemetry %s%s\n",
              o.config_path.c_str(), law_name.c_str(), 1e-3 * double(period_ns), o.duration_s, o.priority, o.cpu,
              o.mlock ? "on" : "off", o.dma_zero ? "0" : "default", pub ? url.c_str() : "off", subscribed ? " + subscriber" : "");
  std::unique_ptr<pmilc::daemon::ControlLoop> loop;
  try {
    loop = std::make_unique<pmilc::daemon::ControlLoop>(std::move(ls));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-latency: %s\n", e.what());
    return 2;
  }
  Figures f;
  const double cpu0 = process_cpu_s();
  const auto wall0 = std::chrono::steady_clock::now();
  const pmilc::runtime::RealtimeReport rep = loop->start();
  for (const auto& g : rep.granted) std::printf("realtime: %s\n", g.c_str());
  for (const auto& r : rep.refusals) std::fprintf(stderr, "realtime: %s\n", r.c_str());
  if (!rep.ok) return 3;
  f.rss = watch(*loop, o.duration_s, wall0);
  loop->request_stop();
  loop->join();
  f.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  f.cpu_used = process_cpu_s() - cpu0;
  if (pub) pub->stop();
  sub.stop();

  const std::size_t n = samples.n;
  f.lat.assign(samples.lateness_ns.begin(), samples.lateness_ns.begin() + static_cast<long>(n));
  f.comp.assign(samples.compute_ns.begin(), samples.compute_ns.begin() + static_cast<long>(n));
  f.L = stats_of(f.lat);
  f.C = stats_of(f.comp);
  f.rt_cpu = samples.rt_thread_cpu_s.load();
  f.rt_span = 1e-9 * double(samples.rt_cpu_stamp_ns.load());
  f.published = pub ? pub->published_states() : 0;
  f.dropped = pub ? pub->drops() : 0;
  f.received = sub.received.load();
  print_report(o, *loop, f, pub != nullptr);
  if (!o.dump_path.empty() && !write_dump(o.dump_path, f)) {
    std::fprintf(stderr, "pmilc-latency: cannot write %s\n", o.dump_path.c_str());
    return 1;
  }
  if (!o.json_path.empty() && !write_json(o.json_path, o, law_name, period_ns, *loop, f, pub != nullptr, subscribed)) {
    std::fprintf(stderr, "pmilc-latency: cannot write %s\n", o.json_path.c_str());
    return 1;
  }
  return 0;
}
