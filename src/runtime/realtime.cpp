#include "pmilc/runtime/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace pmilc::runtime {
namespace {
std::string errno_text(int e) {
  return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")";
}
}  // namespace

RealtimeReport apply_realtime(const RealtimeRequest& req) {
  RealtimeReport r;
  if (req.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      const int e = errno;
      r.refusals.push_back("mlockall(MCL_CURRENT|MCL_FUTURE) refused: " + errno_text(e) +
                           "; needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK (ulimit -l)");
    } else {
      r.granted.push_back("memory locked (mlockall MCL_CURRENT|MCL_FUTURE)");
    }
  }
  if (req.cpu >= 0) {
    const long ncpu = sysconf(_SC_NPROCESSORS_CONF);
    if (req.cpu >= CPU_SETSIZE) {
      r.refusals.push_back("CPU affinity to cpu " + std::to_string(req.cpu) + " refused: cpu index >= CPU_SETSIZE " +
                           std::to_string(CPU_SETSIZE));
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(req.cpu), &set);
      const int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
      if (e != 0) {
        r.refusals.push_back("CPU affinity to cpu " + std::to_string(req.cpu) + " refused: " + errno_text(e) +
                             "; this machine has " + std::to_string(ncpu) + " CPUs (0.." + std::to_string(ncpu - 1) +
                             ") and the process may be restricted further by its cpuset");
      } else {
        r.granted.push_back("pinned to cpu " + std::to_string(req.cpu));
      }
    }
  }
  if (req.priority != 0) {
    if (req.priority < 1 || req.priority > kMaxRealtimePriority) {
      r.refusals.push_back("SCHED_FIFO priority " + std::to_string(req.priority) + " refused: allowed 1.." +
                           std::to_string(kMaxRealtimePriority));
    } else {
      sched_param sp{};
      sp.sched_priority = req.priority;
      const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      if (e != 0) {
        r.refusals.push_back("SCHED_FIFO priority " + std::to_string(req.priority) + " refused: " + errno_text(e) +
                             "; needs CAP_SYS_NICE or RLIMIT_RTPRIO >= " + std::to_string(req.priority));
      } else {
        r.granted.push_back("SCHED_FIFO priority " + std::to_string(req.priority));
      }
    }
  }
  r.ok = r.refusals.empty() || req.policy == RealtimePolicy::ignore;
  return r;
}

}  // namespace pmilc::runtime
