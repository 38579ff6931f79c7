// Real-time setup for the calling thread: mlockall, SCHED_FIFO, CPU affinity.
// Each refusal is reported as one precise line (what was asked, errno text, hint);
// the caller decides with the policy whether that stops the daemon.
#pragma once

#include <string>
#include <vector>

namespace pmilc::runtime {

enum class RealtimePolicy { enforce, ignore };

struct RealtimeRequest {
  bool lock_memory = true;   // mlockall(MCL_CURRENT | MCL_FUTURE)
  int priority = 0;          // SCHED_FIFO priority 1..90; 0 = leave the scheduler alone
  int cpu = -1;              // pin to this CPU; −1 = leave affinity alone
  RealtimePolicy policy = RealtimePolicy::ignore;
};

inline constexpr int kMaxRealtimePriority = 90;  // leave 91..99 to kernel threads / watchdogs

struct RealtimeReport {
  std::vector<std::string> refusals;  // one line each; empty when everything was granted
  std::vector<std::string> granted;   // one line each, for the start-up log
  // False only when the policy is enforce and something was refused.
  bool ok = true;
};

// Applies the request to the calling thread (affinity, scheduler) and process (mlockall).
// Never throws; invalid requests (priority outside 0..90) are refusals too.
[[nodiscard]] RealtimeReport apply_realtime(const RealtimeRequest& req);

}  // namespace pmilc::runtime
