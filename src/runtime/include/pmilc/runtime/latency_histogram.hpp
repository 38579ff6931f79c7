// Fixed-bin latency histogram: record() is O(1) and allocation-free (bins are
// allocated in the constructor); percentiles are read off the bins.
#pragma once

#include <cstdint>
#include <vector>

namespace pmilc::runtime {

class LatencyHistogram {
 public:
  // bin_width_ns × bin_count covers [0, range); larger values go to an overflow bin
  // (still counted exactly in max()). Negative values count in bin 0.
  explicit LatencyHistogram(std::int64_t bin_width_ns = 1000, std::size_t bin_count = 10000);

  void record(std::int64_t value_ns) noexcept;
  void clear() noexcept;

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max() const noexcept { return count_ ? max_ : 0; }
  [[nodiscard]] std::int64_t min() const noexcept { return count_ ? min_ : 0; }
  // Smallest bin upper edge b such that at least ceil(q·count) samples are < b
  // (an upper bound on the true quantile, at most one bin width above it);
  // when the quantile falls in the overflow bin, max() is returned. 0 when empty.
  [[nodiscard]] std::int64_t quantile(double q) const noexcept;
  [[nodiscard]] std::int64_t p50() const noexcept { return quantile(0.5); }
  [[nodiscard]] std::int64_t p99() const noexcept { return quantile(0.99); }
  [[nodiscard]] std::int64_t p999() const noexcept { return quantile(0.999); }
  [[nodiscard]] std::int64_t bin_width_ns() const noexcept { return width_; }

 private:
  std::int64_t width_;
  std::vector<std::uint64_t> bins_;  // last element: overflow
  std::uint64_t count_ = 0;
  std::int64_t max_ = 0;
  std::int64_t min_ = 0;
};

}  // namespace pmilc::runtime
