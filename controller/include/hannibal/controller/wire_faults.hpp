// Faults on behaviour wires (scenario `wire` faults, docs/contracts.md §5.9): their names
// in Hannibal's network, their runtime form, and when each host applies them. The fault
// itself lives in the behaviour runtime (behavior::Network::set_wire_fault): a fault point
// on every wire, between its source and its destinations, so the host that runs a wire's
// source applies it, for its local destinations and its bus messages alike.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::controller {

struct ControllerParams;

// Every wire a wire fault may name, "<host>.<afsm>.<port>" (the outputs of AFSMs that are
// connected), sorted. The wiring does not depend on the parameters' values.
const std::vector<std::string>& wire_names();
bool has_wire(std::string_view name);

// The runtime form of a scenario wire fault (not `clear`); noise is seeded from the
// scenario seed and the wire name, so every run of the scenario, on the cluster or in one
// process, draws the same noise.
behavior::WireFault to_wire_fault(const scenario::Fault& f, std::uint64_t scenario_seed) noexcept;

// A wire fault as applied: at the first tick whose time reached the fault's t.
struct AppliedWireFault {
  scenario::Fault fault;
  double applied_t = 0.0;  // sim time of the tick it took effect from
};

// "t=5.000: wire fault cut on L2.step.hold applied" (for logs).
std::string describe(const AppliedWireFault& a);

// The scenario's wire faults with the tick time each takes effect (the rule the hosts
// apply them by: the first tick at or after t), for the run directory's records. Faults
// sent with `hannibal inject` are not in the scenario and not in this list: their hosts
// record them (WireFaultSchedule::injected).
std::vector<AppliedWireFault> applied_wire_faults(const scenario::Scenario& s);

// The wire faults one network applies (those whose wire's source it runs), in time order.
class WireFaultSchedule {
 public:
  WireFaultSchedule() = default;
  // The faults of `faults` whose wire `net` runs.
  WireFaultSchedule(const behavior::Network& net, const std::vector<scenario::Fault>& faults,
                    std::uint64_t seed);
  // A fault that came at run time (the control topic); false if `net` does not run its
  // wire. Applied at the first step at or after its t, at once if t has passed.
  bool add(const behavior::Network& net, const scenario::Fault& fault);
  // Applies every fault due at `sim_time`, before the step of that tick; how many were
  // applied (set, replaced or cleared).
  std::size_t apply_due(const behavior::Network& net, behavior::Context& ctx,
                        double sim_time) noexcept;
  // The context was made afresh (a restart): every fault applies again from the next step.
  void rewind() noexcept;
  // What was applied so far, in order, and how many could not be (table full).
  std::vector<AppliedWireFault> applied() const;
  // Of those, the ones sent at run time, at the tick each took effect from (tick_s the
  // tick's length; t is that tick's time), for the run directory's record of injected
  // faults.
  std::vector<scenario::RecordedFault> injected(double tick_s) const;
  std::size_t refused() const noexcept { return refused_; }

 private:
  struct Entry {
    scenario::Fault fault;
    behavior::WireId wire;
    behavior::WireFault runtime;
    bool at_run_time = false;
  };
  std::optional<Entry> entry(const behavior::Network& net, const scenario::Fault& f) const;
  std::vector<Entry> entries_;  // sorted by t (stable)
  std::size_t next_ = 0;
  struct Applied {
    std::size_t entry;  // index in entries_ (those before next_ never move)
    double t;
  };
  std::vector<Applied> applied_;  // reserved: applying allocates nothing
  std::size_t refused_ = 0;
  std::uint64_t seed_ = 0;
};

}  // namespace hannibal::controller
