// Log-linear histogram of non-negative ns values (HDR style): exact below 256 ns, then 256
// sub-buckets per power of two (relative resolution 1/256). Fixed size, no allocation
// after construction; percentiles are bucket midpoints clamped to the exact min/max.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

#include "hannibal/bus_emulator/stats.hpp"

namespace hannibal::bus::detail {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 8;
  static constexpr std::uint64_t kSub = 1ULL << kSubBits;
  static constexpr std::size_t kBuckets = (64 - kSubBits + 1) * kSub;

  LatencyHistogram() : counts_(kBuckets, 0) {}

  void add(std::int64_t v_signed) noexcept {
    const std::uint64_t v = v_signed < 0 ? 0 : static_cast<std::uint64_t>(v_signed);
    ++counts_[index(v)];
    ++count_;
    sum_ += static_cast<double>(v);
    min_ = std::min(min_, v);
    max_ = std::max(max_, v);
  }

  LatencySummary summary() const {
    LatencySummary s;
    s.count = count_;
    if (count_ == 0) return s;
    s.mean_us = sum_ / static_cast<double>(count_) * 1e-3;
    s.p50_us = static_cast<double>(percentile(0.50)) * 1e-3;
    s.p99_us = static_cast<double>(percentile(0.99)) * 1e-3;
    s.max_us = static_cast<double>(max_) * 1e-3;
    return s;
  }

  // Smallest bucket value with at least ceil(p * count) samples at or below it.
  std::uint64_t percentile(double p) const noexcept {
    if (count_ == 0) return 0;
    auto rank = static_cast<std::uint64_t>(p * static_cast<double>(count_));
    if (static_cast<double>(rank) < p * static_cast<double>(count_)) ++rank;
    rank = std::clamp<std::uint64_t>(rank, 1, count_);
    std::uint64_t acc = 0;
    for (std::size_t i = 0; i < kBuckets; ++i) {
      acc += counts_[i];
      if (acc >= rank) return std::clamp(midpoint(i), min_, max_);
    }
    return max_;
  }

  static std::size_t index(std::uint64_t v) noexcept {
    if (v < kSub) return static_cast<std::size_t>(v);
    const int msb = static_cast<int>(std::bit_width(v)) - 1;
    const int shift = msb - kSubBits;
    const std::uint64_t m = v >> shift;  // in [kSub, 2 kSub)
    return static_cast<std::size_t>((static_cast<std::uint64_t>(shift) + 1) * kSub + (m - kSub));
  }
  static std::uint64_t midpoint(std::size_t i) noexcept {
    if (i < kSub) return i;
    const std::uint64_t shift = i / kSub - 1;
    const std::uint64_t low = (kSub + i % kSub) << shift;
    return low + ((1ULL << shift) >> 1);
  }

 private:
  std::vector<std::uint64_t> counts_;
  std::uint64_t count_ = 0;
  double sum_ = 0.0;
  std::uint64_t min_ = UINT64_MAX;
  std::uint64_t max_ = 0;
};

}  // namespace hannibal::bus::detail
