// The I/O node over LCM: the valve setpoint is published on LcmChannels::setpoint
// (pmilc_io_setpoint_t), sensor samples and heartbeats are subscribed on ::sensor and
// ::heartbeat. Each message carries the CAN frame's raw signals; this transport turns
// them into frames (io_codec.hpp) so the backend's decode/sequence/staleness path is the
// same as on CAN. LCM has its own integrity check, so the frame CRC is computed here.
// RT path: publish encodes into a stack buffer (no lcm-cpp heap buffer); receive calls
// lcm_handle_timeout(0) into a fixed 64-frame ring.
#pragma once

#include <array>
#include <memory>

#include "pmilc/hw/transport.hpp"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm
namespace pmilc_io {
class pmilc_io_sensor_t;
class pmilc_io_heartbeat_t;
}  // namespace pmilc_io

namespace pmilc::hw {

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
  [[nodiscard]] std::uint64_t link_errors() const noexcept override { return link_errors_; }
  [[nodiscard]] bool up() const noexcept override { return true; }

  // Subscription callbacks (public for lcm-cpp's method-handler binding).
  void on_sensor(const lcm::ReceiveBuffer* rb, const std::string& ch, const pmilc_io::pmilc_io_sensor_t* m);
  void on_heartbeat(const lcm::ReceiveBuffer* rb, const std::string& ch, const pmilc_io::pmilc_io_heartbeat_t* m);

 private:
  void push(const Frame& f, std::int64_t recv_utime) noexcept;
  LcmChannels ch_;
  std::unique_ptr<lcm::LCM> lcm_;
  static constexpr std::size_t kRing = 64;
  std::array<Frame, kRing> ring_{};
  std::array<std::int64_t, kRing> ring_rx_ns_{};  // CLOCK_MONOTONIC receive times
  std::size_t head_ = 0, size_ = 0;
  std::uint64_t link_errors_ = 0;
};

}  // namespace pmilc::hw
