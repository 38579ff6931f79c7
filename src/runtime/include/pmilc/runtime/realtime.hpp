// Real-time setup for the calling thread: mlockall, SCHED_FIFO, CPU affinity, and a PM QoS
// request holding /dev/cpu_dma_latency at 0 (no deep C-states, as cyclictest does).
// Each refusal is reported as one precise line (what was asked, errno text, hint);
// the caller decides with the policy whether that stops the daemon. cpu_dma_latency is
// advisory: when it cannot be held that is a warning, never a refusal, under either policy
// (it halves wake-up latency on the development VM but is not needed for correct control,
// and needs root, which SCHED_FIFO via CAP_SYS_NICE does not).
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace pmilc::runtime {

enum class RealtimePolicy { enforce, ignore };

struct RealtimeRequest {
  bool lock_memory = true;   // mlockall(MCL_CURRENT | MCL_FUTURE)
  int priority = 0;          // SCHED_FIFO priority 1..90; 0 = leave the scheduler alone
  int cpu = -1;              // pin to this CPU; −1 = leave affinity alone
  bool cpu_dma_latency_zero = false;  // open the path, write int32 0, keep it open (PM QoS)
  std::string cpu_dma_latency_path = "/dev/cpu_dma_latency";  // tests point this elsewhere
  RealtimePolicy policy = RealtimePolicy::ignore;
};

inline constexpr int kMaxRealtimePriority = 90;  // leave 91..99 to kernel threads / watchdogs

// An open file descriptor, closed when the last copy of the report holding it goes.
class HeldFd {
 public:
  explicit HeldFd(int fd) noexcept : fd_(fd) {}
  HeldFd(const HeldFd&) = delete;
  HeldFd& operator=(const HeldFd&) = delete;
  ~HeldFd();
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  int fd_;
};

struct RealtimeReport {
  std::vector<std::string> refusals;  // one line each; empty when everything was granted
  std::vector<std::string> granted;   // one line each, for the start-up log
  std::vector<std::string> warnings;  // one line each: advisory asks not granted (cpu_dma_latency)
  // The PM QoS request stays in force while this is held (the control loop keeps its report
  // for its lifetime); null when not asked or not granted.
  std::shared_ptr<const HeldFd> cpu_dma_latency;
  // False only when the policy is enforce and something was refused.
  bool ok = true;
};

// Applies the request to the calling thread (affinity, scheduler) and process (mlockall).
// Never throws; invalid requests (priority outside 0..90) are refusals too.
[[nodiscard]] RealtimeReport apply_realtime(const RealtimeRequest& req);

}  // namespace pmilc::runtime
