// The bus's files in a run directory: bus.csv (streamed), bus_stats.json and
// bus_utilization.csv (at the end). Shared by the bus process and the in-process mode.
#pragma once

#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "hannibal/bus_emulator/bus_model.hpp"

namespace hannibal::bus {

class TraceCsvFile {
 public:
  explicit TraceCsvFile(const std::filesystem::path& path);  // throws std::runtime_error
  TraceCsvFile(const TraceCsvFile&) = delete;
  TraceCsvFile& operator=(const TraceCsvFile&) = delete;
  ~TraceCsvFile();
  // Appends the model's trace rows and clears them from the model.
  void drain(BusModel& model);

 private:
  std::FILE* file_ = nullptr;
  std::string buffer_;
};

// bus_stats.json: the stats (as summary.json's "bus" object) plus `extra` keys.
void write_stats_json(const std::filesystem::path& path, const Stats& stats,
                      const nlohmann::json& extra = {});
// bus_utilization.csv: t,utilization,body,L1..R3 per sim second.
void write_utilization_csv(const std::filesystem::path& path, const Stats& stats);

}  // namespace hannibal::bus
