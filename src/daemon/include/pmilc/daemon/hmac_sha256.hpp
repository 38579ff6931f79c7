// SHA-256 (FIPS 180-4) and HMAC-SHA256 (RFC 2104) for the operator command channel (issue 19
// item 1: a command is authenticated by an HMAC over the whole message with a per-daemon secret).
// Own implementation, because no crypto library is a dependency of the project (scripts/setup.sh);
// checked against the FIPS 180-4 and RFC 4231 test vectors (test/unit/daemon/test_hmac_sha256.cpp).
// Allocation-free, noexcept; not used in the RT thread (the telemetry thread verifies commands).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace pmilc::daemon {

using Digest256 = std::array<std::uint8_t, 32>;

class Sha256 {
 public:
  Sha256() noexcept;
  void update(const void* data, std::size_t n) noexcept;
  [[nodiscard]] Digest256 finish() noexcept;  // the object is spent after this

 private:
  void block(const std::uint8_t* p) noexcept;
  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buf_{};
  std::size_t used_ = 0;    // bytes in buf_
  std::uint64_t bytes_ = 0; // message length so far
};

// HMAC-SHA256(key, part1 || part2): the two parts save the caller a concatenation.
[[nodiscard]] Digest256 hmac_sha256(const void* key, std::size_t key_n, const void* part1, std::size_t n1,
                                    const void* part2 = nullptr, std::size_t n2 = 0) noexcept;

// Constant-time equality of two digests (no early exit on the first differing byte).
[[nodiscard]] bool digest_equal(const std::uint8_t* a, const std::uint8_t* b) noexcept;

}  // namespace pmilc::daemon
