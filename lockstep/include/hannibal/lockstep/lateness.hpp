// Tick lateness of the realtime loop: how long after its scheduled wall time each tick
// started, and how late the loop woke for each deadline. Recording is allocation-free (a fixed
// histogram of 1 µs bins, preallocated), so it can run every tick for any run length; the summary
// is computed once at the end.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>

namespace hannibal::lockstep {

struct LatenessSummary {
  std::uint64_t ticks = 0;  // how many ticks were recorded
  // Nearest-rank percentiles, in whole µs. They saturate at LatenessStats::kRangeUs
  // (a tick later than that is counted there); the maximum is exact.
  std::uint64_t p50_us = 0;
  std::uint64_t p99_us = 0;
  std::uint64_t max_us = 0;
};

// The two lateness figures of a realtime run.
struct TickLateness {
  LatenessSummary start;  // tick start vs its scheduled time: the wake-up plus the work of
                          // closing the previous tick (physics steps the world then)
  LatenessSummary wake;   // how late the loop woke after each tick's deadline
};

class LatenessStats {
 public:
  // The histogram's exact range: longer than any tick a scenario allows late, and small
  // enough (64 KiB) to stay in cache.
  static constexpr std::uint64_t kRangeUs = 16384;

  // A tick that started `lateness` after its scheduled time (early counts as on time).
  void record(std::chrono::nanoseconds lateness) noexcept;
  LatenessSummary summary() const noexcept;

 private:
  std::array<std::uint32_t, kRangeUs + 1> bins_{};  // the last bin: kRangeUs µs or later
  std::uint64_t ticks_ = 0;
  std::uint64_t max_us_ = 0;
};

}  // namespace hannibal::lockstep
