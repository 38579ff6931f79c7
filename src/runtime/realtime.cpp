#include "pmilc/runtime/realtime.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace pmilc::runtime {
namespace {
std::string errno_text(int e) {
  return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")";
}

// PM QoS: the kernel keeps CPUs out of C-states with exit latency > the written value (µs)
// for as long as the file stays open (Documentation/power/pm_qos_interface.rst).
void hold_cpu_dma_latency_zero(const std::string& path, RealtimeReport& r) {
  const std::string what = "cpu_dma_latency = 0 not held (" + path + "): ";
  const std::string after =
      "; the loop runs under the default C-state policy (wake-up latency ≈ 1.7× cyclictest's at p50/p99 on the "
      "development VM, docs/performance.md)";
  const int fd = open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    r.warnings.push_back(what + "open: " + errno_text(e) + "; needs root (write access to it)" + after);
    return;
  }
  const std::int32_t zero_us = 0;
  if (write(fd, &zero_us, sizeof zero_us) != static_cast<ssize_t>(sizeof zero_us)) {
    const int e = errno;
    close(fd);
    r.warnings.push_back(what + "write: " + errno_text(e) + after);
    return;
  }
  r.cpu_dma_latency = std::make_shared<const HeldFd>(fd);
  r.granted.push_back("cpu_dma_latency held at 0 (" + path + " open while the loop runs)");
}
}  // namespace

HeldFd::~HeldFd() {
  if (fd_ >= 0) close(fd_);
}

RealtimeReport apply_realtime(const RealtimeRequest& req) {
  RealtimeReport r;
  if (req.cpu_dma_latency_zero) hold_cpu_dma_latency_zero(req.cpu_dma_latency_path, r);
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
