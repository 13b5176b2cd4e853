#include "hannibal/bus_emulator/run_files.hpp"

#include <fstream>
#include <stdexcept>

#include "hannibal/bus_emulator/stats_json.hpp"
#include "hannibal/bus_emulator/trace_csv.hpp"

namespace hannibal::bus {

TraceCsvFile::TraceCsvFile(const std::filesystem::path& path)
    : file_(std::fopen(path.c_str(), "w")) {
  if (file_ == nullptr) throw std::runtime_error("cannot write " + path.string());
  // Unbuffered: drain() writes whole rows in one write(), so a process killed at any moment
  // leaves whole rows only (a stdio buffer would be written out where it fills).
  if (std::setvbuf(file_, nullptr, _IONBF, 0) != 0)
    throw std::runtime_error("cannot unbuffer " + path.string());
  std::fprintf(file_, "%.*s\n", static_cast<int>(kTraceCsvHeader.size()), kTraceCsvHeader.data());
}

TraceCsvFile::~TraceCsvFile() {
  if (file_ != nullptr) std::fclose(file_);
}

void TraceCsvFile::drain(BusModel& model) {
  buffer_.clear();
  for (const FrameRecord& r : model.trace()) {
    append_csv_row(buffer_, r);
    buffer_ += '\n';
  }
  if (!buffer_.empty()) std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
  std::fflush(file_);
  model.clear_trace();
}

void write_stats_json(const std::filesystem::path& path, const Stats& stats,
                      const nlohmann::json& extra) {
  nlohmann::json j = stats;
  if (extra.is_object()) {
    for (const auto& [k, v] : extra.items()) j[k] = v;
  }
  std::ofstream(path) << j.dump(2) << "\n";
}

void write_utilization_csv(const std::filesystem::path& path, const Stats& stats) {
  std::ofstream u(path);
  u << "t,utilization";
  for (int n = 0; n < kNodeCount; ++n) u << "," << node_name(static_cast<NodeId>(n));
  u << "\n";
  for (const UtilizationSample& s : stats.per_second) {
    u << s.t_s << "," << s.total;
    for (double v : s.per_node) u << "," << v;
    u << "\n";
  }
}

}  // namespace hannibal::bus
