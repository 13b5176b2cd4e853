// The serving side of the lockstep barrier (DESIGN.md §4), shared by physics and the bus:
// who must answer at tick k, and the bounded wait for them.
#pragma once

#include <spdlog/spdlog.h>

#include <array>
#include <bitset>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "hannibal/scenario/scenario.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/types.hpp"

namespace hannibal::transport {

inline constexpr std::size_t kControllers = 7;  // node ids 0 body, 1..6 L1..R3
using NodeSet = std::bitset<kControllers>;

// Process name of a controller node id ("body", "leg_L1" .. "leg_R3").
std::string controller_process(std::size_t node);

// The seven controllers' attendance: the scenario takes some away for a window (kill ..
// restart, pause .. resume) at exact ticks; a node that misses a wall-clock deadline is
// absent until it answers again.
class Attendance {
 public:
  explicit Attendance(std::vector<scenario::AbsenceWindow> windows) : windows_(std::move(windows)) {}

  struct Roll {
    NodeSet expected;   // must answer this tick
    NodeSet rejoining;  // back this tick after a window: waited for with the long deadline
  };
  Roll begin(double t);
  // After the wait: who answered is present; who did not is declared absent (and logged).
  // Returns the number of deadline misses.
  std::uint64_t settle(const NodeSet& arrived, const NodeSet& missing, std::uint32_t tick, double t);
  bool away_by_schedule(std::size_t node, double t) const;

 private:
  std::vector<scenario::AbsenceWindow> windows_;
  NodeSet deadline_absent_;
  NodeSet was_away_;
};

struct BarrierWait {
  std::chrono::milliseconds deadline{2000};         // for nodes that were here last tick
  std::chrono::milliseconds rejoin_deadline{30000};  // when only rejoining nodes are missing
  std::chrono::milliseconds resend_every{100};       // re-send the tick's samples to the missing
};

enum class WaitOutcome { complete, timed_out, stopped };

// Blocks on the waitset until the barrier is complete, `stop()` holds, or the deadline
// passes. After every wake-up calls take(); every resend_every calls resend(missing).
WaitOutcome wait_for_barrier(WaitSet& waitset, const TickBarrier<kControllers>& barrier, const NodeSet& rejoining,
                             const BarrierWait& limits, const std::function<bool()>& stop,
                             const std::function<void()>& take, const std::function<void(const NodeSet&)>& resend);

// Blocks until the launcher's START arrives (true) or `stop()` holds (false), handing every
// control sample to on_control() on the way (run-time faults may come before START).
bool wait_for_start(WaitSet& waitset, Reader<hannibal_msg_RunControl>& control, const std::function<bool()>& stop,
                    const std::function<void(const hannibal_msg_RunControl&)>& on_control);

}  // namespace hannibal::transport
