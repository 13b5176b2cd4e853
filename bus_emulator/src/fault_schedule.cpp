#include "hannibal/bus_emulator/fault_schedule.hpp"

namespace hannibal::bus {

namespace {
bool is_bus_fault(const scenario::Fault& f) {
  using A = scenario::FaultAction;
  return f.action == A::bus || f.action == A::partition || f.action == A::heal;
}
}  // namespace

FaultSchedule::FaultSchedule(const scenario::Scenario& s) {
  for (const scenario::Fault& f : s.faults) {
    if (is_bus_fault(f)) scheduled_.push_back(f);  // already sorted by time
  }
  for (const std::string& p : s.bus.partition) {
    if (auto n = node_from_name(p)) partitioned_[*n] = true;
  }
}

void FaultSchedule::add(const scenario::Fault& fault) {
  if (is_bus_fault(fault)) runtime_.push_back(fault);
}

void FaultSchedule::apply(BusModel& model, const scenario::Fault& f) {
  if (f.action == scenario::FaultAction::bus) {
    scenario::BusConfig c = model.config();
    for (const scenario::BusKnob& k : scenario::kBusKnobs) {
      if (const auto& v = f.*k.fault) c.*k.config = *v;
    }
    model.apply(c);
  } else if (auto n = node_from_name(f.target)) {
    partitioned_[*n] = f.action == scenario::FaultAction::partition;
  }
}

int FaultSchedule::apply_due(BusModel& model, double t) {
  constexpr double kEps = 1e-9;  // fault times are compared at tick times
  int applied = 0;
  while (next_ < scheduled_.size() && scheduled_[next_].t <= t + kEps) {
    apply(model, scheduled_[next_++]);
    ++applied;
  }
  for (auto it = runtime_.begin(); it != runtime_.end();) {
    if (it->t > t + kEps) {
      ++it;
      continue;
    }
    apply(model, *it);
    it = runtime_.erase(it);
    ++applied;
  }
  for (int n = 0; n < kNodeCount; ++n) model.set_partitioned(static_cast<NodeId>(n), partitioned_[static_cast<std::size_t>(n)]);
  return applied;
}

}  // namespace hannibal::bus
