// Run-time fault injection over the control topic: a scenario fault as RunControl samples
// and back. Physics applies sensor and joint faults, the bus applies bus knobs and
// partitions, the controller owning a wire's host its wire faults, each at the sample's
// sim time t (lockstep) or at once if t has passed.
#pragma once

#include <optional>
#include <vector>

#include "hannibal.h"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::cluster {

// Node id of a fault target ("body", "L1".."R3", or "leg_L1".."leg_R3"), if any.
std::optional<model::NodeId> node_of_target(std::string_view target) noexcept;

// The control samples that carry `fault` (several for a bus fault with several knobs).
// Throws std::invalid_argument for faults that are the launcher's (kill, restart, pause,
// resume) rather than physics', the bus's or a controller's.
std::vector<hannibal_msg_RunControl> to_control(const scenario::Fault& fault);

// A sensor or joint fault sample as the scenario fault physics applies; nullopt otherwise.
std::optional<scenario::Fault> physics_fault(const hannibal_msg_RunControl& c);

// A wire fault sample as the scenario fault the controller owning the wire's host
// applies; nullopt otherwise (another kind, or values no scenario could hold).
std::optional<scenario::Fault> wire_fault(const hannibal_msg_RunControl& c);

// A bus knob or partition sample as the scenario fault the bus applies; nullopt otherwise.
std::optional<scenario::Fault> bus_fault(const hannibal_msg_RunControl& c);

// The launcher's announcement that a controller's process ended without the scenario
// ending it, and back; nullopt for any other or an invalid sample.
hannibal_msg_RunControl node_exited_control(model::NodeId node, std::string_view detail,
                                            double wall_time);
std::optional<lockstep::NodeExit> node_exit(const hannibal_msg_RunControl& c);

}  // namespace hannibal::cluster
