#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>

#include "pmilc/persistence/state_dir.hpp"
#include "pmilc/persistence/state_file.hpp"

namespace fs = std::filesystem;
using namespace pmilc::persistence;
using pmilc::core::ControllerKind;

namespace {
StateExpectation meta() {
  StateExpectation m;
  m.trial_length = 1000;  // N = T/dt = 1 s / 1 ms
  m.channels = 3;         // u_ilc, θ̂1, θ̂2
  m.dt_s = 1e-3;
  m.kind = ControllerKind::rcilc_sampled;
  m.settings_hash = 0x1234'5678'9abc'def0ull;
  return m;
}
// Distinct, trial-dependent content so a mix of two trials is detectable.
LearningState make_state(std::uint64_t trial) {
  LearningState s;
  s.meta = meta();
  s.trial_index = trial;
  s.data.resize(s.meta.trial_length * s.meta.channels);
  for (std::size_t i = 0; i < s.data.size(); ++i) s.data[i] = static_cast<double>(trial) * 1e6 + static_cast<double>(i) * 0.5;
  return s;
}
bool content_is_trial(const LearningState& s, std::uint64_t trial) {
  const LearningState want = make_state(trial);
  return s.trial_index == trial && s.data == want.data;
}

class StateFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/pmilc-state-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    root = tmpl;
    dir = root / "state";
  }
  void TearDown() override { fs::remove_all(root); }
  fs::path file() const { return dir / "learning.state"; }
  void write_bytes(const std::vector<unsigned char>& b) {
    fs::create_directories(dir);
    std::ofstream o(file(), std::ios::binary | std::ios::trunc);
    o.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  fs::path root, dir;
};
}  // namespace

TEST_F(StateFile, RoundTripAndModes) {
  const SaveResult w = save_state(dir, "learning.state", make_state(7));
  ASSERT_TRUE(w.ok) << w.message;
  struct stat st{};
  ASSERT_EQ(stat(dir.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  ASSERT_EQ(stat(file().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(static_cast<std::size_t>(st.st_size), kStateHeaderBytes + 1000 * 3 * 8);
  const LoadResult r = load_state(file(), meta());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(content_is_trial(r.state, 7));
  EXPECT_FALSE(fs::exists(dir / ".learning.state.tmp"));
}

TEST_F(StateFile, HeaderLayoutIsAsDocumented) {
  const auto b = encode_state(make_state(5));
  EXPECT_EQ(std::memcmp(b.data(), "PMILCST", 8), 0);
  auto u64 = [&](std::size_t off) { std::uint64_t v; std::memcpy(&v, b.data() + off, 8); return v; };
  auto u32 = [&](std::size_t off) { std::uint32_t v; std::memcpy(&v, b.data() + off, 4); return v; };
  EXPECT_EQ(u32(8), 1u);
  EXPECT_EQ(u32(12), 80u);
  EXPECT_EQ(u64(16), 1000u);
  EXPECT_EQ(u64(24), 3u);
  double dt;
  std::memcpy(&dt, b.data() + 32, 8);
  EXPECT_EQ(dt, 1e-3);
  EXPECT_EQ(u32(40), 1u);  // rcilc
  EXPECT_EQ(u64(48), 0x1234'5678'9abc'def0ull);
  EXPECT_EQ(u64(56), 5u);
  EXPECT_EQ(u64(64), 24000u);
  // Checksum: FNV-1a 64 of bytes [0,72) then the payload; reference value of FNV-1a("a").
  EXPECT_EQ(fnv1a64(reinterpret_cast<const unsigned char*>("a"), 1), 0xaf63dc4c8601ec8cull);
  std::uint64_t h = fnv1a64(b.data(), 72);
  h = fnv1a64(b.data() + 80, b.size() - 80, h);
  EXPECT_EQ(u64(72), h);
}

TEST_F(StateFile, Missing) {
  const LoadResult r = load_state(file(), meta());
  EXPECT_EQ(r.error, LoadError::missing);
  EXPECT_EQ(r.message, "state file " + file().string() + ": missing (no such file)");
}

TEST_F(StateFile, ZeroLength) {
  write_bytes({});
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::zero_length);
}

TEST_F(StateFile, TruncatedHeaderAndPayload) {
  auto b = encode_state(make_state(1));
  write_bytes(std::vector<unsigned char>(b.begin(), b.begin() + 40));
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::truncated);
  write_bytes(std::vector<unsigned char>(b.begin(), b.end() - 1));
  const LoadResult r = load_state(file(), meta());
  EXPECT_EQ(r.error, LoadError::truncated);
  EXPECT_NE(r.message.find("header declares 24080 B"), std::string::npos) << r.message;
}

TEST_F(StateFile, WrongMagic) {
  auto b = encode_state(make_state(1));
  b[0] = 'X';
  write_bytes(b);
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::bad_magic);
}

TEST_F(StateFile, WrongVersion) {
  // Version 2 is now the θ̂ layout (issue 14), so the unknown version is 3.
  auto b = encode_state(make_state(1));
  b[8] = 3;
  write_bytes(b);
  const LoadResult r = load_state(file(), meta());
  EXPECT_EQ(r.error, LoadError::bad_version);
  EXPECT_NE(r.message.find("format version 3, this build reads 1 and 2"), std::string::npos) << r.message;
  // A version-2 tag on a version-1 header (80 B): its header length is wrong for that version.
  b[8] = 2;
  write_bytes(b);
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::bad_length);
}

TEST_F(StateFile, HugeLengthFieldIsRejectedBeforeAllocating) {
  auto b = encode_state(make_state(1));
  const std::uint64_t huge = 1ull << 62;
  std::memcpy(b.data() + 64, &huge, 8);
  write_bytes(b);
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::bad_length);
  // Huge N with a matching huge length: stopped by the N·C bound.
  b = encode_state(make_state(1));
  const std::uint64_t n = 1ull << 40;
  std::memcpy(b.data() + 16, &n, 8);
  write_bytes(b);
  const LoadResult r = load_state(file(), meta());
  EXPECT_EQ(r.error, LoadError::bad_length);
  EXPECT_NE(r.message.find("exceeds the limit"), std::string::npos) << r.message;
}

TEST_F(StateFile, TrailingBytes) {
  auto b = encode_state(make_state(1));
  b.push_back(0);
  write_bytes(b);
  EXPECT_EQ(load_state(file(), meta()).error, LoadError::bad_length);
}

// Every single bit flipped in a small file (header and payload) is detected, as
// corruption — never accepted, never reported as a settings mismatch.
TEST_F(StateFile, EveryFlippedBitIsCorruption) {
  LearningState s = make_state(3);
  s.meta.trial_length = 4;
  s.meta.channels = 2;
  s.data.assign(8, 1.5);
  StateExpectation m = s.meta;
  const auto good = encode_state(s);
  for (std::size_t byte = 0; byte < good.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto b = good;
      b[byte] ^= static_cast<unsigned char>(1u << bit);
      write_bytes(b);
      const LoadResult r = load_state(file(), m);
      ASSERT_FALSE(r.ok()) << "byte " << byte << " bit " << bit;
      ASSERT_TRUE(is_corruption(r.error)) << "byte " << byte << " bit " << bit << ": " << r.message;
    }
  }
}

// Integrity is not validity: a file with a correct checksum but a NaN/±inf value (a
// foreign writer, a bug) is rejected on load, one line naming where, nothing kept.
TEST_F(StateFile, NonFinitePayloadWithValidChecksumIsRejected) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (const double v : bad) {
    LearningState s = make_state(3);
    s.data[1000 + 17] = v;  // channel 1, phase 17
    write_bytes(encode_state(s));  // encode_state computes a valid checksum
    const LoadResult r = load_state(file(), meta());
    EXPECT_EQ(r.error, LoadError::non_finite) << r.message;
    EXPECT_TRUE(is_corruption(r.error));  // the daemon refuses it like a corrupted file (exit 2, kept)
    EXPECT_NE(r.message.find("channel 1, phase 17"), std::string::npos) << r.message;
    EXPECT_EQ(r.message.find('\n'), std::string::npos);
    EXPECT_TRUE(r.state.data.empty());
  }
  // Huge but finite values are accepted: the header carries no bounds to check them against.
  LearningState s = make_state(3);
  s.data[0] = std::numeric_limits<double>::max();
  write_bytes(encode_state(s));
  EXPECT_TRUE(load_state(file(), meta()).ok());
}

TEST_F(StateFile, MismatchesAreReportedSeparatelyFromCorruption) {
  ASSERT_TRUE(save_state(dir, "learning.state", make_state(2)).ok);
  struct Case {
    StateExpectation m;
    LoadError want;
  };
  std::vector<Case> cases;
  auto m = meta(); m.trial_length = 2000; cases.push_back({m, LoadError::mismatch_trial_length});
  m = meta(); m.channels = 1; cases.push_back({m, LoadError::mismatch_channels});
  m = meta(); m.dt_s = 2e-3; cases.push_back({m, LoadError::mismatch_dt});
  m = meta(); m.kind = ControllerKind::pd_ilc; cases.push_back({m, LoadError::mismatch_kind});
  m = meta(); m.settings_hash ^= 1; cases.push_back({m, LoadError::mismatch_settings_hash});
  for (const auto& c : cases) {
    const LoadResult r = load_state(file(), c.m);
    EXPECT_EQ(r.error, c.want) << r.message;
    EXPECT_TRUE(is_mismatch(r.error));
    EXPECT_FALSE(is_corruption(r.error));
    EXPECT_EQ(r.message.find('\n'), std::string::npos);
    EXPECT_TRUE(r.state.data.empty()) << "nothing sized by a mismatching file is allocated";
  }
}

TEST_F(StateFile, RefusesSymlinks) {
  fs::create_directories(root / "elsewhere");
  fs::create_directories(dir);
  fs::create_symlink(root / "elsewhere" / "target", file());
  SaveResult w = save_state(dir, "learning.state", make_state(1));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("symlink"), std::string::npos) << w.message;
  EXPECT_FALSE(fs::exists(root / "elsewhere" / "target"));
  fs::create_directory_symlink(root / "elsewhere", root / "linkdir");
  w = save_state(root / "linkdir", "learning.state", make_state(1));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("symlink"), std::string::npos) << w.message;
  EXPECT_TRUE(fs::is_empty(root / "elsewhere"));
}

// "linkdir/" must not slip past O_NOFOLLOW (a trailing '/' makes the kernel resolve the last component).
TEST_F(StateFile, RefusesASymlinkedDirectoryGivenWithATrailingSlash) {
  fs::create_directories(root / "elsewhere");
  fs::create_directory_symlink(root / "elsewhere", root / "linkdir");
  const SaveResult w = save_state(root.string() + "/linkdir/", "learning.state", make_state(1));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("symlink"), std::string::npos) << w.message;
  EXPECT_TRUE(fs::is_empty(root / "elsewhere"));
}

// A symlink in a parent component is followed only when root or this user owns it (/var/run -> /run
// is root's); one another user owns is refused with one line naming it, and nothing is written.
TEST_F(StateFile, RefusesAParentSymlinkOwnedByAnotherUser) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to give a symlink to another user (lchown)";
  fs::create_directories(root / "elsewhere");
  fs::create_directory_symlink(root / "elsewhere", root / "foreign");
  ASSERT_EQ(::lchown((root / "foreign").c_str(), 65534, 65534), 0);
  SaveResult w = save_state(root / "foreign" / "state", "learning.state", make_state(1));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("symlink owned by uid 65534"), std::string::npos) << w.message;
  EXPECT_EQ(w.message.find('\n'), std::string::npos);
  EXPECT_TRUE(fs::is_empty(root / "elsewhere")) << "nothing created through the foreign link";
  fs::create_directory_symlink(root / "elsewhere", root / "own");  // root's own link: followed
  w = save_state(root / "own" / "state", "learning.state", make_state(2));
  EXPECT_TRUE(w.ok) << w.message;
  EXPECT_TRUE(fs::exists(root / "elsewhere" / "state" / "learning.state"));
}

// A pre-existing directory that group/others may write is refused for writing with one line naming the
// mode, and nothing is created in it; a 0755 one is used. Sticky (1777, as /tmp) is refused too since
// session 7 (issue 17 item 5): sticky stops others renaming our file, not planting the temp name first.
TEST_F(StateFile, RefusesADirectoryOthersCanWrite) {
  fs::create_directories(dir);
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_all | fs::perms::others_read | fs::perms::others_exec);
  SaveResult w = save_state(dir, "learning.state", make_state(1));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("writable by group or others (mode 0775"), std::string::npos) << w.message;
  EXPECT_EQ(w.message.find('\n'), std::string::npos);
  EXPECT_TRUE(fs::is_empty(dir));
  fs::permissions(dir, fs::perms::all | fs::perms::sticky_bit);  // 1777, as /tmp
  w = save_state(dir, "learning.state", make_state(2));
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.message.find("writable by group or others (mode 1777"), std::string::npos) << w.message;
  EXPECT_TRUE(fs::is_empty(dir));
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                           fs::perms::others_exec);  // 0755
  EXPECT_TRUE(save_state(dir, "learning.state", make_state(3)).ok);
}

// Issue 19 item 4: a valid checksum with finite values beyond what the config permits (1e300,
// u_ilc = −1e6 Pa against a 6e5 Pa valve) is refused like corruption, naming channel and bound.
TEST_F(StateFile, ValuesBeyondTheConfiguredBoundsAreRejected) {
  StateExpectation m = meta();
  m.bounds = {{"u_ilc", 6e5, "valve span"}, {"theta_hat_1", 7e4, "10 theta_bar"}, {"theta_hat_2", 1.2e4, "10 theta_bar"}};
  LearningState s = make_state(0);  // values i·0.5 ≤ 1500: inside every bound
  write_bytes(encode_state(s));
  EXPECT_TRUE(load_state(file(), m).ok());
  for (const auto& [index, v] : {std::pair<std::size_t, double>{17, -1e6}, {1000 + 3, 1e300}, {2999, -1.2e4 * 1.0001}}) {
    LearningState bad = make_state(0);
    bad.data[index] = v;
    write_bytes(encode_state(bad));
    const LoadResult r = load_state(file(), m);
    EXPECT_EQ(r.error, LoadError::out_of_bounds) << r.message;
    EXPECT_TRUE(is_corruption(r.error));
    EXPECT_NE(r.message.find("channel " + std::to_string(index / 1000) + " (" + m.bounds[index / 1000].name + "), phase " +
                             std::to_string(index % 1000)),
              std::string::npos)
        << r.message;
    EXPECT_EQ(r.message.find('\n'), std::string::npos);
    EXPECT_TRUE(r.state.data.empty());
  }
}

// Issue 19 item 5: trial index 2^63 − 1 (valid checksum) wrapped the next trial negative and
// stopped every save; an index beyond 2^53 is refused at load, 2^53 itself is accepted.
TEST_F(StateFile, TrialIndexBeyondTheLimitIsRejected) {
  LearningState s = make_state(1);
  s.trial_index = std::numeric_limits<std::int64_t>::max();
  write_bytes(encode_state(s));
  LoadResult r = load_state(file(), meta());
  EXPECT_EQ(r.error, LoadError::bad_trial_index) << r.message;
  EXPECT_TRUE(is_corruption(r.error));
  EXPECT_NE(r.message.find("9223372036854775807"), std::string::npos) << r.message;
  s.trial_index = kMaxTrialIndex;
  write_bytes(encode_state(s));
  EXPECT_TRUE(load_state(file(), meta()).ok());
}

// Issue 19 item 11: a FIFO under the state file's name is "not a regular file" at once (it blocked
// open() forever).
TEST_F(StateFile, FifoIsRefusedWithoutBlocking) {
  fs::create_directories(dir);
  ASSERT_EQ(::mkfifo(file().c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  const LoadResult r = load_state(file(), meta());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_EQ(r.error, LoadError::unreadable) << r.message;
  EXPECT_NE(r.message.find("not a regular file"), std::string::npos) << r.message;
}

// Issue 19 items 3, 7 and issue 17 item 5 on the library call the daemon makes at start-up.
TEST_F(StateFile, StateDirIsLockedProbedAndItsAncestorsChecked) {
  StateDirLock a, b;
  EXPECT_EQ(open_state_dir(dir, "learning.state", 12080, a), "");
  EXPECT_TRUE(a.held() && a.created());
  EXPECT_TRUE(fs::is_empty(dir)) << "the probe file is removed";
  const std::string second = open_state_dir(dir, "learning.state", 12080, b);
  EXPECT_NE(second.find("in use by another pmilcd (PID " + std::to_string(::getpid()) + " holds its lock)"),
            std::string::npos)
      << second;
  EXPECT_FALSE(b.held());
  a = StateDirLock{};  // released
  EXPECT_EQ(open_state_dir(dir, "learning.state", 12080, b), "");
  b.release_and_remove_if_created_empty();
  EXPECT_TRUE(fs::exists(dir)) << "b did not create it: kept";
  // Ancestors (issue 17 item 5, OpenSSH StrictModes): group/other-writable without sticky refused, in
  // one line naming the directory and who else can write it; sticky with our entry below accepted (/tmp).
  // The verdict comes from owners and mode bits, never from access(2): as root (this test's usual
  // user here) every directory is writable, so a "can I write?" check would pass everything.
  const fs::path open_dir = root / "open";
  fs::create_directories(open_dir / "mine");
  fs::permissions(open_dir, fs::perms::all);
  std::string why = insecure_ancestor(open_dir / "mine" / "state");
  EXPECT_NE(why.find("ancestor directory " + open_dir.string() + " is writable by every user (mode 0777, no sticky bit)"),
            std::string::npos)
      << why;
  EXPECT_NE(why.find("chmod go-w " + open_dir.string()), std::string::npos) << why;
  EXPECT_EQ(why.find('\n'), std::string::npos);
  fs::permissions(open_dir, fs::perms::owner_all | fs::perms::group_all);  // 0770
  why = insecure_ancestor(open_dir / "mine" / "state");
  struct stat open_st {};
  ASSERT_EQ(::stat(open_dir.c_str(), &open_st), 0);  // its group: ours, or the parent's under a setgid parent
  EXPECT_NE(why.find("is writable by the members of group gid " + std::to_string(open_st.st_gid)), std::string::npos) << why;
  EXPECT_NE(why.find("chmod g-w " + open_dir.string()), std::string::npos) << why;
  fs::permissions(open_dir, fs::perms::all);
  StateDirLock c;
  EXPECT_NE(open_state_dir(open_dir / "mine" / "state", "learning.state", 1, c), "");
  EXPECT_FALSE(fs::exists(open_dir / "mine" / "state")) << "nothing created under a refused ancestor";
  fs::permissions(open_dir, fs::perms::all | fs::perms::sticky_bit);
  EXPECT_EQ(insecure_ancestor(open_dir / "mine" / "state"), "");
  EXPECT_EQ(insecure_ancestor(open_dir / "new"), "") << "a sticky parent, the state dir to be created by us";
  // The state directory itself: no other writer, sticky or not (others could plant the temp file).
  fs::create_directories(open_dir / "shared");
  fs::permissions(open_dir / "shared", fs::perms::all | fs::perms::sticky_bit);
  why = open_state_dir(open_dir / "shared", "learning.state", 1, c);
  EXPECT_NE(why.find("is writable by every user (mode 1777): they could plant or replace its files"), std::string::npos) << why;
  EXPECT_FALSE(c.held());
  if (::geteuid() == 0) {  // root: chown makes the other user; only root-owned directories are trusted
    ASSERT_EQ(::chown((open_dir / "mine").c_str(), 65534, 65534), 0);
    why = insecure_ancestor(open_dir / "mine" / "state");
    EXPECT_NE(why.find("owned by uid 65534"), std::string::npos) << why;
    EXPECT_NE(why.find("running as root: only root-owned directories are trusted"), std::string::npos) << why;
    fs::create_directories(open_dir / "theirs");
    ASSERT_EQ(::chown((open_dir / "theirs").c_str(), 65534, 65534), 0);
    why = insecure_ancestor(open_dir / "theirs");  // an existing state dir of another user's below the sticky dir
    EXPECT_NE(why.find("sticky, but " + (open_dir / "theirs").string() + " below it is owned by uid 65534"),
              std::string::npos)
        << why;
  } else {
    std::printf("foreign-owned ancestors not checked: chown needs root\n");
  }
  // Missing parent, empty path, a directory as the state file: refused, nothing created.
  EXPECT_NE(open_state_dir(root / "no" / "such", "learning.state", 1, c).find("does not exist"), std::string::npos);
  EXPECT_NE(open_state_dir("", "learning.state", 1, c).find("empty path"), std::string::npos);
  fs::create_directories(root / "d" / "learning.state");
  EXPECT_NE(open_state_dir(root / "d", "learning.state", 1, c).find("is a directory, not a regular file"), std::string::npos);
}

TEST_F(StateFile, LearningMemoryRoundTrip) {
  pmilc::core::LearningMemory mem(4, 3);
  for (std::size_t k = 0; k < 4; ++k)
    for (std::size_t c = 0; c < 3; ++c) mem.previous_trial_mutable()(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(c)) = static_cast<double>(10 * k + c);
  StateExpectation m = meta();
  const LearningState s = snapshot_previous(mem, m, 9);
  EXPECT_EQ(s.data[1 * 4 + 2], 21.0);  // column-major: channel 1, phase 2
  pmilc::core::LearningMemory back(4, 3);
  ASSERT_TRUE(restore_previous(s, back));
  EXPECT_EQ(back.previous(3, 2), 32.0);
  pmilc::core::LearningMemory wrong(5, 3);
  EXPECT_FALSE(restore_previous(s, wrong));
}

// A child writes trials 1, 2, 3 … in a loop; it is SIGKILLed at random points.
// After every kill the file must load and hold one complete trial, never older
// than the last one seen. (Process crash, not power loss: the page cache survives.)
TEST_F(StateFile, SigkillDuringWritesAlwaysLeavesALoadableFile) {
  ASSERT_TRUE(save_state(dir, "learning.state", make_state(0)).ok);
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> delay_us(0, 3000);
  std::uint64_t last_seen = 0, start_trial = 1;
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::seconds(40);
  int iterations = 0;
  for (; iterations < 60 && std::chrono::steady_clock::now() < t_end; ++iterations) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (std::uint64_t t = start_trial;; ++t)
        if (!save_state(dir, "learning.state", make_state(t)).ok) _exit(3);
    }
    usleep(static_cast<useconds_t>(500 + delay_us(rng)));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer failed on its own, status " << status;
    const LoadResult r = load_state(file(), meta());
    ASSERT_TRUE(r.ok()) << "iteration " << iterations << ": " << r.message;
    ASSERT_TRUE(content_is_trial(r.state, r.state.trial_index)) << "mixed content at iteration " << iterations;
    ASSERT_GE(r.state.trial_index, last_seen);
    last_seen = r.state.trial_index;
    start_trial = last_seen + 1;
  }
  EXPECT_GE(iterations, 50);
  EXPECT_GT(last_seen, 0u) << "the writer never completed a write";
}

// [controller.theta] (issue 14): θ̂ beside the buffers, as format version 2 (header 128 B); a file
// without θ̂ stays version 1 byte for byte; a θ̂ outside the configured box is refused like corruption.
namespace {
ThetaBounds theta_box() { return ThetaBounds{0.85, 1.15, 0.75, 1.25, 0.005, 0.02}; }
LearningState theta_state(std::uint64_t trial, double K) {
  LearningState s = make_state(trial);
  s.theta = ThetaState{K, 0.93, 0.0125, 7, 9};
  return s;
}
}  // namespace

TEST_F(StateFile, ThetaRoundTripAsVersion2) {
  ASSERT_TRUE(save_state(dir, "learning.state", theta_state(12, 1.07)).ok);
  EXPECT_EQ(fs::file_size(file()), kStateHeaderBytesTheta + 1000 * 3 * 8);
  StateExpectation e = meta();
  e.theta = theta_box();
  const LoadResult r = load_state(file(), e);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(content_is_trial(r.state, 12));
  ASSERT_TRUE(r.state.theta.has_value());
  EXPECT_EQ(r.state.theta->spring_scale, 1.07);
  EXPECT_EQ(r.state.theta->damping_scale, 0.93);
  EXPECT_EQ(r.state.theta->lag_s, 0.0125);
  EXPECT_EQ(r.state.theta->fitted_trial, 7);
  EXPECT_EQ(r.state.theta->applied_trial, 9);
  // Without θ̂ the encoding is version 1, exactly the old layout (80 B header).
  const std::vector<unsigned char> v1 = encode_state(make_state(12));
  EXPECT_EQ(v1.size(), kStateHeaderBytes + 1000 * 3 * 8);
  std::uint32_t version = 0;
  std::memcpy(&version, v1.data() + 8, 4);
  EXPECT_EQ(version, kStateFormatVersion);
}

TEST_F(StateFile, Version1FileLoadsWithoutTheta) {
  ASSERT_TRUE(save_state(dir, "learning.state", make_state(5)).ok);
  StateExpectation e = meta();
  e.theta = theta_box();
  const LoadResult r = load_state(file(), e);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_FALSE(r.state.theta.has_value());  // the daemon says so and starts θ̂ from the configured model
  EXPECT_TRUE(content_is_trial(r.state, 5));
}

TEST_F(StateFile, ThetaOutsideTheBoxOrNonFiniteIsRefused) {
  StateExpectation e = meta();
  e.theta = theta_box();
  ASSERT_TRUE(save_state(dir, "learning.state", theta_state(3, 1.2)).ok);  // K 1.2 > 1.15
  LoadResult r = load_state(file(), e);
  EXPECT_EQ(r.error, LoadError::out_of_bounds) << r.message;
  EXPECT_TRUE(is_corruption(r.error));
  EXPECT_NE(r.message.find("[controller.theta] box"), std::string::npos) << r.message;
  ASSERT_TRUE(save_state(dir, "learning.state", theta_state(3, std::nan(""))).ok);
  r = load_state(file(), e);
  EXPECT_EQ(r.error, LoadError::non_finite) << r.message;
}

TEST_F(StateFile, EveryFlippedBitOfTheThetaSectionIsCorruption) {
  const std::vector<unsigned char> good = encode_state(theta_state(4, 1.0));
  StateExpectation e = meta();
  e.theta = theta_box();
  for (std::size_t byte = 80; byte < kStateHeaderBytesTheta; ++byte) {
    std::vector<unsigned char> b = good;
    b[byte] ^= 0x10;
    write_bytes(b);
    const LoadResult r = load_state(file(), e);
    EXPECT_EQ(r.error, LoadError::checksum) << "byte " << byte << ": " << r.message;
  }
}
