#include "pmilc/runtime/latency_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pmilc::runtime {

LatencyHistogram::LatencyHistogram(std::int64_t bin_width_ns, std::size_t bin_count) : width_(bin_width_ns) {
  if (bin_width_ns <= 0) throw std::invalid_argument("LatencyHistogram bin width must be > 0 ns, got " + std::to_string(bin_width_ns));
  if (bin_count == 0) throw std::invalid_argument("LatencyHistogram needs at least one bin");
  bins_.assign(bin_count + 1, 0);
}

void LatencyHistogram::record(std::int64_t value_ns) noexcept {
  const std::size_t regular = bins_.size() - 1;
  std::size_t bin = 0;
  if (value_ns > 0) {
    const auto b = static_cast<std::uint64_t>(value_ns / width_);
    bin = b < regular ? static_cast<std::size_t>(b) : regular;
  }
  ++bins_[bin];
  if (count_ == 0) {
    max_ = min_ = value_ns;
  } else {
    max_ = std::max(max_, value_ns);
    min_ = std::min(min_, value_ns);
  }
  ++count_;
}

void LatencyHistogram::clear() noexcept {
  std::fill(bins_.begin(), bins_.end(), 0);
  count_ = 0;
  max_ = min_ = 0;
}

std::int64_t LatencyHistogram::quantile(double q) const noexcept {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  rank = std::max<std::uint64_t>(rank, 1);
  std::uint64_t seen = 0;
  const std::size_t regular = bins_.size() - 1;
  for (std::size_t i = 0; i < regular; ++i) {
    seen += bins_[i];
    if (seen >= rank) return static_cast<std::int64_t>(i + 1) * width_;
  }
  return max_;
}

}  // namespace pmilc::runtime
