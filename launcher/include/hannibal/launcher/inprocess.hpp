// The in-process mode: the same physics world, bus model and behaviour network as the
// cluster, stepped in one thread without DDS. It is the performance baseline and the fast
// path for tests. Two hostings of the same behaviour code:
//   distributed  — seven networks (body, L1..R3) whose wires cross the I²C bus model,
//                  exactly the data flow of the cluster (same telemetry, bit for bit);
//   centralised  — one network on the master (the body), as on the real Hannibal, with
//                  the six legs as satellites that exchange readings and targets with it
//                  over the bus model (controller/satellite.hpp), as in the cluster.
// The hosting is the scenario's (`hosting`).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

struct InProcessOptions {
  // Where to write telemetry.csv, bus.csv, bus_stats.json, bus_utilization.csv and
  // physics_stats.json (the run directory's files); empty = write nothing.
  std::filesystem::path out_dir;
};

struct InProcessResult {
  std::uint64_t ticks = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double physics_s = 0.0;     // wall time spent in physics
  double controller_s = 0.0;  // wall time spent in the behaviour networks
  double bus_s = 0.0;         // wall time spent in the bus model
  std::uint64_t bus_frames = 0;
  std::size_t afsm_count = 0;
};

// Runs the scenario to its end (kill/restart/pause faults of controller processes make
// the node absent for their window, as in the cluster). Throws std::runtime_error on I/O
// errors and behavior::WiringError for a bad network.
InProcessResult run_inprocess(const scenario::Scenario& s, const InProcessOptions& options);

}  // namespace hannibal::launcher
