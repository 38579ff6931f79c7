#include "pmilc/persistence/state_dir.hpp"

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

namespace pmilc::persistence {

namespace fs = std::filesystem;

namespace {

std::string mode_text(mode_t m) {
  char b[8];
  std::snprintf(b, sizeof b, "%04o", static_cast<unsigned>(m & 07777));
  return b;
}

// Trusted: root and this user. As root that is root alone: a directory owned by the user who ran
// sudo is another user's (its owner could swap what root then reads and drives the valve with).
bool trusted_owner(uid_t uid) { return uid == 0 || uid == ::geteuid(); }

std::string user_text(uid_t uid) {
  std::string t = "uid " + std::to_string(uid);
  struct passwd pw {}, *res = nullptr;
  char buf[1024];
  if (::getpwuid_r(uid, &pw, buf, sizeof buf, &res) == 0 && res != nullptr) t += " (" + std::string(pw.pw_name) + ")";
  return t;
}

std::string group_text(gid_t gid) {
  std::string t = "gid " + std::to_string(gid);
  struct group gr {}, *res = nullptr;
  char buf[4096];
  if (::getgrgid_r(gid, &gr, buf, sizeof buf, &res) == 0 && res != nullptr) t += " (" + std::string(gr.gr_name) + ")";
  return t;
}

// The other writer a mode lets in, for the refusal line: "every user" (o+w) or "group …" (g+w).
std::string other_writer(const struct stat& st) {
  return (st.st_mode & S_IWOTH) != 0 ? std::string("every user") : "the members of group " + group_text(st.st_gid);
}

std::string chmod_hint(const struct stat& st) { return (st.st_mode & S_IWOTH) != 0 ? "chmod go-w" : "chmod g-w"; }

std::string not_trusted_text(uid_t uid) {
  return user_text(uid) + (::geteuid() == 0 ? " (running as root: only root-owned directories are trusted)"
                                            : " (neither root nor this user, " + user_text(::geteuid()) + ")");
}

// Drops trailing '/' ("dir/" would resolve a symlinked last component despite O_NOFOLLOW).
fs::path without_trailing_slash(fs::path p) {
  while (!p.has_filename() && p.has_relative_path()) p = p.parent_path();
  return p;
}

}  // namespace

StateDirLock::StateDirLock(StateDirLock&& o) noexcept : fd_(o.fd_), created_(o.created_), dir_(std::move(o.dir_)) {
  o.fd_ = -1;
  o.created_ = false;
}

StateDirLock& StateDirLock::operator=(StateDirLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    created_ = o.created_;
    dir_ = std::move(o.dir_);
    o.fd_ = -1;
    o.created_ = false;
  }
  return *this;
}

StateDirLock::~StateDirLock() {
  if (fd_ >= 0) ::close(fd_);
}

void StateDirLock::release_and_remove_if_created_empty() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (created_) (void)::rmdir(dir_.c_str());  // fails (and keeps it) unless empty
  created_ = false;
}

std::string foreign_symlink_on_path(const fs::path& dir) {
  std::error_code ec;
  const fs::path abs = fs::absolute(dir, ec);
  if (ec) return {};
  fs::path prefix;
  const auto n = static_cast<std::size_t>(std::distance(abs.begin(), abs.end()));
  std::size_t i = 0;
  for (const auto& part : abs) {
    if (++i == n) break;  // the last component: opened with O_NOFOLLOW
    prefix /= part;
    struct stat st {};
    if (::lstat(prefix.c_str(), &st) == 0 && S_ISLNK(st.st_mode) && !trusted_owner(st.st_uid))
      return "path component " + prefix.string() + " is a symlink owned by uid " + std::to_string(st.st_uid) +
             " (neither root nor this user), refusing to write through it";
  }
  return {};
}

std::string insecure_ancestor(const fs::path& dir) {
  std::error_code ec;
  const fs::path abs = without_trailing_slash(fs::absolute(dir, ec));
  if (ec) return "cannot resolve " + dir.string() + ": " + ec.message();
  // The real directories above it (symlinks on the way were judged by foreign_symlink_on_path).
  const fs::path parent = fs::canonical(abs.parent_path(), ec);
  if (ec) return {};  // reported as a missing parent by the caller
  std::vector<fs::path> chain;
  for (fs::path p = parent;; p = p.parent_path()) {
    chain.push_back(p);
    if (p == p.root_path() || p.empty()) break;
  }
  // chain: parent … "/"; the entry below chain[i] is chain[i-1] (or the state dir for i = 0).
  for (std::size_t i = 0; i < chain.size(); ++i) {
    const fs::path& a = chain[i];
    struct stat st {};
    if (::stat(a.c_str(), &st) != 0) return "cannot stat ancestor " + a.string() + ": " + std::strerror(errno);
    if (!trusted_owner(st.st_uid))
      return "ancestor directory " + a.string() + " is owned by " + not_trusted_text(st.st_uid) +
             ": its owner could replace the state directory";
    if ((st.st_mode & (S_IWGRP | S_IWOTH)) == 0) continue;
    // Group/other-writable: safe only with the sticky bit and an entry below that we (or root)
    // own, which its other writers then cannot rename or delete (as /tmp/<ours>). The ancestor's
    // own owner is trusted (checked above), so a sticky directory of another user never passes.
    struct stat below {};
    const fs::path child = i == 0 ? abs : chain[i - 1];
    const bool child_seen = ::lstat(child.c_str(), &below) == 0;
    const bool child_ok = child_seen ? trusted_owner(below.st_uid) : errno == ENOENT;  // ENOENT: created by us next
    if ((st.st_mode & S_ISVTX) != 0 && child_ok) continue;
    const std::string child_owner = child_seen ? "owned by " + user_text(below.st_uid) : std::string("not checkable");
    return "ancestor directory " + a.string() + " is writable by " + other_writer(st) + " (mode " + mode_text(st.st_mode) +
           ((st.st_mode & S_ISVTX) != 0 ? ", sticky, but " + child.string() + " below it is " + child_owner
                                        : ", no sticky bit") +
           "): they could replace the state directory; " + chmod_hint(st) + " " + a.string();
  }
  return {};
}

long lock_holder_pid(std::uint64_t dev, std::uint64_t ino) {
  std::ifstream f("/proc/locks");
  char want[64];
  std::snprintf(want, sizeof want, "%02x:%02x:%llu", major(static_cast<dev_t>(dev)), minor(static_cast<dev_t>(dev)),
                static_cast<unsigned long long>(ino));
  std::string line;
  while (std::getline(f, line)) {
    if (line.find("->") != std::string::npos) continue;  // a waiter, not the holder
    std::istringstream in(line);
    std::string id, type, mode, rw, dev_ino;
    long pid = 0;
    if (in >> id >> type >> mode >> rw >> pid >> dev_ino && dev_ino == want) return pid;
  }
  return 0;
}

std::string open_state_dir(const fs::path& dir_as_given, std::string_view file, std::uint64_t probe_bytes,
                           StateDirLock& lock) {
  if (dir_as_given.empty()) return "the state directory is an empty path (persistence.dir / --state-dir)";
  const std::string name(file);
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    return "persistence.file = \"" + name + "\" is not a plain file name";
  const fs::path dir = without_trailing_slash(dir_as_given);
  const std::string where = "state directory " + dir.string() + ": ";
  std::error_code ec;
  const fs::path abs = fs::absolute(dir, ec);
  if (ec) return where + ec.message();
  const fs::path parent = abs.parent_path();
  struct stat st {};
  if (::stat(parent.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    return where + "its parent " + parent.string() + " does not exist or is not a directory (pmilcd creates only the "
                   "last component, mode 0700)";
  if (std::string why = foreign_symlink_on_path(abs); !why.empty()) return where + why;
  if (std::string why = insecure_ancestor(abs); !why.empty()) return where + why;

  bool created = false;
  if (::mkdir(abs.c_str(), 0700) == 0) {
    created = true;
  } else if (errno != EEXIST) {
    return where + "cannot create it: " + std::strerror(errno);
  }
  StateDirLock l;
  // Any refusal from here on leaves no directory behind that this call created.
  auto refuse = [&l](std::string why) {
    l.release_and_remove_if_created_empty();
    return why;
  };
  l.created_ = created;
  l.dir_ = abs;
  l.fd_ = ::open(abs.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (l.fd_ < 0) {
    const int e = errno;
    return refuse(where + (e == ELOOP || e == ENOTDIR ? "is a symlink or not a directory" : std::string("cannot open: ") + std::strerror(e)));
  }
  if (::fstat(l.fd_, &st) != 0) return refuse(where + "cannot stat: " + std::strerror(errno));
  if (!trusted_owner(st.st_uid)) return refuse(where + "is owned by " + not_trusted_text(st.st_uid));
  // The directory itself: no other writer at all, sticky or not (sticky keeps others from renaming
  // our files, not from planting the save's temp name or command.nonce first: every save would fail).
  if ((st.st_mode & (S_IWGRP | S_IWOTH)) != 0)
    return refuse(where + "is writable by " + other_writer(st) + " (mode " + mode_text(st.st_mode) +
           "): they could plant or replace its files; " + chmod_hint(st) + " " + abs.string());
  if (::flock(l.fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    if (e != EWOULDBLOCK) return refuse(where + "cannot lock it: " + std::strerror(e));
    const long pid = lock_holder_pid(st.st_dev, st.st_ino);
    return refuse(where + "in use by another pmilcd (" + (pid > 0 ? "PID " + std::to_string(pid) : std::string("PID unknown")) +
           " holds its lock); one daemon per state directory");
  }
  struct stat fst {};
  if (::fstatat(l.fd_, name.c_str(), &fst, AT_SYMLINK_NOFOLLOW) == 0 && !S_ISREG(fst.st_mode)) {
    const char* what = S_ISLNK(fst.st_mode) ? "a symlink" : S_ISDIR(fst.st_mode) ? "a directory"
                       : S_ISFIFO(fst.st_mode) ? "a FIFO" : S_ISSOCK(fst.st_mode) ? "a socket" : "a device or special file";
    return refuse(where + name + " is " + what + ", not a regular file; refusing (move it away)");
  }
  // Probe: as many bytes as a state file, written, fsynced and removed, as a save would.
  const std::string probe = "." + name + ".probe";
  (void)::unlinkat(l.fd_, probe.c_str(), 0);
  const int pf = ::openat(l.fd_, probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (pf < 0) return refuse(where + "not writable: " + std::strerror(errno));
  std::vector<unsigned char> zeros(64 * 1024, 0);
  int err = 0;
  for (std::uint64_t left = probe_bytes; left > 0 && err == 0;) {
    const std::size_t take = left < zeros.size() ? static_cast<std::size_t>(left) : zeros.size();
    const ssize_t w = ::write(pf, zeros.data(), take);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) err = w < 0 ? errno : EIO;
    else left -= static_cast<std::uint64_t>(w);
  }
  if (err == 0 && ::fsync(pf) != 0) err = errno;
  if (::close(pf) != 0 && err == 0) err = errno;
  (void)::unlinkat(l.fd_, probe.c_str(), 0);
  if (err == 0 && ::fsync(l.fd_) != 0) err = errno;
  if (err != 0)
    return refuse(where + "a " + std::to_string(probe_bytes) + " B probe file (the state file's size) could not be written: " +
           std::strerror(err));
  lock = std::move(l);
  return {};
}

}  // namespace pmilc::persistence
