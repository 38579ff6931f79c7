// The operator command channel's shared secret (issue 7 threat model: LCM has no
// authentication). The token file must be a regular file owned by the daemon's user,
// not a symlink, with no group/other permission bits; its first line is the token.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace pmilc_lcm {
class pmilc_command_t;
}

namespace pmilc::daemon {

// Throws StartupError (one line) if the file is missing, a symlink, not ours, readable
// by group/others, or holds an empty token (< 16 characters is refused too).
[[nodiscard]] std::string read_token_file(const std::string& path);

// Constant-time comparison (no early exit on the first differing byte).
[[nodiscard]] bool token_matches(std::string_view expected, std::string_view given) noexcept;

// Decodes one whole PMILC_COMMAND message; false for anything malformed (wrong hash,
// short, trailing bytes, token length field not exactly the rest). Never throws, never
// reads past size: lcm-gen's string decode throws std::length_error on a token length
// <= 0 (escaping the LCM callback: std::terminate) and reads ~2 GiB past the buffer on
// INT32_MIN (signed overflow) — both found by test/fuzz/fuzz_lcm_decode.
[[nodiscard]] bool decode_command(const void* data, std::size_t size, pmilc_lcm::pmilc_command_t& out) noexcept;

}  // namespace pmilc::daemon
