#include "pmilc/hw/can_capture.hpp"

#include <time.h>

#include <cctype>
#include <stdexcept>

#include "pmilc/runtime/spsc_ring.hpp"

namespace pmilc::hw {

struct CaptureTransport::Record {
  Frame frame;
  std::int64_t mono_ns = 0;
};
struct CaptureTransport::Ring {
  runtime::SpscRing<Record> r{8192};  // 8 s of 1 kHz traffic each way before a record is dropped
};

namespace {
std::int64_t clock_ns(clockid_t c) noexcept {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

std::string capture_channel_name(const std::string& link) {
  std::string name = link.rfind("socketcan:", 0) == 0 ? link.substr(10) : link.rfind("unix:", 0) == 0 ? "unix0" : "lcm0";
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '0';
  return name;
}

CaptureTransport::CaptureTransport(std::unique_ptr<FrameTransport> inner, const std::string& path, std::string channel)
    : inner_(std::move(inner)), ring_(std::make_unique<Ring>()), channel_(std::move(channel)) {
  if (path.size() < 5 || path.compare(path.size() - 4, 4, ".log") != 0)
    throw std::runtime_error("hw: --can-log " + path + ": expected a .log file (candump format)");
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw std::runtime_error("hw: --can-log " + path + ": cannot create the file");
  writer_ = std::thread([this] { writer_main(); });
}

CaptureTransport::~CaptureTransport() {
  running_.store(false, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  (void)drain();
  std::fclose(file_);
}

void CaptureTransport::record(const Frame& f, std::int64_t mono_ns) noexcept {
  if (!ring_->r.try_push(Record{f, mono_ns})) dropped_.fetch_add(1, std::memory_order_relaxed);
}

bool CaptureTransport::receive(Frame& out, std::int64_t* rx_mono_ns) noexcept {
  std::int64_t rx = 0;
  if (!inner_->receive(out, &rx)) return false;
  if (rx_mono_ns) *rx_mono_ns = rx;
  record(out, rx > 0 ? rx : clock_ns(CLOCK_MONOTONIC));
  return true;
}

bool CaptureTransport::send(const Frame& f) noexcept {
  if (!inner_->send(f)) return false;
  record(f, clock_ns(CLOCK_MONOTONIC));
  return true;
}

std::size_t CaptureTransport::drain() {
  // Unix-epoch time of a monotonic stamp through the offset read now (the record is ≤ a few ms old).
  const std::int64_t offset = clock_ns(CLOCK_REALTIME) - clock_ns(CLOCK_MONOTONIC);
  Record r;
  std::size_t n = 0;
  while (ring_->r.try_pop(r)) {
    const std::int64_t t = r.mono_ns + offset;
    char hex[17];
    const std::uint8_t dlc = r.frame.dlc <= 8 ? r.frame.dlc : 8;
    for (std::uint8_t i = 0; i < dlc; ++i) std::snprintf(hex + 2 * i, 3, "%02X", r.frame.data[i]);
    hex[2 * dlc] = '\0';
    std::fprintf(file_, "(%lld.%06lld) %s %03X#%s\n", static_cast<long long>(t / 1'000'000'000),
                 static_cast<long long>((t % 1'000'000'000) / 1000), channel_.c_str(), r.frame.id, hex);
    ++n;
  }
  if (n) std::fflush(file_);
  return n;
}

void CaptureTransport::writer_main() {
  const timespec idle{0, 2'000'000};  // 2 ms
  while (running_.load(std::memory_order_acquire))
    if (drain() == 0) nanosleep(&idle, nullptr);
}

}  // namespace pmilc::hw
