// The viewer's replay data model: a run directory (docs/contracts.md §6) read for the web
// page. telemetry.csv and bus.csv are indexed, not loaded: the index holds one byte offset
// per row (and the times of each bus frame), ranges are read from the file on request and
// turned into JSON, so an hour of telemetry costs a few MiB of index. refresh() extends
// the index with the rows appended since (a live run's growing files); a row counts once
// its line is complete. Every method is safe to call from several threads.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::viewer {

// A run directory the viewer cannot show: the message names the path and what is missing.
class RunDirError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A request outside the data (a tick range past the end, a reversed window, too many
// rows): the message says which bound and why. The server answers it with HTTP 400.
class RangeError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The line offsets of a CSV file that may still be growing.
class CsvIndex {
 public:
  explicit CsvIndex(std::filesystem::path path) : path_(std::move(path)) {}
  // Reads what was appended since the last call; returns false while the file (or its
  // header line) does not exist yet.
  bool refresh();
  const std::vector<std::string>& columns() const noexcept { return columns_; }
  std::size_t rows() const noexcept { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  // The text of rows [from, to), each line without its '\n'.
  std::vector<std::string> read_rows(std::size_t from, std::size_t to) const;
  const std::filesystem::path& path() const noexcept { return path_; }
  virtual ~CsvIndex() = default;
  CsvIndex(const CsvIndex&) = delete;
  CsvIndex& operator=(const CsvIndex&) = delete;

 protected:
  // Called for every new complete row (its text), in order.
  virtual void on_row(std::string_view /*line*/) {}

 private:
  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::vector<std::uint64_t> offsets_;  // start of row i; the last entry ends the last row
  std::uint64_t scanned_ = 0;           // bytes of the file looked at
};

// Row limits of one request, so that a page cannot make the server read a whole hour.
inline constexpr std::size_t kMaxTelemetryRowsPerRequest = 10000;
inline constexpr double kMaxBusWindowS = 60.0;
inline constexpr std::size_t kMaxUtilizationWindows = 100000;

class RunData {
 public:
  // Reads scenario.yaml (with the scenario parser) and indexes the CSV files. Throws
  // RunDirError when the directory, scenario.yaml or (unless `live`) telemetry.csv is
  // missing or unreadable. `live`: the run is going on; the files may still be empty.
  explicit RunData(std::filesystem::path run_dir, bool live = false);
  ~RunData();
  RunData(const RunData&) = delete;
  RunData& operator=(const RunData&) = delete;

  // Picks up rows appended since; cheap when nothing changed.
  void refresh();

  const scenario::Scenario& scenario() const noexcept { return scenario_; }
  const std::filesystem::path& dir() const noexcept { return dir_; }
  bool live() const noexcept { return live_; }
  std::size_t ticks() const;
  std::size_t bus_frames() const;
  // summary.json exists and says "complete": true (a live run: once the launcher wrote it).
  bool complete() const;
  // summary.json has been written whole (the run is over, complete or not).
  bool finished() const;

  // The JSON documents of the endpoints (docs/contracts.md §9).
  std::string meta_json() const;
  // Rows [from, to) of telemetry.csv: {"from","to","rows":[[...],...]}; each row's cells
  // in the order of meta's "columns", non-numeric cells as null. Throws RangeError.
  std::string telemetry_json(std::size_t from, std::size_t to) const;
  // Bus frames whose time on the bus (or, never on the bus, whose queueing) meets
  // [t0, t1]: {"t0","t1","frames":[[t_queued,t_start,t_end,src,dst,wire,value,status],...]}.
  // Throws RangeError.
  std::string bus_json(double t0, double t1) const;
  // Frames [from, to) in file order, same row form (the live stream).
  std::string bus_rows_json(std::size_t from, std::size_t to) const;
  // Per bus duty window (bus.duty_window_ms, aligned to t = 0), measured from bus.csv so
  // far: {"columns":[...],"rows":[[t,total,body,L1..R3],...],"window_s","duty_window_s",
  // "duty_cap","max_window_duty","source"}; each figure a share of the window's time.
  // At most kMaxUtilizationWindows rows: a longer run gets whole multiples of the window.
  std::string utilization_json() const;
  // summary.json as written, or null.
  std::string summary_json() const;
  // The terrain as the physics world builds it: boxes and heightfields.
  std::string terrain_json() const;

 private:
  class BusIndex;
  std::filesystem::path dir_;
  bool live_;
  scenario::Scenario scenario_;
  mutable std::mutex mutex_;
  CsvIndex telemetry_;
  std::unique_ptr<BusIndex> bus_;
  // utilization_json's windows so far (bus time per window: total, then per node) and how
  // many of bus.csv's frames they count: a live run's poll adds only the new frames.
  mutable std::vector<std::array<double, model::kNodeCount + 1>> busy_windows_;
  mutable std::size_t busy_frames_counted_ = 0;
};

// One CSV line as a JSON array: numbers as they are written, anything else as a string
// (`strings`) or null. Exposed for the tests.
std::string csv_line_to_json(std::string_view line, bool strings);

}  // namespace hannibal::viewer
