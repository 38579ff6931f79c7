#include "pmilc/daemon/command_auth.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "pmilc/daemon/hmac_sha256.hpp"
#include "pmilc/daemon/state_store.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"

namespace pmilc::daemon {

std::string read_token_file(const std::string& path) {
  const std::string where = "pmilcd: commands.token_file = " + path + ": ";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0)
    throw StartupError(where + std::strerror(errno) + (errno == ELOOP ? " (a symlink is refused)" : ""));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw StartupError(where + "not a regular file");
  }
  if (st.st_uid != ::geteuid()) {
    ::close(fd);
    throw StartupError(where + "owned by uid " + std::to_string(st.st_uid) + ", not by the daemon's user (uid " +
                       std::to_string(::geteuid()) + ")");
  }
  if ((st.st_mode & 077) != 0) {
    ::close(fd);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw StartupError(where + "mode " + mode + " lets group/others read it; chmod 600 it");
  }
  char buf[512];
  const ssize_t n = ::read(fd, buf, sizeof buf);
  ::close(fd);
  if (n < 0) throw StartupError(where + std::strerror(errno));
  std::string tok(buf, static_cast<std::size_t>(n));
  if (const auto nl = tok.find_first_of("\r\n"); nl != std::string::npos) tok.resize(nl);
  if (tok.size() < kMinSecretChars)
    throw StartupError(where + "the secret (first line) must have at least " + std::to_string(kMinSecretChars) +
                       " characters (e.g. head -c 32 /dev/urandom | base64)");
  return tok;
}

namespace {
std::uint64_t be64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}
constexpr std::size_t kSigned = 17;  // fingerprint, utime, command

Digest256 mac_of(std::string_view secret, std::string_view channel, const std::uint8_t* signed_bytes) noexcept {
  // channel || 0x00 || bytes: a command signed for one daemon's channel is not valid on another's.
  std::uint8_t head[256 + 1 + kSigned];
  const std::size_t cn = std::min<std::size_t>(channel.size(), 256);
  std::memcpy(head, channel.data(), cn);
  head[cn] = 0;
  std::memcpy(head + cn + 1, signed_bytes, kSigned);
  return hmac_sha256(secret.data(), secret.size(), head, cn + 1 + kSigned);
}
}  // namespace

bool decode_command(const void* data, std::size_t size, SignedCommand& out) noexcept {
  if (size != kCommandBytes) return false;
  const auto* b = static_cast<const std::uint8_t*>(data);
  if (be64(b) != static_cast<std::uint64_t>(pmilc_lcm::pmilc_command_t::getHash())) return false;
  out.utime_us = static_cast<std::int64_t>(be64(b + 8));
  out.command = static_cast<std::int8_t>(b[16]);
  out.signed_bytes = b;
  out.mac = b + kSigned;
  return true;
}

void sign_command(std::string_view secret, std::string_view channel, std::uint8_t (&msg)[kCommandBytes]) noexcept {
  const Digest256 d = mac_of(secret, channel, msg);
  std::memcpy(msg + kSigned, d.data(), d.size());
}

const char* to_string(CommandVerdict v) noexcept {
  switch (v) {
    case CommandVerdict::accepted: return "accepted";
    case CommandVerdict::malformed: return "malformed";
    case CommandVerdict::bad_mac: return "bad MAC";
    case CommandVerdict::outside_window: return "utime outside the window";
    case CommandVerdict::replayed: return "replayed (utime not above the last accepted)";
    case CommandVerdict::unknown_code: return "unknown command code";
    case CommandVerdict::not_persisted: return "its nonce could not be kept";
    case CommandVerdict::busy: return "the loop's command queue was full";
  }
  return "?";
}

CommandVerifier::CommandVerifier(std::string secret, std::string channel, std::int64_t max_age_us,
                                 std::filesystem::path nonce_file)
    : secret_(std::move(secret)), channel_(std::move(channel)), max_age_us_(max_age_us), file_(std::move(nonce_file)) {
  if (file_.empty()) return;
  const int fd = ::open(file_.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0 && errno == ENOENT) return;
  char buf[64] = {};
  const ssize_t n = fd >= 0 ? ::read(fd, buf, sizeof buf - 1) : -1;
  if (fd >= 0) ::close(fd);
  char* end = nullptr;
  const long long v = n > 0 ? std::strtoll(buf, &end, 10) : 0;
  if (n > 0 && end != buf && (*end == '\n' || *end == '\0') && v > 0) {
    last_ = v;
    return;
  }
  // Unreadable or not a number: accept nothing signed before now (a replay of older bytes stays refused).
  last_ = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  note_ = "pmilcd: warning: " + file_.string() + " unreadable or malformed; commands signed before this start are refused";
}

bool CommandVerifier::persist(std::int64_t nonce) {
  if (file_.empty()) return true;
  const std::filesystem::path tmp = file_.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    persist_error_ = tmp.string() + ": " + std::strerror(errno);
    return false;
  }
  const std::string text = std::to_string(nonce) + "\n";
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), file_.c_str()) != 0) {
    persist_error_ = file_.string() + ": " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return false;
  }
  return true;
}

CommandVerdict CommandVerifier::verify(const void* data, std::size_t size, std::int64_t now_epoch_us, SignedCommand& c) {
  if (!decode_command(data, size, c)) return CommandVerdict::malformed;
  const Digest256 want = mac_of(secret_, channel_, c.signed_bytes);
  if (!digest_equal(want.data(), c.mac)) return CommandVerdict::bad_mac;
  if (c.utime_us < now_epoch_us - max_age_us_ || c.utime_us > now_epoch_us + max_age_us_)
    return CommandVerdict::outside_window;
  if (c.utime_us <= last_) return CommandVerdict::replayed;
  if (c.command < pmilc_lcm::pmilc_command_t::COMMAND_RESET_TRIP || c.command > pmilc_lcm::pmilc_command_t::COMMAND_SAVE_NOW)
    return CommandVerdict::unknown_code;
  // Kept before the command acts: a crash right after it cannot let the same bytes act twice. A failed
  // write refuses the command (it could be replayed after a restart).
  if (!persist(c.utime_us)) return CommandVerdict::not_persisted;
  last_ = c.utime_us;
  return CommandVerdict::accepted;
}

}  // namespace pmilc::daemon
