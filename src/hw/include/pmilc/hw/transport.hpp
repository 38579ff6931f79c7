// A link that moves raw I/O-node frames (io_codec.hpp) between the host and the node.
// Implementations: CanPort (SocketCAN raw socket or AF_UNIX seqpacket carrying struct
// can_frame, can_port.hpp) and LcmTransport (lcm_transport.hpp). The backend decodes.
// receive()/send()/wait_readable() are RT-path calls: non-blocking (wait_readable blocks
// at most its timeout), noexcept, no allocation (CanPort; see LcmTransport for LCM).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "pmilc/hw/io_codec.hpp"

namespace pmilc::hw {

class FrameTransport {
 public:
  virtual ~FrameTransport() = default;
  [[nodiscard]] virtual std::string_view kind() const noexcept = 0;
  // One waiting frame (true), or nothing waiting / link down (false). Never blocks.
  // *rx_mono_ns: CLOCK_MONOTONIC time the frame was received (kernel timestamp where the
  // link has one), or 0 if unknown (the caller then stamps it itself).
  virtual bool receive(Frame& out, std::int64_t* rx_mono_ns) noexcept = 0;
  // Queue one frame for sending; false if it could not be queued (counted by the caller).
  virtual bool send(const Frame& f) noexcept = 0;
  // Block up to timeout_ns [ns] until a frame may be received; true if one may be.
  virtual bool wait_readable(std::int64_t timeout_ns) noexcept = 0;
  // Link-level frames dropped before decoding (wrong datagram size, EFF/RTR/error frames,
  // LCM messages that do not fit the protocol's fields).
  [[nodiscard]] virtual std::uint64_t link_errors() const noexcept = 0;
  // False once the peer has gone (unix link closed); SocketCAN and LCM stay up.
  [[nodiscard]] virtual bool up() const noexcept = 0;
};

struct LcmChannels {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string setpoint = "PMILC_IO_SETPOINT";    // host → node (pmilc_io_setpoint_t)
  std::string sensor = "PMILC_IO_SENSOR";        // node → host (pmilc_io_sensor_t)
  std::string heartbeat = "PMILC_IO_HEARTBEAT";  // node → host (pmilc_io_heartbeat_t)
};

struct TransportSettings {
  // "socketcan:<ifname>" | "unix:<path>" | "lcm"
  std::string link = "unix:/tmp/pmilc-rig.sock";
  double connect_timeout_s = 5.0;  // unix: retry connecting this long (the emulator listens)
  LcmChannels lcm{};
  std::string capture_path;  // non-empty: every frame sent/received is logged there (candump .log, can_capture.hpp)
  // Set (e.g. by SIGTERM): the connect wait and configure()'s wait for the first sample give up at once
  // (issue 19 item 9: a stop during the connect wait never enables the valve). nullptr: not interruptible.
  const std::atomic<bool>* cancel = nullptr;
};

// Opens the link; throws std::runtime_error with one line (configure time).
[[nodiscard]] std::unique_ptr<FrameTransport> open_transport(const TransportSettings& s);

}  // namespace pmilc::hw
