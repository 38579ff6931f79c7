// The operator command channel's authentication (issue 19 item 1; docs/lcm.md "Commands").
// LCM has no authentication and any local process can read the multicast group, so a command
// carries no secret: it carries HMAC-SHA256(secret, channel || 0x00 || its first 17 bytes), with
// the per-daemon secret from commands.token_file. Its utime is the nonce: accepted only within
// max_age of the daemon's clock and above every utime accepted before, which is kept in a file
// in the state dir (the daemon holds that dir's lock), so sniffed bytes replayed later — also
// after a restart — and a changed utime (the MAC no longer matches) are rejected.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace pmilc::daemon {

// Throws StartupError (one line) if the file is missing, a symlink, not ours, readable by
// group/others, or its secret (the first line) has fewer than kMinSecretChars characters.
inline constexpr std::size_t kMinSecretChars = 32;
[[nodiscard]] std::string read_token_file(const std::string& path);

// A decoded, not yet verified command (the 49-byte pmilc_command_t).
struct SignedCommand {
  std::int64_t utime_us = 0;
  std::int8_t command = 0;
  const std::uint8_t* signed_bytes = nullptr;  // the 17 bytes the MAC covers (into the message)
  const std::uint8_t* mac = nullptr;           // 32 bytes (into the message)
};
inline constexpr std::size_t kCommandBytes = 8 + 8 + 1 + 32;

// The whole message, or false for anything malformed (wrong size or type fingerprint). Never reads
// past size. The pointers point into data.
[[nodiscard]] bool decode_command(const void* data, std::size_t size, SignedCommand& out) noexcept;

// What the sender signs (the Python sender does the same: python/pmilc_tools/command_sender.py).
void sign_command(std::string_view secret, std::string_view channel, std::uint8_t (&msg)[kCommandBytes]) noexcept;

enum class CommandVerdict : std::uint8_t { accepted, malformed, bad_mac, outside_window, replayed, unknown_code,
                                          not_persisted, busy };
[[nodiscard]] const char* to_string(CommandVerdict v) noexcept;

// Verifies commands for one channel; the telemetry thread's (one thread). Persists the last accepted
// nonce to nonce_file (tmp + fsync + rename) before a command is acted on.
class CommandVerifier {
 public:
  // nonce_file empty: nothing persisted (tests). A missing file: none accepted yet; an unreadable or
  // malformed one: the daemon's start time (nothing signed before it is accepted), and note() says so.
  CommandVerifier(std::string secret, std::string channel, std::int64_t max_age_us, std::filesystem::path nonce_file);
  [[nodiscard]] CommandVerdict verify(const void* data, std::size_t size, std::int64_t now_epoch_us, SignedCommand& out);
  [[nodiscard]] std::int64_t last_nonce() const noexcept { return last_; }
  [[nodiscard]] const std::string& note() const noexcept { return note_; }
  [[nodiscard]] const std::string& persist_error() const noexcept { return persist_error_; }

 private:
  bool persist(std::int64_t nonce);
  std::string secret_, channel_;
  std::int64_t max_age_us_;
  std::filesystem::path file_;
  std::int64_t last_ = 0;
  std::string note_, persist_error_;
};

}  // namespace pmilc::daemon
