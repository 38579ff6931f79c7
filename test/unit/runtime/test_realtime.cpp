#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "pmilc/runtime/realtime.hpp"

using namespace pmilc::runtime;

TEST(Realtime, PriorityAbove90IsRefusedWithReason) {
  RealtimeRequest req;
  req.lock_memory = false;
  req.priority = 95;
  req.policy = RealtimePolicy::enforce;
  const RealtimeReport r = apply_realtime(req);
  ASSERT_EQ(r.refusals.size(), 1u);
  EXPECT_EQ(r.refusals[0], "SCHED_FIFO priority 95 refused: allowed 1..90");
  EXPECT_FALSE(r.ok);
}

TEST(Realtime, NonexistentCpuIsRefusedWithErrnoText) {
  RealtimeRequest req;
  req.lock_memory = false;
  req.cpu = 1000;  // no such CPU on a 2-core machine
  req.policy = RealtimePolicy::ignore;
  const RealtimeReport r = apply_realtime(req);
  ASSERT_EQ(r.refusals.size(), 1u);
  EXPECT_NE(r.refusals[0].find("CPU affinity to cpu 1000 refused: Invalid argument (errno 22)"), std::string::npos)
      << r.refusals[0];
  EXPECT_TRUE(r.ok) << "policy ignore: refusals are reported, the daemon runs on";
}

// The granted-or-refused path of a real request, in a child process so the test
// runner itself never runs SCHED_FIFO or with locked memory.
TEST(Realtime, FifoRequestIsEitherGrantedOrPreciselyRefused) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    RealtimeRequest req;
    req.lock_memory = true;
    req.priority = 10;
    req.cpu = 0;
    const RealtimeReport r = apply_realtime(req);
    std::string out;
    for (const auto& s : r.refusals) out += "R:" + s + "\n";
    for (const auto& s : r.granted) out += "G:" + s + "\n";
    (void)!write(fds[1], out.data(), out.size());
    _exit(0);
  }
  close(fds[1]);
  std::string got;
  char buf[512];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof buf)) > 0) got.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  // Three asks, three lines: each either granted or refused with errno text.
  const bool fifo = got.find("G:SCHED_FIFO priority 10") != std::string::npos ||
                    got.find("R:SCHED_FIFO priority 10 refused: ") != std::string::npos;
  const bool lock = got.find("G:memory locked") != std::string::npos ||
                    got.find("R:mlockall(MCL_CURRENT|MCL_FUTURE) refused: ") != std::string::npos;
  const bool cpu = got.find("G:pinned to cpu 0") != std::string::npos ||
                   got.find("R:CPU affinity to cpu 0 refused: ") != std::string::npos;
  EXPECT_TRUE(fifo && lock && cpu) << got;
  std::cout << got;
}

// cpu_dma_latency: the request writes int32 0 to the file and keeps it open while the report
// (any copy of it) lives. A temporary file stands in for /dev/cpu_dma_latency.
TEST(Realtime, CpuDmaLatencyWritesInt32ZeroAndHoldsTheFdWhileTheReportLives) {
  char path[] = "/tmp/pmilc_dma_XXXXXX";
  const int tmp = mkstemp(path);
  ASSERT_GE(tmp, 0);
  close(tmp);
  RealtimeRequest req;
  req.lock_memory = false;
  req.cpu_dma_latency_zero = true;
  req.cpu_dma_latency_path = path;
  req.policy = RealtimePolicy::enforce;
  int fd = -1;
  {
    const RealtimeReport r = apply_realtime(req);
    EXPECT_TRUE(r.ok);
    EXPECT_TRUE(r.refusals.empty());
    EXPECT_TRUE(r.warnings.empty());
    ASSERT_NE(r.cpu_dma_latency, nullptr);
    fd = r.cpu_dma_latency->fd();
    EXPECT_NE(fcntl(fd, F_GETFD), -1) << "held open";
    EXPECT_TRUE(fcntl(fd, F_GETFD) & FD_CLOEXEC);
    ASSERT_EQ(r.granted.size(), 1u);
    EXPECT_EQ(r.granted[0], std::string("cpu_dma_latency held at 0 (") + path + " open while the loop runs)");
    const RealtimeReport copy = r;  // the loop hands out copies; the hold is shared
    (void)copy;
  }
  EXPECT_EQ(fcntl(fd, F_GETFD), -1) << "closed with the last report";
  std::FILE* f = std::fopen(path, "rb");
  ASSERT_NE(f, nullptr);
  std::int32_t v = -1;
  unsigned char extra = 0;
  EXPECT_EQ(std::fread(&v, sizeof v, 1, f), 1u);
  EXPECT_EQ(std::fread(&extra, 1, 1, f), 0u) << "exactly 4 bytes (binary int32, as the PM QoS interface reads)";
  EXPECT_EQ(v, 0);
  std::fclose(f);
  std::remove(path);
}

// Not holdable (no such file here; on the rig: not root): one warning line with errno text,
// and the loop still starts even under policy enforce (advisory).
TEST(Realtime, CpuDmaLatencyNotHoldableIsAWarningEvenUnderEnforce) {
  RealtimeRequest req;
  req.lock_memory = false;
  req.cpu_dma_latency_zero = true;
  req.cpu_dma_latency_path = "/nonexistent/cpu_dma_latency";
  req.policy = RealtimePolicy::enforce;
  const RealtimeReport r = apply_realtime(req);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.refusals.empty());
  EXPECT_EQ(r.cpu_dma_latency, nullptr);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].rfind("cpu_dma_latency = 0 not held (/nonexistent/cpu_dma_latency): open: No such file or "
                                "directory (errno 2); needs root",
                                0),
            0u)
      << r.warnings[0];
}

TEST(Realtime, CpuDmaLatencyIsNotTouchedUnlessAsked) {
  RealtimeRequest req;
  req.lock_memory = false;
  req.cpu_dma_latency_path = "/nonexistent/cpu_dma_latency";
  const RealtimeReport r = apply_realtime(req);
  EXPECT_TRUE(r.warnings.empty() && r.granted.empty() && r.cpu_dma_latency == nullptr);
}
