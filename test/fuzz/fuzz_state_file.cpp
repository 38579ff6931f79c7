// Fuzz target: the learning-memory state-file loader (src/persistence load_state).
// The input is written to a memfd and loaded through /proc/self/fd/N (no disk I/O).
// If the input's last byte is odd, the checksum field is recomputed first, so the
// fuzzer also explores what lies behind the checksum (mismatch checks, payload read).
// Properties: load_state never crashes or throws; every failure has a one-line message;
// a loaded state has exactly N·C values and re-encodes to the same bytes (apart from
// the reserved field, which the loader ignores).
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "pmilc/persistence/state_file.hpp"

namespace {
using namespace pmilc::persistence;

// Must match the seeds (make_fuzz_seeds.cpp): N = 16 ticks, C = 3 channels, dt = 1 ms.
StateExpectation expectation() {
  StateExpectation e;
  e.trial_length = 16;
  e.channels = 3;
  e.dt_s = 0.001;
  e.kind = pmilc::core::ControllerKind::rcilc_sampled;
  e.settings_hash = 0x5eed5eed5eed5eedull;
  return e;
}

int memfd() {
  static const int fd = ::memfd_create("pmilc-fuzz-state", 0);
  if (fd < 0) std::abort();
  return fd;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<unsigned char> bytes(data, data + size);
  constexpr std::size_t kOffChecksum = 72;
  if (size >= kStateHeaderBytes && (data[size - 1] & 1u)) {
    std::uint64_t h = fnv1a64(bytes.data(), kOffChecksum);
    h = fnv1a64(bytes.data() + kStateHeaderBytes, size - kStateHeaderBytes, h);
    std::memcpy(bytes.data() + kOffChecksum, &h, sizeof h);  // little-endian host (x86-64)
  }
  const int fd = memfd();
  if (::ftruncate(fd, 0) != 0) std::abort();
  if (!bytes.empty() && ::pwrite(fd, bytes.data(), bytes.size(), 0) != static_cast<ssize_t>(bytes.size())) std::abort();

  const StateExpectation expect = expectation();
  const LoadResult r = load_state("/proc/self/fd/" + std::to_string(fd), expect);
  if (!r.ok()) {
    if (r.message.empty() || r.message.find('\n') != std::string::npos) std::abort();
    if (!r.state.data.empty()) std::abort();  // nothing sized by the file was kept
    return 0;
  }
  if (r.state.data.size() != expect.trial_length * expect.channels) std::abort();
  std::vector<unsigned char> again = encode_state(r.state);
  if (again.size() != bytes.size()) std::abort();
  std::memset(again.data() + 44, 0, 4);  // reserved u32 at offset 44: not validated by the loader
  std::memset(bytes.data() + 44, 0, 4);
  // The checksum covers the reserved bytes, so compare everything but the checksum too.
  std::memset(again.data() + kOffChecksum, 0, 8);
  std::memset(bytes.data() + kOffChecksum, 0, 8);
  if (again != bytes) std::abort();
  return 0;
}
