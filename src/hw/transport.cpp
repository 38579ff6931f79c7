#include <stdexcept>

#include "pmilc/hw/can_capture.hpp"
#include "pmilc/hw/can_port.hpp"
#include "pmilc/hw/transport.hpp"
#ifdef PMILC_HW_HAVE_LCM
#include "pmilc/hw/lcm_transport.hpp"
#endif

namespace pmilc::hw {

namespace {
std::unique_ptr<FrameTransport> open_link(const TransportSettings& s) {
  const std::string& l = s.link;
  if (l.rfind("socketcan:", 0) == 0) return CanPort::open_socketcan(l.substr(10));
  if (l.rfind("unix:", 0) == 0) return CanPort::open_unix(l.substr(5), s.connect_timeout_s, s.cancel);
  if (l == "lcm") {
#ifdef PMILC_HW_HAVE_LCM
    return std::make_unique<LcmTransport>(s.lcm);
#else
    throw std::runtime_error("hw: link \"lcm\": this build has no LCM (lcm CMake package not found)");
#endif
  }
  throw std::runtime_error("hw: link \"" + l + "\": expected socketcan:<ifname>, unix:<path> or lcm");
}
}  // namespace

std::unique_ptr<FrameTransport> open_transport(const TransportSettings& s) {
  auto t = open_link(s);
  if (s.capture_path.empty()) return t;
  return std::make_unique<CaptureTransport>(std::move(t), s.capture_path, capture_channel_name(s.link));
}

}  // namespace pmilc::hw
