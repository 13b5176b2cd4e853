#include "hannibal/lockstep/attendance.hpp"

#include <spdlog/spdlog.h>

namespace hannibal::lockstep {

bool Attendance::away_by_schedule(model::NodeId node, double t) const {
  return scenario::is_away(windows_, model::process_name(node), t);
}

Attendance::Roll Attendance::begin(double t) {
  Roll roll;
  for (std::size_t n = 0; n < model::kNodeCount; ++n) {
    const bool away = away_by_schedule(static_cast<model::NodeId>(n), t);
    // Back from a window: waited for with the long deadline, unless its process died during
    // a pause (the launcher announced it; a resume brings nothing back, and the
    // announcement may reach physics and the bus on either side of this tick).
    if (!away && was_away_[n] && (away_restarts_[n] || !exited_[n])) {
      roll.rejoining.set(n);
      deadline_absent_.reset(n);
      exited_.reset(n);
    }
    was_away_[n] = away;
    // Overlapping windows (a kill .. restart inside a pause .. resume): a restart during the
    // stretch away brings a new process.
    constexpr double kEps = 1e-9;  // as scenario::away_window
    bool restarts = false;
    for (const scenario::AbsenceWindow& w : windows_) {
      if (w.restart && w.process == model::process_name(static_cast<model::NodeId>(n)) &&
          t + kEps >= w.from && t + kEps < w.to)
        restarts = true;
    }
    away_restarts_[n] = away && (away_restarts_[n] || restarts);
    if (!away && !deadline_absent_[n]) roll.expected.set(n);
    if (!away && deadline_absent_[n]) roll.welcome.set(n);
  }
  welcome_ = roll.welcome;
  return roll;
}

std::uint64_t Attendance::settle(const NodeSet& arrived, const NodeSet& missing, std::uint32_t tick,
                                 double t) {
  std::uint64_t misses = 0;
  for (std::size_t n = 0; n < model::kNodeCount; ++n) {
    // Back only if it was absent when the tick began: a node lost during this tick after it
    // had answered stays lost.
    if (arrived[n] && welcome_[n]) {
      deadline_absent_.reset(n);
      exited_.reset(n);
      spdlog::warn("tick {} (t={:.2f}): {} answered again; present", tick, t,
                   model::node_name(static_cast<model::NodeId>(n)));
    }
    if (!missing[n]) continue;
    deadline_absent_.set(n);
    ++misses;
    spdlog::warn("tick {} (t={:.2f}): {} missed its deadline; declared absent", tick, t,
                 model::node_name(static_cast<model::NodeId>(n)));
  }
  return misses;
}

}  // namespace hannibal::lockstep
