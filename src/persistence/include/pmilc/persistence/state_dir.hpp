// The state directory at daemon start-up (issue 19 items 3, 7, 11; issue 17 item 5): checked
// once, before the first tick, so that a directory every save would fail in is refused with one
// line instead of a run that learns and keeps nothing; then held (an advisory lock) for the
// daemon's life, so a second daemon on the same directory is refused instead of both writing.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace pmilc::persistence {

// An exclusive flock(2) on the state directory itself (no lock file beside the state file).
// Released when the daemon exits (or this object is destroyed): a SIGKILLed holder frees it.
class StateDirLock {
 public:
  StateDirLock() = default;
  StateDirLock(const StateDirLock&) = delete;
  StateDirLock& operator=(const StateDirLock&) = delete;
  StateDirLock(StateDirLock&& o) noexcept;
  StateDirLock& operator=(StateDirLock&& o) noexcept;
  ~StateDirLock();

  [[nodiscard]] bool held() const noexcept { return fd_ >= 0; }
  [[nodiscard]] bool created() const noexcept { return created_; }
  // A run that wrote nothing (e.g. --realtime refused) leaves no directory it made: rmdir if
  // this call created it and it is still empty. Releases the lock.
  void release_and_remove_if_created_empty() noexcept;

 private:
  friend std::string open_state_dir(const std::filesystem::path&, std::string_view, std::uint64_t, StateDirLock&);
  int fd_ = -1;
  bool created_ = false;
  std::filesystem::path dir_;
};

// Checks, in this order, and returns "" when usable or ONE line naming the problem:
//   empty path · invalid file name · a missing parent (only the last component is created) ·
//   a symlink on the way owned by another user · an ancestor another user could rename or
//   replace (owned by neither root nor us — as root, by root alone —, or group/other-writable
//   without the sticky bit; sticky is accepted only when the entry below it is ours or root's:
//   OpenSSH's StrictModes walk, judged by owners and mode bits, never by access(2)) · the
//   directory itself (a symlink, not a directory, not ours, group/other-writable even when
//   sticky) · another process holding the lock (its PID named, from /proc/locks) ·
//   `file` existing as anything but a regular file (a FIFO would block open(), a directory or
//   a symlink would fail every save) · a probe file of probe_bytes (the state file's size)
//   written, fsynced and removed (read-only, full, or quota-limited file systems).
// Creates the directory (0700) when its parent exists. On success `lock` holds the directory.
[[nodiscard]] std::string open_state_dir(const std::filesystem::path& dir, std::string_view file,
                                         std::uint64_t probe_bytes, StateDirLock& lock);

// The ancestors' part of the checks above (exposed for the tests): "" or one line.
[[nodiscard]] std::string insecure_ancestor(const std::filesystem::path& dir);

// A symlink on the way to dir (any component but the last) that neither root nor this user
// owns, as one line; "" when there is none (save_state refuses to write through it).
[[nodiscard]] std::string foreign_symlink_on_path(const std::filesystem::path& dir);

// PID holding a lock on the file (dev, ino) per /proc/locks; 0 when unknown.
[[nodiscard]] long lock_holder_pid(std::uint64_t dev, std::uint64_t ino);

}  // namespace pmilc::persistence
