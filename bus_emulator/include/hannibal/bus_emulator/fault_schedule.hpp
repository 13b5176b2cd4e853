// The bus faults of a run: the scenario's `bus`, `partition` and `heal` faults plus those
// injected at run time, applied to the model when their sim time comes. Shared by the bus
// process and the in-process mode so both change the bus at the same tick.
#pragma once

#include <array>
#include <vector>

#include "hannibal/bus_emulator/bus_model.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::bus {

class FaultSchedule {
 public:
  explicit FaultSchedule(const scenario::Scenario& s);
  // A fault injected at run time (action bus, partition or heal; others are ignored).
  void add(const scenario::Fault& fault);
  // Applies every fault whose time is <= t, then the partition state of every node.
  // Returns how many faults it applied.
  int apply_due(BusModel& model, double t);

 private:
  void apply(BusModel& model, const scenario::Fault& f);
  std::vector<scenario::Fault> scheduled_;
  std::size_t next_ = 0;
  std::vector<scenario::Fault> runtime_;
  std::array<bool, kNodeCount> partitioned_{};
};

}  // namespace hannibal::bus
