// Tick lateness of the realtime loop: how long after its scheduled wall time each tick
// started, and how late the loop woke for each deadline. Recording is allocation-free (a fixed
// log-linear histogram, preallocated), so it can run every tick for any run length; the summary
// is computed once at the end.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>

#include "hannibal/model/node.hpp"

namespace hannibal::lockstep {

struct LatenessSummary {
  std::uint64_t ticks = 0;  // how many ticks were recorded
  // Nearest-rank percentiles in µs: exact below LatenessStats::kExactUs, above it the lower
  // edge of a bin less than 0.1 % wide; the maximum is exact.
  std::uint64_t p50_us = 0;
  std::uint64_t p99_us = 0;
  std::uint64_t max_us = 0;
};

// The two lateness figures of a realtime run.
struct TickLateness {
  LatenessSummary start;  // tick start vs its scheduled time: the wake-up plus the work of
                          // closing the previous tick (physics steps the world then)
  LatenessSummary wake;   // how late the loop woke after each tick's deadline
  // Per node id (model/node.hpp): the ticks whose input came after the deadline, so that a
  // multi-host run can say which host was late.
  std::array<std::uint64_t, model::kNodeCount> late_by_node{};
  // Per node id: from this server sending tick k's outputs to that node's input for tick k
  // arriving (as the loop saw it; late inputs count too), so a multi-host run can say how
  // far each host's round trip is from the deadline.
  std::array<LatenessSummary, model::kNodeCount> response_by_node{};
};

class LatenessStats {
 public:
  // 1 µs bins up to here; above it every power-of-two octave has kOctaveBins bins.
  static constexpr std::uint64_t kExactUs = 2048;
  static constexpr std::uint64_t kOctaveBins = 1024;
  // Later than this (71 minutes) is counted as this.
  static constexpr std::uint64_t kMaxUs = (std::uint64_t{1} << 32) - 1;

  // A tick that started `lateness` after its scheduled time (early counts as on time).
  void record(std::chrono::nanoseconds lateness) noexcept;
  LatenessSummary summary() const noexcept;

 private:
  static constexpr std::size_t kBins = kExactUs + (32 - 11) * kOctaveBins;  // 96 KiB of counts
  static std::size_t bin_of(std::uint64_t us) noexcept;
  static std::uint64_t lower_edge(std::size_t bin) noexcept;
  std::array<std::uint32_t, kBins> bins_{};
  std::uint64_t ticks_ = 0;
  std::uint64_t max_us_ = 0;
};

}  // namespace hannibal::lockstep
