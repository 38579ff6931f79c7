#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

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
