// Ready-made AFSM types.
#pragma once

#include <memory>
#include <string>

#include "hannibal/behavior/afsm.hpp"

namespace hannibal::behavior {

/// A retriggerable monostable: input "trigger", output "out", timer "period".
/// A message on "trigger" sends `high` (unless already on) and (re)starts the timer; when
/// the timer expires — on the first tick at or after the last trigger + period — it sends
/// `low`. States: "idle", "on".
[[nodiscard]] std::shared_ptr<const AfsmType> make_monostable(std::string type_name,
                                                              Duration period, Value high = 1,
                                                              Value low = 0);

/// Passes every message from input "in" to output "out" (a named tap on a wire).
[[nodiscard]] std::shared_ptr<const AfsmType> make_relay(std::string type_name);

}  // namespace hannibal::behavior
