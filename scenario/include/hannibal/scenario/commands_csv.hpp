// commands.csv of a run directory (docs/contracts.md §6.10): every drive command the body
// applied (hannibal drive, the viewer), with the tick it took effect at. The body writes it
// row by row; the launcher folds it into the run's scenario.yaml as `commands` at those
// exact ticks, so that the driven run replays as a scenario.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::scenario {

inline constexpr std::string_view kCommandsCsvHeader = "t,tick,gait,turn,direction,source\n";
inline constexpr std::string_view kCommandsCsvFile = "commands.csv";

// One applied drive command: what changed (unset fields are empty cells) and who sent it.
struct RecordedCommand {
  std::uint32_t tick = 0;
  double t = 0.0;  // the sim time of `tick`
  Command change;  // its t is not used: the tick decides
  std::string source;
};

// The row of one applied command, newline included, into `out` (no allocation, for the
// body's tick): returns its length, 0 if it does not fit. The turn is printed with the
// digits scenario.yaml keeps (kYamlDoublePrecision): round it to them before applying.
std::size_t format_commands_row(char* out, std::size_t size, std::uint32_t tick, double t,
                                const Command& change, std::string_view source) noexcept;

// The rows of a commands.csv; a missing file has none. A row that is not one the body
// writes (a torn last line of a crashed body, an edited file) is skipped and counted in
// `skipped` if given.
std::vector<RecordedCommand> read_commands_csv(const std::filesystem::path& file,
                                               std::size_t* skipped = nullptr);

// `s` with the recorded commands added to its `commands` at their ticks' sim times, after
// the scenario's own commands of the same time (the body applies the timeline first, then
// the drive commands of the tick). Rows after the scenario's last tick are left out.
Scenario with_recorded_commands(Scenario s, const std::vector<RecordedCommand>& rows);

// The sim time at which scenario.yaml puts an input recorded at `tick`, so that a replay
// applies it at that tick again: t(k) as the file prints it, or the middle of the tick
// before when t(k) needs more digits than the file keeps.
double replay_time(const Scenario& s, std::uint32_t tick);

// A run-time fault (`hannibal inject`) as physics or the bus applied it.
struct RecordedFault {
  Fault fault;
  std::uint32_t tick = 0;
};
// `s` with the injected faults added to its `faults` at their ticks' sim times, after the
// scenario's own faults of the same time (a stage applies those first). Faults after the
// scenario's last tick are left out.
Scenario with_injected_faults(Scenario s, const std::vector<RecordedFault>& faults);

}  // namespace hannibal::scenario
