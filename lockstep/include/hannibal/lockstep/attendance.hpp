// Who must answer at tick k: the seven controllers' attendance and the per-tick barrier.
// The scenario takes a node away for a window (kill .. restart, pause .. resume) at exact
// ticks; a node that misses the wall-clock deadline is absent until it answers again.
#pragma once

#include <bitset>
#include <cstdint>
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
  };
  Roll begin(double t);
  // After the wait: who answered is present; who did not is declared absent (and logged).
  // Returns the number of deadline misses.
  std::uint64_t settle(const NodeSet& arrived, const NodeSet& missing, std::uint32_t tick,
                       double t);
  bool away_by_schedule(model::NodeId node, double t) const;

 private:
  std::vector<scenario::AbsenceWindow> windows_;
  NodeSet deadline_absent_;
  NodeSet was_away_;
};

// The barrier of one tick: which nodes have delivered their input for tick k, and which
// are expected to.
class TickBarrier {
 public:
  void begin(std::uint32_t tick, const NodeSet& expected) noexcept {
    tick_ = tick;
    expected_ = expected;
    arrived_.reset();
  }
  // Records an input; false when it is not for the current tick or not from a known node.
  bool arrive(std::size_t node, std::uint32_t tick) noexcept {
    if (tick != tick_ || node >= model::kNodeCount) return false;
    arrived_.set(node);
    return true;
  }
  bool expected(std::size_t node) const noexcept {
    return node < model::kNodeCount && expected_[node];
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
  NodeSet arrived_;
};

}  // namespace hannibal::lockstep
