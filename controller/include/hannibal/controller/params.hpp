// The behaviour network's parameters for a scenario: one place for the leg and body
// processes and the in-process mode, so that every host runs the same network.
#pragma once

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::controller {

ControllerParams controller_params(const scenario::Scenario& s);

}  // namespace hannibal::controller
