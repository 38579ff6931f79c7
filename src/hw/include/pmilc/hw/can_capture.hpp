// A FrameTransport decorator that records every frame the daemon sends and receives on its link
// (issue 18: the unix link is point to point, so no sniffer can watch it) to a candump log file
// (`candump -l` format: "(seconds.micros) CHANNEL ID#DATA", Unix-epoch time) that `cantools decode`,
// python-can's can.LogReader and `python -m can.player` read. receive()/send() stay RT-safe: the
// frame goes into a preallocated SPSC ring (no allocation, no lock, no I/O); a writer thread
// drains it to the file. A full ring drops the record (counted), never the frame.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "pmilc/hw/transport.hpp"

namespace pmilc::hw {

class CaptureTransport final : public FrameTransport {
 public:
  // path must end in ".log"; channel: the candump interface name written on each line. Throws
  // std::runtime_error (one line) if the file cannot be created.
  CaptureTransport(std::unique_ptr<FrameTransport> inner, const std::string& path, std::string channel);
  ~CaptureTransport() override;  // drains the ring into the file and closes it
  CaptureTransport(const CaptureTransport&) = delete;
  CaptureTransport& operator=(const CaptureTransport&) = delete;

  [[nodiscard]] std::string_view kind() const noexcept override { return inner_->kind(); }
  bool receive(Frame& out, std::int64_t* rx_mono_ns) noexcept override;
  bool send(const Frame& f) noexcept override;
  bool wait_readable(std::int64_t timeout_ns) noexcept override { return inner_->wait_readable(timeout_ns); }
  [[nodiscard]] std::uint64_t link_errors() const noexcept override { return inner_->link_errors(); }
  [[nodiscard]] bool up() const noexcept override { return inner_->up(); }
  [[nodiscard]] std::uint64_t records_dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  struct Record;
  struct Ring;
  void record(const Frame& f, std::int64_t mono_ns) noexcept;
  void writer_main();
  std::size_t drain();

  std::unique_ptr<FrameTransport> inner_;
  std::unique_ptr<Ring> ring_;
  std::FILE* file_ = nullptr;
  std::string channel_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> dropped_{0};
  std::thread writer_;
};

// "can0" for socketcan:can0, "unix0" for a unix link, "lcm0" for lcm: candump channel names are
// alphanumeric (cantools' log-line pattern).
[[nodiscard]] std::string capture_channel_name(const std::string& link);

}  // namespace pmilc::hw
