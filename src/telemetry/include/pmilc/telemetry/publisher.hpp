// Telemetry publisher: the RT loop calls offer() (decimation + SPSC try_push, never
// blocks, drops are counted); a non-RT thread drains the ring and publishes
// pmilc_state_t on <prefix>STATE. Trial summaries, events and buffers are
// published directly from non-RT code.
#pragma once

#include <atomic>
#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include "pmilc/runtime/spsc_ring.hpp"
#include "pmilc/runtime/tick_record.hpp"
#include "pmilc_lcm/pmilc_buffers_t.hpp"
#include "pmilc_lcm/pmilc_event_t.hpp"
#include "pmilc_lcm/pmilc_trial_t.hpp"

namespace pmilc::telemetry {

// Host-local by default: ttl=0 keeps multicast on this machine (issue 7 threat model).
inline constexpr std::string_view kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

struct PublisherConfig {
  std::string url{kDefaultLcmUrl};
  std::string channel_prefix = "PMILC_";  // channels PMILC_STATE, PMILC_TRIAL, PMILC_EVENT, PMILC_BUFFERS
  std::uint32_t decimation = 1;           // publish every n-th offered tick (≥ 1)
  std::size_t ring_capacity = 4096;       // power of two; 4 s of 1 kHz ticks
  std::int64_t idle_sleep_ns = 1'000'000; // publisher thread's poll period when the ring is empty
};

class Publisher {
 public:
  // Throws std::runtime_error (one line) if the LCM URL cannot be opened, or
  // std::invalid_argument for a bad config.
  explicit Publisher(const PublisherConfig& cfg);
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // --- RT side (exactly one producer thread) ---------------------------------
  // True if queued or decimated away; false if dropped (ring full).
  bool offer(const runtime::TickRecord& r) noexcept;

  // --- non-RT side -----------------------------------------------------------
  void start();          // spawns the draining thread
  void stop() noexcept;  // joins it after a final drain
  std::size_t drain();   // publishes everything queued now (call it yourself if not started)
  void publish_trial(const pmilc_lcm::pmilc_trial_t& m);
  void publish_event(const pmilc_lcm::pmilc_event_t& m);
  void publish_buffers(const pmilc_lcm::pmilc_buffers_t& m);

  [[nodiscard]] std::uint64_t drops() const noexcept { return drops_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t published_states() const noexcept { return published_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::string channel(std::string_view suffix) const { return cfg_.channel_prefix + std::string(suffix); }
  [[nodiscard]] const PublisherConfig& config() const noexcept { return cfg_; }
  // For subscriptions on the same LCM instance (e.g. the command channel).
  [[nodiscard]] lcm::LCM& lcm() noexcept { return *lcm_; }

 private:
  void run();
  template <typename M>
  void publish_locked(const std::string& ch, const M& m);

  PublisherConfig cfg_;
  std::unique_ptr<lcm::LCM> lcm_;
  runtime::SpscRing<runtime::TickRecord> ring_;
  std::uint32_t decimation_count_ = 0;  // RT side only
  std::atomic<std::uint64_t> drops_{0};
  std::atomic<std::uint64_t> published_{0};
  std::atomic<bool> running_{false};
  std::mutex publish_mutex_;  // non-RT publishers share one LCM instance
  std::mutex drain_mutex_;    // the ring has one consumer at a time
  std::thread thread_;
  std::string state_channel_;
};

}  // namespace pmilc::telemetry
