// Lock-free single-producer/single-consumer ring of fixed capacity: the RT loop
// pushes (never blocks, a full ring returns false and the caller counts a drop),
// one non-RT thread pops. Storage is allocated once, in the constructor.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace pmilc::runtime {

// Separate cache lines for the producer's and consumer's indices (no false sharing).
inline constexpr std::size_t kCacheLine = 64;

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing elements must be trivially copyable");

 public:
  // capacity: a power of two ≥ 2 (index masking instead of modulo).
  explicit SpscRing(std::size_t capacity) : capacity_(capacity), mask_(capacity - 1) {
    if (capacity < 2 || (capacity & (capacity - 1)) != 0)
      throw std::invalid_argument("SpscRing capacity must be a power of two >= 2, got " + std::to_string(capacity));
    slots_ = std::make_unique<T[]>(capacity);
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer only. False when full (the element is not stored).
  bool try_push(const T& v) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == capacity_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);  // see what the consumer freed
      if (head - tail_cache_ == capacity_) return false;
    }
    slots_[head & mask_] = v;
    head_.store(head + 1, std::memory_order_release);  // publishes the slot write
    return true;
  }

  // Consumer only. False when empty.
  bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);  // see the producer's slot writes
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);  // hands the slot back
    return true;
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  // Approximate when called concurrently; exact when both sides are quiet.
  [[nodiscard]] std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<T[]> slots_;
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // next slot to write (producer)
  std::size_t tail_cache_ = 0;                              // producer's last view of tail_
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // next slot to read (consumer)
  std::size_t head_cache_ = 0;                              // consumer's last view of head_
};

}  // namespace pmilc::runtime
