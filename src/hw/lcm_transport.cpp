#include "pmilc/hw/lcm_transport.hpp"

#include <pthread.h>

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
  // The C API: lcm-cpp's typed handlers build a std::string of the channel name per message
  // (a heap allocation for names longer than the SSO buffer), which the RT path must not do.
  // Queue capacity (issue 17): liblcm's default of 30 messages per subscription dropped, silently, what a
  // stall of the receive thread longer than 30 ms let pile up; kLcmQueueCapacity is 1 s of 1 kHz samples.
  for (lcm_subscription_t* sub :
       {lcm_subscribe(lcm_->getUnderlyingLCM(), ch_.sensor.c_str(), &LcmTransport::c_on_sensor, this),
        lcm_subscribe(lcm_->getUnderlyingLCM(), ch_.heartbeat.c_str(), &LcmTransport::c_on_heartbeat, this)})
    if (!sub || lcm_subscription_set_queue_capacity(sub, kLcmQueueCapacity) != 0)
      throw std::runtime_error("hw: lcm: cannot subscribe to the node's channels");
  rx_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pmilc-hw-rx");  // ps -L / /proc/PID/task/*/comm: which thread is which
    rx_loop();
  });
}

LcmTransport::~LcmTransport() {
  stop_.store(true);
  if (rx_.joinable()) rx_.join();
}

void LcmTransport::rx_loop() noexcept {
  while (!stop_.load(std::memory_order_relaxed)) lcm_->handleTimeout(20);  // 20 ms: bounds the join in the destructor
}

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
  // A full ring (the RT side stopped reading) drops the newest: it shows as a sequence gap.
  if (!ring_.try_push(RxItem{f, recv_utime > 0 ? realtime_us_to_mono_ns(recv_utime) : 0}))
    link_errors_.fetch_add(1, std::memory_order_relaxed);
}

namespace {
bool fits(std::int64_t v, std::int64_t hi) { return v >= 0 && v <= hi; }
}  // namespace

void LcmTransport::c_on_sensor(const lcm_recv_buf_t* rb, const char*, void* self) {
  pmilc_io::pmilc_io_sensor_t m;  // fixed-size type: decoding it allocates nothing
  auto* t = static_cast<LcmTransport*>(self);
  if (m.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) { t->link_errors_.fetch_add(1, std::memory_order_relaxed); return; }
  t->on_sensor(rb->recv_utime, &m);
}

void LcmTransport::c_on_heartbeat(const lcm_recv_buf_t* rb, const char*, void* self) {
  pmilc_io::pmilc_io_heartbeat_t m;
  auto* t = static_cast<LcmTransport*>(self);
  if (m.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) { t->link_errors_.fetch_add(1, std::memory_order_relaxed); return; }
  t->on_heartbeat(rb->recv_utime, &m);
}

void LcmTransport::on_sensor(std::int64_t recv_utime, const pmilc_io::pmilc_io_sensor_t* m) {
  if (!fits(m->position_adc, 65535) || !fits(m->pressure_adc, 65535) || !fits(m->setpoint_seq_echo, 255) ||
      !fits(m->seq, 255)) {
    link_errors_.fetch_add(1, std::memory_order_relaxed);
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
  if (encode(s, f)) push(f, recv_utime);
}

void LcmTransport::on_heartbeat(std::int64_t recv_utime, const pmilc_io::pmilc_io_heartbeat_t* m) {
  Heartbeat h;
  if (!fits(m->node_state, kNodeStateMax) || !fits(m->uptime_ms, 4294967295LL) || !fits(m->seq, 255)) {
    link_errors_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  h.node_state = static_cast<std::uint8_t>(m->node_state);
  h.uptime_ms = static_cast<std::uint32_t>(m->uptime_ms);
  h.seq = static_cast<std::uint8_t>(m->seq);
  Frame f;
  if (encode(h, f)) push(f, recv_utime);
}

bool LcmTransport::receive(Frame& out, std::int64_t* rx_mono_ns) noexcept {
  RxItem it;
  if (!ring_.try_pop(it)) return false;
  out = it.frame;
  if (rx_mono_ns) *rx_mono_ns = it.rx_mono_ns;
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
  timespec t0{};
  clock_gettime(CLOCK_MONOTONIC, &t0);
  const std::int64_t end = static_cast<std::int64_t>(t0.tv_sec) * 1'000'000'000 + t0.tv_nsec + timeout_ns;
  for (;;) {
    if (ring_.size() > 0) return true;
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const std::int64_t left = end - (static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec);
    if (left <= 0) return false;
    const timespec nap{0, static_cast<long>(left < 50'000 ? left : 50'000)};
    nanosleep(&nap, nullptr);
  }
}

}  // namespace pmilc::hw
