// Run-time fault injection over the control topic: a scenario fault as RunControl samples
// and back. Physics applies sensor and joint faults, the bus applies bus knobs and
// partitions, the controller owning a wire's host its wire faults, each at the sample's
// sim time t (lockstep) or at once if t has passed.
#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal.h"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::cluster {

// ---- Driving (hannibal drive, the viewer's POST /api/control): docs/contracts.md §7.6 ----

// A drive request refused before anything was sent: the key, the value and what was
// expected (`hannibal drive` exits 2 with it, the viewer answers with it).
class DriveRequestError : public std::invalid_argument {
 public:
  DriveRequestError(std::string key, std::string value, const std::string& problem);
  const std::string& key() const noexcept { return key_; }
  const std::string& value() const noexcept { return value_; }

 private:
  std::string key_;
  std::string value_;
};

// Parses a drive request: `key=value` items, one a line (or separated by spaces), keys
// `gait` (stand, slow_wave, ripple, tripod), `turn` (a number in [-1, 1], positive = left)
// and `direction` (forward, backward), each at most once. Returns the change as a scenario
// command (its t unused), the turn rounded to the digits scenario.yaml keeps. Throws
// DriveRequestError for an empty request, an item without '=', an unknown key, a repeated
// key or a bad value.
scenario::Command parse_drive_request(std::string_view text);

// The drive samples of a change (one per key that is set), from `source` (checked by
// is_drive_source; throws std::invalid_argument otherwise).
std::vector<hannibal_msg_RunControl> to_control(const scenario::Command& drive,
                                                std::string_view source);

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

// A controller process's statistics file in the run directory, "<process>_stats.json"
// (leg_L2_stats.json, body_stats.json): the wire faults it was sent at run time and applied,
// {"injected_faults": [...]} in the form of physics' and the bus's, so that the launcher
// records them in summary.json and the run's scenario.yaml replays them.
std::filesystem::path controller_stats_path(const std::filesystem::path& run_dir,
                                            std::string_view process);
// Writes it; a file that cannot be written is a warning in the process's log, not an error.
void write_controller_stats(const std::filesystem::path& run_dir, std::string_view process,
                            std::span<const scenario::RecordedFault> applied);

// A bus knob or partition sample as the scenario fault the bus applies; nullopt otherwise.
std::optional<scenario::Fault> bus_fault(const hannibal_msg_RunControl& c);

// The launcher's announcement that a controller's process ended without the scenario
// ending it, and back; nullopt for any other or an invalid sample.
hannibal_msg_RunControl node_exited_control(model::NodeId node, std::string_view detail,
                                            double wall_time);
std::optional<lockstep::NodeExit> node_exit(const hannibal_msg_RunControl& c);

}  // namespace hannibal::cluster
