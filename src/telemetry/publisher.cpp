#include "pmilc/telemetry/publisher.hpp"

#include <pthread.h>

#include <ctime>
#include <stdexcept>

#include "pmilc/telemetry/convert.hpp"

namespace pmilc::telemetry {

Publisher::Publisher(const PublisherConfig& cfg) : cfg_(cfg), ring_(cfg.ring_capacity) {
  if (cfg.decimation < 1) throw std::invalid_argument("telemetry: decimation must be >= 1, got 0");
  if (cfg.channel_prefix.find_first_of(" \t\n") != std::string::npos)
    throw std::invalid_argument("telemetry: channel prefix must not contain whitespace: '" + cfg.channel_prefix + "'");
  lcm_ = std::make_unique<lcm::LCM>(cfg.url);
  if (!lcm_->good()) throw std::runtime_error("telemetry: cannot open LCM URL " + cfg.url);
  state_channel_ = channel("STATE");
}

Publisher::~Publisher() { stop(); }

bool Publisher::offer(const runtime::TickRecord& r) noexcept {
  const bool due = decimation_count_ == 0;
  decimation_count_ = decimation_count_ + 1 == cfg_.decimation ? 0 : decimation_count_ + 1;
  if (!due) return true;
  if (ring_.try_push(r)) return true;
  drops_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

template <typename M>
void Publisher::publish_locked(const std::string& ch, const M& m) {
  std::lock_guard<std::mutex> lock(publish_mutex_);
  lcm_->publish(ch, &m);
}

std::size_t Publisher::drain() {
  std::lock_guard<std::mutex> lock(drain_mutex_);
  std::size_t n = 0;
  runtime::TickRecord r;
  while (ring_.try_pop(r)) {
    const pmilc_lcm::pmilc_state_t m = to_lcm(r);
    publish_locked(state_channel_, m);
    ++n;
  }
  published_.fetch_add(n, std::memory_order_relaxed);
  return n;
}

void Publisher::publish_trial(const pmilc_lcm::pmilc_trial_t& m) { publish_locked(channel("TRIAL"), m); }
void Publisher::publish_event(const pmilc_lcm::pmilc_event_t& m) { publish_locked(channel("EVENT"), m); }
void Publisher::publish_buffers(const pmilc_lcm::pmilc_buffers_t& m) { publish_locked(channel("BUFFERS"), m); }

void Publisher::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-publish");  // ps -L / /proc/PID/task/*/comm: which thread is which
    run();
  });
}

void Publisher::stop() noexcept {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
  try {
    (void)drain();
  } catch (...) {  // publishing must not throw out of a destructor
  }
}

void Publisher::run() {
  const timespec idle{static_cast<time_t>(cfg_.idle_sleep_ns / 1'000'000'000),
                      static_cast<long>(cfg_.idle_sleep_ns % 1'000'000'000)};
  while (running_.load(std::memory_order_acquire)) {
    if (drain() == 0) nanosleep(&idle, nullptr);
  }
}

}  // namespace pmilc::telemetry
