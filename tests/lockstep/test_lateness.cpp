// Tick lateness statistics (lockstep/lateness.hpp): nearest-rank percentiles, exact in the
// 1 µs range and within 0.1 % beyond it, the exact maximum, early ticks as on time.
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

TEST(LatenessStats, LongLatenessIsWithinATenthOfAPercentAndTheMaximumIsExact) {
  ls::LatenessStats stats;
  // 10 ms .. 1 s, beyond the 1 µs bins: percentiles from bins under 0.1 % wide.
  for (int i = 1; i <= 100; ++i) stats.record(microseconds(10'007 * i));
  const ls::LatenessSummary s = stats.summary();
  EXPECT_LE(s.p50_us, 500'350U);
  EXPECT_GE(s.p50_us, 500'350U - 500'350U / 1000);
  EXPECT_LE(s.p99_us, 990'693U);
  EXPECT_GE(s.p99_us, 990'693U - 990'693U / 1000);
  EXPECT_EQ(s.max_us, 1'000'700U);
}

TEST(LatenessStats, ExactUpToTheLinearRangeAndClampedAtTheTop) {
  ls::LatenessStats stats;
  stats.record(microseconds(ls::LatenessStats::kExactUs - 1));
  EXPECT_EQ(stats.summary().p50_us, ls::LatenessStats::kExactUs - 1);
  ls::LatenessStats huge;
  huge.record(std::chrono::hours(100'000));
  EXPECT_EQ(huge.summary().max_us, ls::LatenessStats::kMaxUs);
  EXPECT_LE(huge.summary().p99_us, ls::LatenessStats::kMaxUs);
  EXPECT_GE(huge.summary().p99_us, ls::LatenessStats::kMaxUs - ls::LatenessStats::kMaxUs / 1000);
}

}  // namespace
