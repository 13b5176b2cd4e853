// Tick lateness statistics (lockstep/lateness.hpp): nearest-rank percentiles, the exact
// maximum past the histogram's range, early ticks as on time.
#include <chrono>
#include <cstdint>

#include <gtest/gtest.h>

#include "hannibal/lockstep/lateness.hpp"

namespace {

namespace ls = hannibal::lockstep;
using std::chrono::microseconds;

TEST(LatenessStats, EmptyIsAllZero) {
  const ls::LatenessSummary s = ls::LatenessStats().summary();
  EXPECT_EQ(s.ticks, 0U);
  EXPECT_EQ(s.p50_us, 0U);
  EXPECT_EQ(s.p99_us, 0U);
  EXPECT_EQ(s.max_us, 0U);
}

TEST(LatenessStats, NearestRankPercentilesOfOneToHundred) {
  ls::LatenessStats stats;
  // 1..100 µs in a scrambled order: the order of recording must not matter.
  for (int i = 0; i < 100; ++i) stats.record(microseconds(1 + (i * 37) % 100));
  const ls::LatenessSummary s = stats.summary();
  EXPECT_EQ(s.ticks, 100U);
  EXPECT_EQ(s.p50_us, 50U);
  EXPECT_EQ(s.p99_us, 99U);
  EXPECT_EQ(s.max_us, 100U);
}

TEST(LatenessStats, OneLateTickInAThousandShowsOnlyInTheMaximum) {
  ls::LatenessStats stats;
  for (int i = 0; i < 999; ++i) stats.record(microseconds(20));
  stats.record(std::chrono::milliseconds(3));
  const ls::LatenessSummary s = stats.summary();
  EXPECT_EQ(s.p50_us, 20U);
  EXPECT_EQ(s.p99_us, 20U);
  EXPECT_EQ(s.max_us, 3000U);
}

TEST(LatenessStats, EarlyIsOnTimeAndSubMicrosecondRoundsDown) {
  ls::LatenessStats stats;
  stats.record(microseconds(-500));
  stats.record(std::chrono::nanoseconds(999));
  const ls::LatenessSummary s = stats.summary();
  EXPECT_EQ(s.ticks, 2U);
  EXPECT_EQ(s.max_us, 0U);
  EXPECT_EQ(s.p99_us, 0U);
}

TEST(LatenessStats, BeyondTheRangePercentilesSaturateAndTheMaximumIsExact) {
  ls::LatenessStats stats;
  for (int i = 0; i < 10; ++i) stats.record(std::chrono::seconds(1 + i));
  const ls::LatenessSummary s = stats.summary();
  EXPECT_EQ(s.p50_us, ls::LatenessStats::kRangeUs);
  EXPECT_EQ(s.p99_us, ls::LatenessStats::kRangeUs);
  EXPECT_EQ(s.max_us, 10'000'000U);
}

}  // namespace
