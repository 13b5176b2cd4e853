// The cluster run of `hannibal launch`: a leased DDS domain, the nine processes under the
// supervisor, READY -> START, the process faults of the timeline as sim time passes, STOP,
// and the run directory closed whatever happened.
#pragma once

#include "hannibal/launcher/hosts.hpp"
#include "hannibal/launcher/launch.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

// Returns the contract's exit code (0 passed, 1 failed or incomplete). With `hosts` the
// processes run where the placement file puts them, through the agents (remote.hpp).
int run_cluster(const LaunchOptions& options, scenario::Scenario s,
                const HostsFile* hosts = nullptr);

}  // namespace hannibal::launcher
