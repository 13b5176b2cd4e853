// Who must answer at tick k: the seven controllers' attendance and the per-tick barrier.
// The scenario takes a node away for a window (kill .. restart, pause .. resume) at exact
// ticks; a node that misses the wall-clock deadline, or whose process ended unannounced
// (Attendance::lose), is absent until it answers again.
#pragma once

#include <bitset>
#include <cstdint>
#include <string>
#include <vector>

#include "hannibal/model/node.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::lockstep {

using NodeSet = std::bitset<model::kNodeCount>;  // bit n: controller node n (model/node.hpp)

class Attendance {
 public:
  explicit Attendance(std::vector<scenario::AbsenceWindow> windows)
      : windows_(std::move(windows)) {}

  struct Roll {
    NodeSet expected;   // must answer this tick
    NodeSet rejoining;  // back this tick after a window: waited for with the long deadline
    NodeSet welcome;    // absent unannounced: not waited for, present again if it answers
  };
  Roll begin(double t);
  // The node's process is gone (its death announced on the control topic): absent from
  // now on, until it answers again or the scenario brings it back with a new process
  // (restart). A resume does not: a process that died while paused stays absent.
  void lose(model::NodeId node) noexcept {
    deadline_absent_.set(node);
    exited_.set(node);
  }
  // After the wait: who answered is present; who did not is declared absent (and logged).
  // Returns the number of deadline misses.
  std::uint64_t settle(const NodeSet& arrived, const NodeSet& missing, std::uint32_t tick,
                       double t);
  bool away_by_schedule(model::NodeId node, double t) const;

 private:
  std::vector<scenario::AbsenceWindow> windows_;
  NodeSet deadline_absent_;
  NodeSet welcome_;  // this tick's roll.welcome: only their arrival brings them back
  NodeSet was_away_;
  NodeSet exited_;         // lost by an announced process exit, not yet answered again
  NodeSet away_restarts_;  // away in a window that ends with a new process
};

// The barrier of one tick: which nodes have delivered their input for tick k, and which
// are expected to.
class TickBarrier {
 public:
  // `welcome`: nodes not waited for whose input still counts (absent unannounced, back when
  // they answer).
  void begin(std::uint32_t tick, const NodeSet& expected, const NodeSet& welcome = {}) noexcept {
    tick_ = tick;
    expected_ = expected;
    welcome_ = welcome;
    arrived_.reset();
  }
  // Records an input; false when it is not for the current tick or not from a known node.
  bool arrive(std::size_t node, std::uint32_t tick) noexcept {
    if (tick != tick_ || node >= model::kNodeCount) return false;
    arrived_.set(node);
    return true;
  }
  // Waited for this tick.
  bool expected(std::size_t node) const noexcept {
    return node < model::kNodeCount && expected_[node];
  }
  // Its input of this tick counts: expected, or welcome back.
  bool accepts(std::size_t node) const noexcept {
    return node < model::kNodeCount && (expected_[node] || welcome_[node]);
  }
  // No longer waited for this tick (its process is gone).
  void excuse(std::size_t node) noexcept {
    if (node < model::kNodeCount) expected_.reset(node);
  }
  bool has_arrived(std::size_t node) const noexcept {
    return node < model::kNodeCount && arrived_[node];
  }
  bool complete() const noexcept { return (expected_ & ~arrived_).none(); }
  NodeSet missing() const noexcept { return expected_ & ~arrived_; }
  NodeSet arrived() const noexcept { return arrived_; }
  std::uint32_t tick() const noexcept { return tick_; }

 private:
  std::uint32_t tick_ = 0;
  NodeSet expected_;
  NodeSet welcome_;
  NodeSet arrived_;
};

// A controller that left without the scenario taking it away: declared absent after the
// deadline, or its process's end announced by the launcher (CONTROL_NODE_EXITED).
struct Departure {
  model::NodeId node = 0;
  std::uint32_t tick = 0;       // the first tick it is absent for
  double t = 0.0;               // sim time of that tick
  std::string how;              // "deadline", or "process exited: <the launcher's words>"
  double waited_ms = 0.0;       // how long the barrier of that tick had waited for it
  double wall_time = 0.0;       // when it was declared absent, seconds since the epoch
  double exit_wall_time = 0.0;  // process exit: when the launcher reaped it (else 0)
};

}  // namespace hannibal::lockstep
