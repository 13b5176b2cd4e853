// The common main() of the cluster's processes: signals blocked before any thread starts,
// a parent-death signal, the shared command line (--domain --scenario --run-dir
// [--start-tick] [--leg]), the process logger, the scenario, and one place that turns
// exceptions into exit codes (2 bad scenario, 1 anything else) with the log flushed.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "hannibal/scenario/scenario.hpp"
#include "hannibal/transport/signals.hpp"

namespace hannibal::cluster {

using transport::ShutdownSignal;

struct ProcessArgs {
  std::uint32_t domain = 0;
  std::string scenario_file;
  std::string run_dir;
  std::uint32_t start_tick = 0;  // a restarted controller rejoins at this tick
  std::string leg;               // leg processes only
};

struct ProcessSpec {
  std::string description;  // --help text
  std::string name;         // process name and logger ("physics", "bus", "body", "leg_" + leg)
  bool controller = false;  // accepts --start-tick
  bool leg = false;         // requires --leg L1..R3; the name becomes "leg_<leg>"
};

using ProcessBody =
    std::function<int(const ProcessArgs&, const scenario::Scenario&, ShutdownSignal&)>;

int run_process_main(int argc, char** argv, const ProcessSpec& spec, const ProcessBody& body);

}  // namespace hannibal::cluster
