#include "pmilc/hw/can_port.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace pmilc::hw {
namespace {

[[noreturn]] void fail(const std::string& what, int err) {
  throw std::runtime_error("hw: " + what + ": " + std::strerror(err));
}

// Software filter (the same IDs as the kernel filter of SocketCAN): what the host accepts.
bool node_id(canid_t id) noexcept { return id == kSensorId || id == kHeartbeatId; }

// The kernel's receive timestamp (SO_TIMESTAMPNS, CLOCK_REALTIME) as CLOCK_MONOTONIC [ns]; 0 if absent.
std::int64_t kernel_stamp_to_mono(msghdr& msg) noexcept {
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
    timespec k{}, rt{}, mo{};
    std::memcpy(&k, CMSG_DATA(c), sizeof k);
    clock_gettime(CLOCK_REALTIME, &rt);
    clock_gettime(CLOCK_MONOTONIC, &mo);
    const std::int64_t age = (static_cast<std::int64_t>(rt.tv_sec) - k.tv_sec) * 1'000'000'000 + (rt.tv_nsec - k.tv_nsec);
    return static_cast<std::int64_t>(mo.tv_sec) * 1'000'000'000 + mo.tv_nsec - age;
  }
  return 0;
}

void enable_timestamps(int fd) noexcept {
  const int on = 1;
  (void)::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);  // best effort: else the backend stamps
}

}  // namespace

std::unique_ptr<CanPort> CanPort::open_socketcan(const std::string& ifname) {
  if (ifname.empty() || ifname.size() >= IFNAMSIZ) throw std::runtime_error("hw: socketcan: bad interface name \"" + ifname + "\"");
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) fail("socketcan:" + ifname + ": socket(PF_CAN, SOCK_RAW, CAN_RAW) (does the kernel have CAN?)", errno);
  std::unique_ptr<CanPort> port(new CanPort(fd, Kind::socketcan));
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) fail("socketcan:" + ifname + ": no such CAN interface", errno);
  // Kernel receive filter: only the node's sensor and heartbeat frames (standard IDs, no RTR).
  const can_filter filters[2] = {
      {kSensorId, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG},
      {kHeartbeatId, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG},
  };
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, sizeof filters) < 0)
    fail("socketcan:" + ifname + ": CAN_RAW_FILTER", errno);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) fail("socketcan:" + ifname + ": bind", errno);
  enable_timestamps(fd);
  return port;
}

std::unique_ptr<CanPort> CanPort::open_unix(const std::string& path, double connect_timeout_s,
                                            const std::atomic<bool>* cancel) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr.sun_path) throw std::runtime_error("hw: unix: bad socket path \"" + path + "\"");
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(connect_timeout_s);
  for (;;) {
    // Connect blocking (a seqpacket connect to a listener completes at once), then go non-blocking.
    const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (fd < 0) fail("unix:" + path + ": socket", errno);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
      std::unique_ptr<CanPort> port(new CanPort(fd, Kind::unix_seqpacket));
      const int flags = ::fcntl(fd, F_GETFL);
      if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) fail("unix:" + path + ": O_NONBLOCK", errno);
      enable_timestamps(fd);
      return port;
    }
    const int err = errno;
    ::close(fd);
    if ((err != ENOENT && err != ECONNREFUSED) || std::chrono::steady_clock::now() >= deadline)
      fail("unix:" + path + ": connect (is the rig emulator listening?)", err);
    if (cancel && cancel->load(std::memory_order_relaxed))
      throw std::runtime_error("hw: unix:" + path + ": stopped during the connect wait");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

CanPort::~CanPort() { close_fd(); }

void CanPort::close_fd() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool CanPort::receive(Frame& out, std::int64_t* rx_mono_ns) noexcept {
  while (fd_ >= 0) {
    // Larger than struct can_frame, so an oversize datagram (e.g. canfd_frame) is seen as such.
    alignas(can_frame) unsigned char buf[CANFD_MTU + 8];
    alignas(cmsghdr) unsigned char ctrl[CMSG_SPACE(sizeof(timespec))];
    iovec iov{buf, sizeof buf};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return false;
      if (kind_ == Kind::unix_seqpacket) close_fd();  // ECONNRESET etc.: the peer is gone
      return false;
    }
    if (n == 0) {  // orderly shutdown of the unix peer (SocketCAN never returns 0)
      if (kind_ == Kind::unix_seqpacket) close_fd();
      return false;
    }
    if (static_cast<std::size_t>(n) != sizeof(can_frame)) { ++link_errors_; continue; }
    can_frame cf;
    std::memcpy(&cf, buf, sizeof cf);
    if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) || cf.len > 8) { ++link_errors_; continue; }
    const canid_t id = cf.can_id & CAN_SFF_MASK;
    if (!node_id(id)) continue;  // not for the host (the kernel filter does this on SocketCAN)
    out.id = id;
    out.dlc = cf.len;
    std::memcpy(out.data.data(), cf.data, 8);
    for (std::size_t i = cf.len; i < 8; ++i) out.data[i] = 0;
    if (rx_mono_ns) *rx_mono_ns = kernel_stamp_to_mono(msg);
    return true;
  }
  return false;
}

bool CanPort::send(const Frame& f) noexcept {
  if (fd_ < 0 || f.dlc > 8) return false;
  can_frame cf{};
  cf.can_id = f.id & CAN_SFF_MASK;
  cf.len = f.dlc;
  std::memcpy(cf.data, f.data.data(), f.dlc);
  for (;;) {
    const ssize_t n = ::send(fd_, &cf, sizeof cf, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(sizeof cf)) return true;
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && kind_ == Kind::unix_seqpacket && (errno == EPIPE || errno == ECONNRESET || errno == ENOTCONN)) close_fd();
    return false;  // EAGAIN: TX queue full (ENOBUFS on SocketCAN); the caller counts it
  }
}

bool CanPort::wait_readable(std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return false;
  pollfd p{fd_, POLLIN, 0};
  timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000), static_cast<long>(timeout_ns % 1'000'000'000)};
  if (timeout_ns < 0) ts = {0, 0};
  const int r = ::ppoll(&p, 1, &ts, nullptr);
  return r > 0 && (p.revents & (POLLIN | POLLHUP | POLLERR));
}

}  // namespace pmilc::hw
