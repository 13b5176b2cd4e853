// Tick lateness of the realtime loop: how long after its scheduled wall time each tick
// started, and how late the loop woke for each deadline. Recording is allocation-free (a fixed
// log-linear histogram, preallocated), so it can run every tick for any run length; the summary
// is computed once at the end.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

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

// One tick of a realtime run at which a controller's input came after the deadline: when
// (so that it can be lined up with the machine's own records) and by how much the loop was
// late itself.
struct LateTick {
  std::uint32_t tick = 0;
  std::uint32_t late_nodes = 0;  // bit n: node id n (model/node.hpp) missed this tick
  std::uint32_t start_us = 0;    // this tick started this long after its scheduled time
  std::uint32_t wake_us = 0;     // the loop woke this long after this tick's deadline
};

// What the machine took from the realtime loop over a run: the hypervisor's steal time (a
// virtual machine's CPUs not running at all, summed over the CPUs, from /proc/stat) and the
// loop thread's involuntary context switches (preempted while runnable).
struct HostInterference {
  std::optional<double> steal_s;  // absent where /proc/stat has no steal column
  std::uint64_t involuntary_switches = 0;
};
// The host's steal time so far, summed over every CPU (Linux /proc/stat), if it reports it.
std::optional<double> host_steal_seconds() noexcept;
// The calling thread's involuntary context switches so far (getrusage RUSAGE_THREAD).
std::uint64_t thread_involuntary_switches() noexcept;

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
  // The first LateTickLog::kCapacity late ticks, in order, and how many there were in all.
  std::vector<LateTick> late_ticks;
  std::uint64_t late_ticks_total = 0;
  double origin_epoch_s = 0.0;  // the wall time (Unix epoch) of tick 0's schedule
  HostInterference interference;
};

// The late ticks of a run, kept in a preallocated log (recording allocates nothing).
class LateTickLog {
 public:
  static constexpr std::size_t kCapacity = 1024;
  void record(const LateTick& late) noexcept {
    if (count_ < kCapacity) (*log_)[count_] = late;
    ++count_;
  }
  std::uint64_t total() const noexcept { return count_; }
  std::vector<LateTick> kept() const {
    return {log_->begin(), log_->begin() + static_cast<std::ptrdiff_t>(
                                               std::min<std::uint64_t>(count_, kCapacity))};
  }

 private:
  std::unique_ptr<std::array<LateTick, kCapacity>> log_ =
      std::make_unique<std::array<LateTick, kCapacity>>();
  std::uint64_t count_ = 0;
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
