// Test helper: publishes COUNT per-tick states at ~1 kHz and one trial summary on
// the given LCM URL through the real Publisher (ring + background thread).
// Usage: pmilc_telemetry_publish_demo URL COUNT
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "pmilc/telemetry/publisher.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s URL COUNT\n", argv[0]);
    return 2;
  }
  pmilc::telemetry::PublisherConfig cfg;
  cfg.url = argv[1];
  const int count = std::atoi(argv[2]);
  try {
    pmilc::telemetry::Publisher pub(cfg);
    pub.start();
    for (int k = 0; k < count; ++k) {
      pmilc::runtime::TickRecord r;
      r.trial = 1;
      r.k = k;
      r.u = 10.0 * k;
      r.utime_us = k * 1000;
      (void)pub.offer(r);
      std::this_thread::sleep_for(std::chrono::microseconds(1000));
    }
    pub.stop();
    pmilc_lcm::pmilc_trial_t t{};
    t.trial = 1;
    t.n = count;
    t.max_abs_z1 = 0.0042;
    t.telemetry_drops = static_cast<std::int64_t>(pub.drops());
    pub.publish_trial(t);
    std::printf("published %llu states, %llu drops\n", static_cast<unsigned long long>(pub.published_states()),
                static_cast<unsigned long long>(pub.drops()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
