// Non-RT thread that persists the learning memory at every trial boundary and
// publishes it (PMILC_BUFFERS) for the trial that reads it. It takes the snapshot the
// RT thread hands over early in the next trial (ControlLoop::acquire_snapshot), copies
// it and hands it back at once; a boundary whose snapshot it still held is skipped by
// the RT thread (ControlLoop::skipped_snapshots) and the next boundary carries newer buffers.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pmilc/daemon/control_loop.hpp"
#include "pmilc/persistence/state_file.hpp"

namespace pmilc::telemetry { class Publisher; }

namespace pmilc::daemon {

class PersistenceWorker {
 public:
  // warn: called with one line when a save fails (learning continues in memory).
  PersistenceWorker(ControlLoop& loop, const core::Controller& law, persistence::StateExpectation meta,
                    std::filesystem::path dir, std::string file, telemetry::Publisher* pub,
                    std::function<void(const std::string&)> warn);
  ~PersistenceWorker();

  void start();
  // After the loop has been joined: one last exact pass, then the thread ends.
  void stop_and_flush();
  void request_save() noexcept { save_requested_.store(true, std::memory_order_relaxed); }

  [[nodiscard]] std::uint64_t saves() const noexcept { return saves_.load(); }
  [[nodiscard]] std::uint64_t save_failures() const noexcept { return failures_.load(); }
  [[nodiscard]] std::int64_t last_saved_trial() const noexcept { return last_saved_.load(); }
  [[nodiscard]] std::filesystem::path file() const { return dir_ / file_; }

 private:
  void run();
  bool pass(bool final_pass);  // true if a boundary was handled
  void save(std::int64_t trial);
  void publish(std::int64_t next_trial);

  ControlLoop& loop_;
  const core::Controller& law_;
  std::filesystem::path dir_;
  std::string file_;
  telemetry::Publisher* pub_;
  std::function<void(const std::string&)> warn_;
  persistence::LearningState copy_;           // the last good copy
  std::vector<double> scratch_;
  std::uint64_t handled_seq_ = ~0ull;
  std::atomic<bool> running_{false};
  std::atomic<bool> save_requested_{false};
  std::atomic<std::uint64_t> saves_{0}, failures_{0};
  std::atomic<std::int64_t> last_saved_{-1};
  std::int64_t copy_trial_ = -1;
  std::thread thread_;
};

}  // namespace pmilc::daemon
