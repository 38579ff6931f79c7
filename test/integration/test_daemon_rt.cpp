// The daemon's RT thread allocates nothing after start-up (issue 4), measured inside
// the RT thread itself with a thread-local counter read at two ticks; plus the command
// token file checks (issue 7).
#include <gtest/gtest.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pmilc/daemon/command_auth.hpp"
#include "pmilc/daemon/daemon.hpp"
#include "pmilc/daemon/state_store.hpp"
#include "test_support/alloc_counter.hpp"

#ifndef PMILC_TEST_CONFIG
#error "PMILC_TEST_CONFIG must name test/integration/short-trial.toml"
#endif

namespace {

constexpr std::uint64_t kWarmupTicks = 1000;   // start-up, first trial boundaries, telemetry warm
constexpr std::uint64_t kMeasuredTicks = 10000;

struct Probe {
  std::uint64_t at_start = 0, at_end = 0;
  std::atomic<bool> started{false}, ended{false};
  pthread_t rt_thread{};
};

void probe(std::uint64_t tick, void* ctx) noexcept {
  auto* p = static_cast<Probe*>(ctx);
  if (tick == kWarmupTicks) {
    p->at_start = pmilc::test::thread_allocation_count();
    p->rt_thread = pthread_self();
    p->started.store(true);
  } else if (tick == kWarmupTicks + kMeasuredTicks) {
    p->at_end = pmilc::test::thread_allocation_count();
    p->ended.store(true);
  }
}

TEST(DaemonRt, RtThreadAllocatesNothingOver10000Ticks) {
  if (!pmilc::test::counts_malloc()) GTEST_SKIP() << "malloc not countable under sanitizers (operator new still is)";
  const auto dir = std::filesystem::temp_directory_path() / ("pmilcd-alloc-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  Probe p;
  pmilc::daemon::RunOptions o;
  o.config_path = PMILC_TEST_CONFIG;
  o.trials = 23;  // 23 × 500 ticks = 11 500 > 1000 + 10 000 (trial boundaries and persistence included)
  o.state_dir = dir.string();
  o.quiet = true;
  o.out = std::fopen("/dev/null", "w");
  o.probe = &probe;
  o.probe_ctx = &p;
  const int rc = pmilc::daemon::run(o);
  std::fclose(o.out);
  std::filesystem::remove_all(dir);
  ASSERT_EQ(rc, 0);
  ASSERT_TRUE(p.started.load() && p.ended.load());
  EXPECT_FALSE(pthread_equal(p.rt_thread, pthread_self())) << "the probe must run in the RT thread";
  // Exact: any allocation in the RT thread (Eigen temporaries, a string, LCM) counts ≥ 1.
  EXPECT_EQ(p.at_end - p.at_start, 0u);
}

std::string write_token(const std::filesystem::path& f, const std::string& text, mode_t mode) {
  std::filesystem::remove(f);
  std::ofstream(f) << text;
  ::chmod(f.c_str(), mode);
  return f.string();
}

TEST(DaemonCommands, TokenFileMustBePrivateAndLongEnough) {
  const auto f = std::filesystem::temp_directory_path() / ("pmilcd-token-" + std::to_string(::getpid()));
  EXPECT_EQ(pmilc::daemon::read_token_file(write_token(f, "0123456789abcdef\n", 0600)), "0123456789abcdef");
  EXPECT_EQ(pmilc::daemon::read_token_file(write_token(f, "0123456789abcdef", 0400)), "0123456789abcdef");
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, "0123456789abcdef\n", 0640)), pmilc::daemon::StartupError);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, "0123456789abcdef\n", 0604)), pmilc::daemon::StartupError);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, "short\n", 0600)), pmilc::daemon::StartupError);
  const auto link = f.string() + ".lnk";
  std::filesystem::remove(link);
  std::filesystem::create_symlink(write_token(f, "0123456789abcdef\n", 0600), link);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(link), pmilc::daemon::StartupError);
  std::filesystem::remove(link);
  std::filesystem::remove(f);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(f.string()), pmilc::daemon::StartupError);
}

TEST(DaemonCommands, TokenComparison) {
  EXPECT_TRUE(pmilc::daemon::token_matches("0123456789abcdef", "0123456789abcdef"));
  EXPECT_FALSE(pmilc::daemon::token_matches("0123456789abcdef", "0123456789abcdeF"));
  EXPECT_FALSE(pmilc::daemon::token_matches("0123456789abcdef", "0123456789abcde"));
  EXPECT_FALSE(pmilc::daemon::token_matches("0123456789abcdef", "0123456789abcdef0"));
  EXPECT_FALSE(pmilc::daemon::token_matches("0123456789abcdef", ""));
}

}  // namespace
