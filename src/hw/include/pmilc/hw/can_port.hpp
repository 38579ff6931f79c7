// The CAN port: one non-blocking socket carrying struct can_frame, either a raw AF_CAN
// socket on a named interface (kernel receive filter set to the node's IDs) or an
// AF_UNIX SOCK_SEQPACKET connection to the rig emulator (python can_unix.py). After
// open, the read/write/poll path is the same code for both.
#pragma once

#include <cstdint>
#include <string>

#include "pmilc/hw/transport.hpp"

namespace pmilc::hw {

class CanPort final : public FrameTransport {
 public:
  enum class Kind { socketcan, unix_seqpacket };
  // Throw std::runtime_error with one line (e.g. the kernel has no AF_CAN, no such interface).
  [[nodiscard]] static std::unique_ptr<CanPort> open_socketcan(const std::string& ifname);
  // cancel: when set, the retry loop gives up (throws "stopped during the connect wait").
  [[nodiscard]] static std::unique_ptr<CanPort> open_unix(const std::string& path, double connect_timeout_s,
                                                          const std::atomic<bool>* cancel = nullptr);
  ~CanPort() override;
  CanPort(const CanPort&) = delete;
  CanPort& operator=(const CanPort&) = delete;

  [[nodiscard]] std::string_view kind() const noexcept override {
    return kind_ == Kind::socketcan ? "socketcan" : "unix";
  }
  bool receive(Frame& out, std::int64_t* rx_mono_ns) noexcept override;
  bool send(const Frame& f) noexcept override;
  bool wait_readable(std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] std::uint64_t link_errors() const noexcept override { return link_errors_; }
  [[nodiscard]] bool up() const noexcept override { return fd_ >= 0; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  CanPort(int fd, Kind k) noexcept : fd_(fd), kind_(k) {}
  void close_fd() noexcept;
  int fd_ = -1;
  Kind kind_;
  std::uint64_t link_errors_ = 0;
};

}  // namespace pmilc::hw
