#include "pmilc/hw/lcm_transport.hpp"

#include <poll.h>

#include <lcm/lcm-cpp.hpp>
#include <stdexcept>

#include "pmilc_io/pmilc_io_heartbeat_t.hpp"
#include "pmilc_io/pmilc_io_sensor_t.hpp"
#include "pmilc_io/pmilc_io_setpoint_t.hpp"

namespace pmilc::hw {

LcmTransport::LcmTransport(const LcmChannels& ch) : ch_(ch), lcm_(std::make_unique<lcm::LCM>(ch.url)) {
  if (!lcm_->good()) throw std::runtime_error("hw: lcm: cannot open \"" + ch.url + "\"");
  if (ch.setpoint.empty() || ch.sensor.empty() || ch.heartbeat.empty())
    throw std::runtime_error("hw: lcm: channel names must not be empty");
  lcm_->subscribe(ch_.sensor, &LcmTransport::on_sensor, this);
  lcm_->subscribe(ch_.heartbeat, &LcmTransport::on_heartbeat, this);
}

LcmTransport::~LcmTransport() = default;

namespace {
// lcm's recv_utime is CLOCK_REALTIME [µs]; the backend works in CLOCK_MONOTONIC [ns].
std::int64_t realtime_us_to_mono_ns(std::int64_t utime) noexcept {
  timespec rt{}, mo{};
  clock_gettime(CLOCK_REALTIME, &rt);
  clock_gettime(CLOCK_MONOTONIC, &mo);
  const std::int64_t off = (static_cast<std::int64_t>(rt.tv_sec) - mo.tv_sec) * 1'000'000'000 + (rt.tv_nsec - mo.tv_nsec);
  return utime * 1000 - off;
}
}  // namespace

void LcmTransport::push(const Frame& f, std::int64_t recv_utime) noexcept {
  if (size_ == kRing) {  // the backend did not drain: drop the oldest (it shows as a sequence gap)
    head_ = (head_ + 1) % kRing;
    --size_;
  }
  ring_[(head_ + size_) % kRing] = f;
  ring_rx_ns_[(head_ + size_) % kRing] = recv_utime > 0 ? realtime_us_to_mono_ns(recv_utime) : 0;
  ++size_;
}

namespace {
bool fits(std::int64_t v, std::int64_t hi) { return v >= 0 && v <= hi; }
}  // namespace

void LcmTransport::on_sensor(const lcm::ReceiveBuffer* rb, const std::string&, const pmilc_io::pmilc_io_sensor_t* m) {
  if (!fits(m->position_adc, 65535) || !fits(m->pressure_adc, 65535) || !fits(m->setpoint_seq_echo, 255) ||
      !fits(m->seq, 255)) {
    ++link_errors_;
    return;
  }
  SensorFrame s;
  s.position_adc = static_cast<std::uint16_t>(m->position_adc);
  s.pressure_adc = static_cast<std::uint16_t>(m->pressure_adc);
  s.pressure_valid = m->pressure_valid;
  s.adc_fault = m->adc_fault;
  s.valve_fault = m->valve_fault;
  s.setpoint_rejected = m->setpoint_rejected;
  s.valve_enabled = m->valve_enabled;
  s.setpoint_seq_echo = static_cast<std::uint8_t>(m->setpoint_seq_echo);
  s.seq = static_cast<std::uint8_t>(m->seq);
  Frame f;
  if (encode(s, f)) push(f, rb->recv_utime);
}

void LcmTransport::on_heartbeat(const lcm::ReceiveBuffer* rb, const std::string&,
                                const pmilc_io::pmilc_io_heartbeat_t* m) {
  Heartbeat h;
  if (!fits(m->node_state, kNodeStateMax) || !fits(m->uptime_ms, 4294967295LL) || !fits(m->seq, 255)) {
    ++link_errors_;
    return;
  }
  h.node_state = static_cast<std::uint8_t>(m->node_state);
  h.uptime_ms = static_cast<std::uint32_t>(m->uptime_ms);
  h.seq = static_cast<std::uint8_t>(m->seq);
  Frame f;
  if (encode(h, f)) push(f, rb->recv_utime);
}

bool LcmTransport::receive(Frame& out, std::int64_t* rx_mono_ns) noexcept {
  if (size_ == 0) {
    // Dispatch whatever is waiting, without blocking.
    while (size_ < kRing && lcm_->handleTimeout(0) > 0) {
    }
  }
  if (size_ == 0) return false;
  out = ring_[head_];
  if (rx_mono_ns) *rx_mono_ns = ring_rx_ns_[head_];
  head_ = (head_ + 1) % kRing;
  --size_;
  return true;
}

bool LcmTransport::send(const Frame& f) noexcept {
  Decoded d;
  if (decode(f, d) != Reject::none || d.kind != MessageKind::valve_setpoint) return false;
  pmilc_io::pmilc_io_setpoint_t m;
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  m.utime = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
  m.setpoint_mV = d.setpoint.setpoint_mV;
  m.enable = d.setpoint.enable;
  m.seq = d.setpoint.seq;
  std::uint8_t buf[64];  // fixed-size message: encodedSize ≤ 8 (hash) + 8 + 4 + 1 + 2
  const int n = m.encode(buf, 0, static_cast<int>(sizeof buf));
  if (n <= 0) return false;
  return lcm_->publish(ch_.setpoint, buf, static_cast<unsigned>(n)) == 0;
}

bool LcmTransport::wait_readable(std::int64_t timeout_ns) noexcept {
  if (size_ > 0) return true;
  pollfd p{lcm_->getFileno(), POLLIN, 0};
  timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000), static_cast<long>(timeout_ns % 1'000'000'000)};
  if (timeout_ns < 0) ts = {0, 0};
  return ::ppoll(&p, 1, &ts, nullptr) > 0;
}

}  // namespace pmilc::hw
