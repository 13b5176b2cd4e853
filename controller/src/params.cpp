#include "hannibal/controller/params.hpp"

namespace hannibal::controller {

ControllerParams controller_params(const scenario::Scenario& s) {
  ControllerParams p;
  p.stage_s = s.controller.stage_s;
  p.tick_s = s.controller.tick_ms / 1000.0;
  p.stride_m = s.controller.stride_m;
  // A pipelined tick loop acts on a command one tick later; the step agent lowers the foot
  // that much earlier so that it still lands at the AEP.
  p.actuation_delay_s = s.lockstep.actuation_delay_ticks * p.tick_s;
  for (const scenario::Fault& f : s.faults) {
    if (f.action == scenario::FaultAction::wire) p.wire_faults.push_back(f);
  }
  // Centralised, the hold wires run inside the master (immediate, no bus to cross): the step
  // agent decides at the last tick before the boundary, with the latest touch-downs its
  // satellites sent.
  if (s.hosting == scenario::Hosting::centralised) p.hold_lead_s = p.tick_s;
  p.seed = s.seed;
  return p;
}

}  // namespace hannibal::controller
