// Re-opens a unix link after its peer went away (the emulator was killed or restarted), off the RT
// thread, with back-off (issue 19 item 15). The RT thread only exchanges pointers: request() when the
// link is down, take() a new transport when one is ready, retire() the dead one, which this thread
// deletes. SocketCAN and LCM links stay up (FrameTransport::up()) and never need one.
// While the link is down the backend reports kNodeFault and the sample ages: the supervisor trips
// and stays latched after the reconnect until an operator reset finds the cause cleared.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "pmilc/hw/transport.hpp"

namespace pmilc::hw {

class Relinker {
 public:
  static constexpr std::int64_t kFirstBackoffNs = 50'000'000;   // 50 ms after the loss, then ×2 …
  static constexpr std::int64_t kMaxBackoffNs = 1'000'000'000;  // … up to 1 s between attempts

  explicit Relinker(TransportSettings s);  // starts the thread (idle until request())
  ~Relinker();                              // stops it; deletes what it still holds
  Relinker(const Relinker&) = delete;
  Relinker& operator=(const Relinker&) = delete;

  void request() noexcept { wanted_.store(true, std::memory_order_release); }  // RT: the link is down
  [[nodiscard]] FrameTransport* take() noexcept { return ready_.exchange(nullptr, std::memory_order_acq_rel); }  // RT
  void retire(FrameTransport* dead) noexcept { retired_.store(dead, std::memory_order_release); }          // RT
  [[nodiscard]] std::uint64_t reconnects() const noexcept { return reconnects_.load(std::memory_order_relaxed); }

 private:
  void run();
  TransportSettings s_;
  std::atomic<bool> wanted_{false}, stop_{false};
  std::atomic<FrameTransport*> ready_{nullptr}, retired_{nullptr};
  std::atomic<std::uint64_t> reconnects_{0};
  std::mutex m_;  // only for the sleep below (never taken by the RT thread)
  std::condition_variable cv_;
  std::thread thread_;
};

}  // namespace pmilc::hw
