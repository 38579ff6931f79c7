// Test helper: the node's end of a unix seqpacket link, in-process. listen() binds a
// temporary path; connect a CanPort to it, then accept() and exchange raw frames.
#pragma once

#include <linux/can.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "pmilc/hw/io_codec.hpp"

namespace hwtest {

class NodeLink {
 public:
  NodeLink() {
    path_ = "/tmp/pmilc-hw-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++) + ".sock";
    ::unlink(path_.c_str());
    listener_ = ::socket(AF_UNIX, SOCK_SEQPACKET, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    if (::bind(listener_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listener_, 1) != 0)
      throw std::runtime_error("NodeLink: bind/listen " + path_);
  }
  ~NodeLink() {
    if (conn_ >= 0) ::close(conn_);
    ::close(listener_);
    ::unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }
  void accept() {
    conn_ = ::accept(listener_, nullptr, nullptr);
    if (conn_ < 0) throw std::runtime_error("NodeLink: accept");
  }
  void hang_up() {
    ::close(conn_);
    conn_ = -1;
  }
  bool send(const pmilc::hw::Frame& f) const noexcept {
    can_frame cf{};
    cf.can_id = f.id;
    cf.len = f.dlc;
    std::memcpy(cf.data, f.data.data(), 8);
    return ::send(conn_, &cf, sizeof cf, MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof cf);
  }
  bool send_bytes(const void* p, std::size_t n) const noexcept {
    return ::send(conn_, p, n, MSG_NOSIGNAL) == static_cast<ssize_t>(n);
  }
  // Non-blocking receive of one frame from the host.
  bool receive(pmilc::hw::Frame& f) const noexcept {
    can_frame cf{};
    if (::recv(conn_, &cf, sizeof cf, MSG_DONTWAIT) != static_cast<ssize_t>(sizeof cf)) return false;
    f.id = cf.can_id;
    f.dlc = cf.len;
    std::memcpy(f.data.data(), cf.data, 8);
    return true;
  }

 private:
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::string path_;
  int listener_ = -1;
  int conn_ = -1;
};

}  // namespace hwtest
