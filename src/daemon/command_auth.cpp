#include "pmilc/daemon/command_auth.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

#include "pmilc/daemon/state_store.hpp"
#include "pmilc_lcm/pmilc_command_t.hpp"

namespace pmilc::daemon {

std::string read_token_file(const std::string& path) {
  const std::string where = "pmilcd: commands.token_file = " + path + ": ";
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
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
  if (tok.size() < 16) throw StartupError(where + "the token (first line) must have at least 16 characters");
  return tok;
}

bool token_matches(std::string_view expected, std::string_view given) noexcept {
  unsigned diff = expected.size() == given.size() ? 0u : 1u;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const unsigned char g = i < given.size() ? static_cast<unsigned char>(given[i]) : 0u;
    diff |= static_cast<unsigned>(static_cast<unsigned char>(expected[i]) ^ g);
  }
  return diff == 0;
}

bool decode_command(const void* data, std::size_t size, pmilc_lcm::pmilc_command_t& out) noexcept {
  // Layout: hash(8) utime(8) command(1) token length incl. NUL (int32, big-endian) token.
  // lcm-gen's decode computes `len - 1` unchecked: len = INT32_MIN overflows to INT32_MAX
  // and reads 2 GiB past the buffer; len <= 0 throws std::length_error. Check it first.
  constexpr std::size_t kFixed = 8 + 8 + 1 + 4;
  if (size < kFixed + 1 || size > 65536) return false;  // a command is < 600 B
  const auto* b = static_cast<const unsigned char*>(data);
  const std::uint32_t len = (std::uint32_t{b[17]} << 24) | (std::uint32_t{b[18]} << 16) | (std::uint32_t{b[19]} << 8) | b[20];
  if (len != size - kFixed) return false;  // >= 1 and exactly the rest of the message
  try {
    return out.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (...) {  // std::bad_alloc
    return false;
  }
}

}  // namespace pmilc::daemon
