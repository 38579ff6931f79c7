// The I/O node over LCM: the valve setpoint is published on LcmChannels::setpoint
// (pmilc_io_setpoint_t), sensor samples and heartbeats are subscribed on ::sensor and
// ::heartbeat. Each message carries the CAN frame's raw signals; this transport turns
// them into frames (io_codec.hpp) so the backend's decode/sequence/staleness path is the
// same as on CAN. LCM has its own integrity check, so the frame CRC is computed here.
// RT path: publish encodes into a stack buffer (no lcm-cpp heap buffer). Receiving runs on
// a non-RT thread (lcm_handle allocates now and then inside liblcm/glib), which converts
// each message into a frame and pushes it into a lock-free SPSC ring that receive() pops;
// wait_readable() polls that ring in 50 µs sleeps.
#pragma once

#include <atomic>
#include <memory>
#include <thread>

#include "pmilc/runtime/spsc_ring.hpp"

#include "pmilc/hw/transport.hpp"

struct _lcm_recv_buf_t;
typedef struct _lcm_recv_buf_t lcm_recv_buf_t;
namespace lcm {
class LCM;
}  // namespace lcm
namespace pmilc_io {
class pmilc_io_sensor_t;
class pmilc_io_heartbeat_t;
}  // namespace pmilc_io

namespace pmilc::hw {

// Messages liblcm may queue per subscription before it drops (its default is 30): 1 s at 1 kHz. The
// daemon's command subscription uses the same (daemon/telemetry_worker.cpp; docs/lcm.md, issue 17).
inline constexpr int kLcmQueueCapacity = 1000;

class LcmTransport final : public FrameTransport {
 public:
  // Throws std::runtime_error with one line if the URL cannot be opened.
  explicit LcmTransport(const LcmChannels& ch);
  ~LcmTransport() override;
  LcmTransport(const LcmTransport&) = delete;
  LcmTransport& operator=(const LcmTransport&) = delete;

  [[nodiscard]] std::string_view kind() const noexcept override { return "lcm"; }
  bool receive(Frame& out, std::int64_t* rx_mono_ns) noexcept override;
  bool send(const Frame& f) noexcept override;
  bool wait_readable(std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] std::uint64_t link_errors() const noexcept override { return link_errors_.load(std::memory_order_relaxed); }
  [[nodiscard]] bool up() const noexcept override { return true; }


 private:
  static void c_on_sensor(const lcm_recv_buf_t* rb, const char* channel, void* self);
  static void c_on_heartbeat(const lcm_recv_buf_t* rb, const char* channel, void* self);
  void on_sensor(std::int64_t recv_utime, const pmilc_io::pmilc_io_sensor_t* m);
  void on_heartbeat(std::int64_t recv_utime, const pmilc_io::pmilc_io_heartbeat_t* m);
  struct RxItem {
    Frame frame;
    std::int64_t rx_mono_ns;
  };
  void push(const Frame& f, std::int64_t recv_utime) noexcept;
  void rx_loop() noexcept;
  LcmChannels ch_;
  std::unique_ptr<lcm::LCM> lcm_;
  runtime::SpscRing<RxItem> ring_{256};
  std::atomic<std::uint64_t> link_errors_{0};
  std::atomic<bool> stop_{false};
  std::thread rx_;
};

}  // namespace pmilc::hw
