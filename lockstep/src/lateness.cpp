#include "hannibal/lockstep/lateness.hpp"

#include <algorithm>

namespace hannibal::lockstep {

void LatenessStats::record(std::chrono::nanoseconds lateness) noexcept {
  const auto us = static_cast<std::uint64_t>(std::max<std::int64_t>(
      0, std::chrono::duration_cast<std::chrono::microseconds>(lateness).count()));
  ++bins_[std::min(us, kRangeUs)];
  ++ticks_;
  max_us_ = std::max(max_us_, us);
}

LatenessSummary LatenessStats::summary() const noexcept {
  LatenessSummary s{.ticks = ticks_, .max_us = max_us_};
  if (ticks_ == 0) return s;
  // Nearest rank: the smallest value with at least ceil(p * n) samples at or below it.
  const auto rank = [&](std::uint64_t percent) { return (percent * ticks_ + 99) / 100; };
  const std::uint64_t want50 = rank(50);
  const std::uint64_t want99 = rank(99);
  std::uint64_t seen = 0;
  bool have50 = false;
  for (std::uint64_t us = 0; us <= kRangeUs; ++us) {
    seen += bins_[us];
    if (!have50 && seen >= want50) {
      s.p50_us = us;
      have50 = true;
    }
    if (seen >= want99) {
      s.p99_us = us;
      break;
    }
  }
  return s;
}

}  // namespace hannibal::lockstep
