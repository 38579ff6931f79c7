// The daemon's RT thread allocates nothing after start-up (issue 4), measured inside
// the RT thread itself with a thread-local counter read at two ticks; plus the command
// token file checks (issue 7).
#include <gtest/gtest.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pmilc/daemon/command_auth.hpp"
#include "pmilc/daemon/hmac_sha256.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"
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

TEST(DaemonCommands, SecretFileMustBePrivateAndLongEnough) {
  const auto f = std::filesystem::temp_directory_path() / ("pmilcd-token-" + std::to_string(::getpid()));
  const std::string k32 = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(pmilc::daemon::read_token_file(write_token(f, k32 + "\n", 0600)), k32);
  EXPECT_EQ(pmilc::daemon::read_token_file(write_token(f, k32, 0400)), k32);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, k32 + "\n", 0640)), pmilc::daemon::StartupError);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, k32 + "\n", 0604)), pmilc::daemon::StartupError);
  // 16 characters were enough for the cleartext token; an HMAC secret needs 32.
  EXPECT_THROW((void)pmilc::daemon::read_token_file(write_token(f, "0123456789abcdef\n", 0600)), pmilc::daemon::StartupError);
  const auto link = f.string() + ".lnk";
  std::filesystem::remove(link);
  std::filesystem::create_symlink(write_token(f, k32 + "\n", 0600), link);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(link), pmilc::daemon::StartupError);
  std::filesystem::remove(link);
  std::filesystem::remove(f);
  EXPECT_THROW((void)pmilc::daemon::read_token_file(f.string()), pmilc::daemon::StartupError);
}

std::string hex(const pmilc::daemon::Digest256& d) {
  std::string s;
  char b[3];
  for (const auto v : d) {
    std::snprintf(b, sizeof b, "%02x", v);
    s += b;
  }
  return s;
}

// FIPS 180-4 examples and RFC 4231 test cases 1, 2, 6 (a key longer than the block is hashed first).
TEST(DaemonCommands, Sha256AndHmacMatchThePublishedVectors) {
  using pmilc::daemon::hmac_sha256;
  pmilc::daemon::Sha256 a;
  a.update("abc", 3);
  EXPECT_EQ(hex(a.finish()), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  pmilc::daemon::Sha256 b;
  const std::string two = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";  // 448 bits: padding spills a block
  b.update(two.data(), two.size());
  EXPECT_EQ(hex(b.finish()), "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  pmilc::daemon::Sha256 m;
  const std::string chunk(1000, 'a');
  for (int i = 0; i < 1000; ++i) m.update(chunk.data(), chunk.size());
  EXPECT_EQ(hex(m.finish()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  const std::string k1(20, '\x0b');
  EXPECT_EQ(hex(hmac_sha256(k1.data(), k1.size(), "Hi There", 8)),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  EXPECT_EQ(hex(hmac_sha256("Jefe", 4, "what do ya want ", 16, "for nothing?", 12)),  // two parts = one message
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
  const std::string k6(131, '\xaa');
  const std::string m6 = "Test Using Larger Than Block-Size Key - Hash Key First";
  EXPECT_EQ(hex(hmac_sha256(k6.data(), k6.size(), m6.data(), m6.size())),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
}

TEST(DaemonCommands, VerifierRejectsForgedReplayedStaleAndUnknown) {
  using pmilc::daemon::CommandVerdict;
  const std::string key = "0123456789abcdef0123456789abcdef";
  const auto nonce = std::filesystem::temp_directory_path() / ("pmilcd-nonce-" + std::to_string(::getpid()));
  std::filesystem::remove(nonce);
  const std::int64_t now = 1'800'000'000'000'000;
  auto make = [&](std::int64_t utime, std::int8_t code, std::string_view channel = "PMILC_COMMAND") {
    std::array<std::uint8_t, pmilc::daemon::kCommandBytes> m{};
    const auto h = static_cast<std::uint64_t>(pmilc_lcm::pmilc_command_t::getHash());
    for (int i = 0; i < 8; ++i) m[i] = static_cast<std::uint8_t>(h >> (56 - 8 * i));
    for (int i = 0; i < 8; ++i) m[8 + i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(utime) >> (56 - 8 * i));
    m[16] = static_cast<std::uint8_t>(code);
    pmilc::daemon::sign_command(key, channel, reinterpret_cast<std::uint8_t(&)[pmilc::daemon::kCommandBytes]>(m));
    return m;
  };
  pmilc::daemon::SignedCommand c;
  {
    pmilc::daemon::CommandVerifier v(key, "PMILC_COMMAND", 5'000'000, nonce);
    auto ok = make(now, 2);
    EXPECT_EQ(v.verify(ok.data(), ok.size(), now, c), CommandVerdict::accepted);
    EXPECT_EQ(c.command, 2);
    EXPECT_EQ(v.verify(ok.data(), ok.size(), now, c), CommandVerdict::replayed);  // the same bytes again
    auto forged = make(now + 10, 2);
    forged[15] ^= 1;  // utime changed after signing
    EXPECT_EQ(v.verify(forged.data(), forged.size(), now, c), CommandVerdict::bad_mac);
    auto other = make(now + 20, 2, "OTHER_COMMAND");  // signed for another daemon's channel
    EXPECT_EQ(v.verify(other.data(), other.size(), now, c), CommandVerdict::bad_mac);
    auto zero = make(0, 2);  // signed, but utime 0
    EXPECT_EQ(v.verify(zero.data(), zero.size(), now, c), CommandVerdict::outside_window);
    auto future = make(now + 6'000'000, 2);
    EXPECT_EQ(v.verify(future.data(), future.size(), now, c), CommandVerdict::outside_window);
    auto code = make(now + 30, 9);  // no command changes constraints or the supervisor: no such code
    EXPECT_EQ(v.verify(code.data(), code.size(), now, c), CommandVerdict::unknown_code);
    EXPECT_EQ(v.verify(ok.data(), ok.size() - 1, now, c), CommandVerdict::malformed);
    auto later = make(now + 40, 1);
    EXPECT_EQ(v.verify(later.data(), later.size(), now, c), CommandVerdict::accepted);
  }
  // The Python sender signs the same bytes (python/pmilc_tools/command_sender.py, computed there:
  // signed_command(key, "PMILC_COMMAND", 2, 1 800 000 000 000 000 µs)): the two implementations agree.
  {
    auto m = make(now, 2);
    std::string mac;
    char b[3];
    for (std::size_t i = 17; i < m.size(); ++i) {
      std::snprintf(b, sizeof b, "%02x", m[i]);
      mac += b;
    }
    EXPECT_EQ(mac, "92ecf95d5e820110d5949743f01f3cfb536776431682f3be86d147304f4954c9");
  }
  // A restart reads the kept nonce: the bytes accepted before stay refused.
  pmilc::daemon::CommandVerifier again(key, "PMILC_COMMAND", 5'000'000, nonce);
  EXPECT_EQ(again.last_nonce(), now + 40);
  auto old = make(now + 40, 1);
  EXPECT_EQ(again.verify(old.data(), old.size(), now, c), CommandVerdict::replayed);
  std::filesystem::remove(nonce);
}

}  // namespace
