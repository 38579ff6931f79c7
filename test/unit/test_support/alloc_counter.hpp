// Counts heap allocations in this process (operator new in all forms, and
// malloc/calloc/realloc — Eigen allocates through malloc), so a test can prove
// that a stretch of real-time code allocates nothing.
#pragma once
#include <cstdint>

namespace pmilc::test {
// Allocations since process start (all threads).
std::uint64_t allocation_count() noexcept;
// Allocations made by the calling thread since it started (e.g. an RT thread reading
// it at two points of its own loop, unaffected by other threads' allocations).
std::uint64_t thread_allocation_count() noexcept;
// True when malloc itself is counted (not under AddressSanitizer, which owns malloc).
bool counts_malloc() noexcept;

class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_count()) {}
  [[nodiscard]] std::uint64_t allocations() const noexcept { return allocation_count() - start_; }
 private:
  std::uint64_t start_;
};
}  // namespace pmilc::test
