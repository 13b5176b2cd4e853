#include "hannibal/viewer/run_data.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/model/bus_frame.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/terrain.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::viewer {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::size_t kReadChunk = std::size_t{1} << 20;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// JSON's number grammar: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
bool is_json_number(std::string_view s) noexcept {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t start = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    return i > start;
  };
  if (i < s.size() && s[i] == '-') ++i;
  if (i < s.size() && s[i] == '0') {
    ++i;
  } else if (!digits()) {
    return false;
  }
  if (i < s.size() && s[i] == '.') {
    ++i;
    if (!digits()) return false;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (!digits()) return false;
  }
  return i == s.size();
}

// Names (bus nodes, statuses): letters, digits and '_' only, so no escaping is needed.
bool is_plain_word(std::string_view s) noexcept {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

double parse_double(std::string_view s) noexcept {
  double v = kNaN;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return kNaN;
  return v;
}

std::vector<std::string_view> split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(sep, start);
    out.push_back(line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string format_double(double v) {
  if (!std::isfinite(v)) return "null";
  std::array<char, 32> buf{};
  const auto [ptr, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  if (ec != std::errc()) return "null";
  return {buf.data(), ptr};
}

// meta's "commands": the markers of the timeline (scenario.yaml and commands.csv).
json commands_json(const scenario::Scenario& s, const fs::path& dir) {
  // scenario.yaml's commands, and the drive commands of commands.csv: a finished driven
  // run's scenario.yaml has them already (the launcher folds them in at replay_time of
  // their tick), and a live one not yet; either way each is one marker, with its source.
  const std::vector<scenario::RecordedCommand> recorded =
      scenario::read_commands_csv(dir / std::string(scenario::kCommandsCsvFile));
  std::vector<bool> matched(recorded.size(), false);
  const auto entry = [](double t, const scenario::Command& c) {
    json e = {{"t", t}};
    if (c.gait) e["gait"] = scenario::to_string(*c.gait);
    if (c.turn) e["turn"] = *c.turn;
    if (c.direction) e["direction"] = scenario::to_string(*c.direction);
    return e;
  };
  std::vector<json> out;
  for (const scenario::Command& c : s.commands) {
    json e = entry(c.t, c);
    e["source"] = "scenario";
    for (std::size_t i = 0; i < recorded.size(); ++i) {
      const scenario::RecordedCommand& r = recorded[i];
      if (matched[i] || r.change.gait != c.gait || r.change.turn != c.turn ||
          r.change.direction != c.direction ||
          std::abs(scenario::replay_time(s, r.tick) - c.t) > 1e-9)
        continue;
      matched[i] = true;
      e["source"] = r.source;
      e["tick"] = r.tick;
      break;
    }
    out.push_back(std::move(e));
  }
  for (std::size_t i = 0; i < recorded.size(); ++i) {
    if (matched[i]) continue;
    json e = entry(recorded[i].t, recorded[i].change);
    e["source"] = recorded[i].source;
    e["tick"] = recorded[i].tick;
    out.push_back(std::move(e));
  }
  std::stable_sort(out.begin(), out.end(), [](const json& a, const json& b) {
    return a["t"].get<double>() < b["t"].get<double>();
  });
  return out;
}

}  // namespace

std::string csv_line_to_json(std::string_view line, bool strings) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::string out = "[";
  bool first = true;
  for (std::string_view cell : split(line, ',')) {
    if (!first) out += ',';
    first = false;
    if (is_json_number(cell)) {
      out.append(cell);
    } else if (strings && is_plain_word(cell)) {
      out.append("\"").append(cell).append("\"");
    } else {
      out += "null";
    }
  }
  out += ']';
  return out;
}

// --- CsvIndex ------------------------------------------------------------------------

bool CsvIndex::refresh() {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path_, ec);
  if (ec) return !columns_.empty();
  if (size < scanned_) {  // replaced or truncated: start again
    columns_.clear();
    offsets_.clear();
    scanned_ = 0;
  }
  if (size == scanned_) return !columns_.empty();
  std::ifstream in(path_, std::ios::binary);
  if (!in) return !columns_.empty();
  in.seekg(static_cast<std::streamoff>(scanned_));
  std::string chunk(kReadChunk, '\0');
  std::string pending;  // the start of a line that continues in the next chunk
  std::uint64_t pos = scanned_;
  while (pos < size) {
    in.read(chunk.data(),
            static_cast<std::streamsize>(std::min<std::uint64_t>(kReadChunk, size - pos)));
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got == 0) break;
    std::size_t start = 0;
    for (std::size_t i = 0; i < got; ++i) {
      if (chunk[i] != '\n') continue;
      pending.append(chunk, start, i - start);
      const std::uint64_t line_end = pos + i + 1;
      if (columns_.empty()) {
        std::string_view header(pending);
        if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
        for (std::string_view c : split(header, ',')) columns_.emplace_back(c);
        offsets_.push_back(line_end);
      } else {
        on_row(pending);
        offsets_.push_back(line_end);
      }
      scanned_ = line_end;
      pending.clear();
      start = i + 1;
    }
    pending.append(chunk, start, got - start);
    pos += got;
  }
  return !columns_.empty();
}

std::vector<std::string> CsvIndex::read_rows(std::size_t from, std::size_t to) const {
  std::vector<std::string> out;
  if (from >= to || to > rows()) return out;
  std::ifstream in(path_, std::ios::binary);
  const std::uint64_t begin = offsets_[from];
  const std::uint64_t end = offsets_[to];
  std::string text(static_cast<std::size_t>(end - begin), '\0');
  in.seekg(static_cast<std::streamoff>(begin));
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  out.reserve(to - from);
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    out.emplace_back(text, start, nl - start);
    start = nl + 1;
  }
  return out;
}

// --- the bus index --------------------------------------------------------------------

class RunData::BusIndex : public CsvIndex {
 public:
  struct Frame {
    double t_queued;
    double t_start;  // NaN: never on the bus
    double t_end;
    int src;  // node id, -1 if unknown
  };
  using CsvIndex::CsvIndex;
  const std::vector<Frame>& frames() const noexcept { return frames_; }
  // The longest time from queueing to the end of a transfer: how far back of a window a
  // frame queued earlier may still be on the bus.
  double max_span() const noexcept { return max_span_; }
  bool sorted() const noexcept { return sorted_; }

 protected:
  void on_row(std::string_view line) override {
    const std::vector<std::string_view> cells = split(line, ',');
    Frame f{kNaN, kNaN, kNaN, -1};
    if (cells.size() >= 4) {
      f.t_queued = parse_double(cells[0]);
      f.t_start = parse_double(cells[1]);
      f.t_end = parse_double(cells[2]);
      if (const auto n = model::node_from_name(cells[3]); n && model::is_node(*n)) f.src = *n;
    }
    if (!frames_.empty() && !(f.t_queued >= frames_.back().t_queued)) sorted_ = false;
    if (std::isfinite(f.t_end) && std::isfinite(f.t_queued))
      max_span_ = std::max(max_span_, f.t_end - f.t_queued);
    frames_.push_back(f);
  }

 private:
  std::vector<Frame> frames_;
  double max_span_ = 0.0;
  bool sorted_ = true;
};

// --- RunData ---------------------------------------------------------------------------

RunData::RunData(fs::path run_dir, bool live)
    : dir_(std::move(run_dir)),
      live_(live),
      telemetry_(dir_ / "telemetry.csv"),
      bus_(std::make_unique<BusIndex>(dir_ / "bus.csv")) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec))
    throw RunDirError(dir_.string() + ": not a run directory (no such directory)");
  const fs::path scenario_file = dir_ / "scenario.yaml";
  if (!fs::is_regular_file(scenario_file, ec))
    throw RunDirError(dir_.string() + ": not a run directory: scenario.yaml is missing");
  try {
    scenario_ = scenario::load_scenario(scenario_file);
  } catch (const scenario::ScenarioError& e) {
    throw RunDirError(dir_.string() + ": bad scenario.yaml: " + e.what());
  }
  const bool have_telemetry = telemetry_.refresh();
  if (!live_ && !have_telemetry) {
    throw RunDirError(dir_.string() + ": not a run directory: telemetry.csv is " +
                      (fs::exists(telemetry_.path(), ec) ? "empty (no header)" : "missing"));
  }
  bus_->refresh();
}

RunData::~RunData() = default;

void RunData::refresh() {
  const std::lock_guard lock(mutex_);
  telemetry_.refresh();
  bus_->refresh();
}

std::size_t RunData::ticks() const {
  const std::lock_guard lock(mutex_);
  return telemetry_.rows();
}

std::size_t RunData::bus_frames() const {
  const std::lock_guard lock(mutex_);
  return bus_->rows();
}

bool RunData::finished() const {
  // The launcher writes summary.json last; until it parses whole, the run is not over.
  return json::parse(read_file(dir_ / "summary.json"), nullptr, false).is_object();
}

bool RunData::complete() const {
  const json summary = json::parse(read_file(dir_ / "summary.json"), nullptr, false);
  return summary.is_object() && summary.value("complete", false);
}

std::string RunData::meta_json() const {
  const scenario::Scenario& s = scenario_;
  const model::RobotModel& m = model::kHannibal;
  json j;
  j["scenario"] = s.name;
  j["run_dir"] = fs::absolute(dir_).string();
  j["live"] = live_;
  j["finished"] = finished();
  j["complete"] = complete();
  {
    const std::lock_guard lock(mutex_);
    j["ticks"] = telemetry_.rows();
    j["columns"] = telemetry_.columns();
    j["bus_frames"] = bus_->rows();
    j["bus_columns"] = bus_->columns();
  }
  j["dt"] = s.controller.tick_ms / 1000.0;
  j["duration_s"] = s.duration_s;
  j["expected_ticks"] = scenario::last_tick(s) + 1;
  j["mode"] = scenario::to_string(s.mode);
  j["hosting"] = scenario::to_string(s.hosting);
  j["gait"] = scenario::to_string(s.gait);
  j["stage_s"] = s.controller.stage_s;
  j["legs"] = model::kLegNames;
  j["nodes"] = model::kNodeNames;
  j["behaviours"] = controller::kBehaviours;
  json statuses = json::array();
  for (auto st = static_cast<int>(model::FrameStatus::queued);
       st <= static_cast<int>(model::FrameStatus::rejected); ++st)
    statuses.push_back(model::to_string(static_cast<model::FrameStatus>(st)));
  j["bus_statuses"] = statuses;
  json hips = json::array();
  for (int leg = 0; leg < model::kNumLegs; ++leg) {
    const model::Vec3 h = m.hip_position(leg);
    hips.push_back({h.x, h.y, h.z});
  }
  // The geometry the page draws with: legs are straight (swing and lift at the hip, then
  // the prismatic extension), so hip → foot centre is the whole leg.
  j["robot"] = {{"body_length", m.body_length},   {"body_width", m.body_width},
                {"body_height", m.body_height},   {"hips", hips},
                {"foot_radius", m.foot_radius()}, {"thigh_radius", m.thigh_radius},
                {"shank_radius", m.shank_radius}, {"thigh_length", m.thigh_length}};
  j["commands"] = commands_json(s, dir_);
  json faults = json::array();
  for (const scenario::Fault& f : s.faults) {
    std::string text = std::string(scenario::to_string(f.action)) + " " + f.target;
    switch (f.action) {
      case scenario::FaultAction::sensor:
        text += " " + f.channel + " " + std::string(scenario::to_string(f.sensor_kind));
        break;
      case scenario::FaultAction::joint:
        text += " " + std::string(scenario::to_string(f.joint)) + " " +
                std::string(scenario::to_string(f.joint_kind));
        break;
      case scenario::FaultAction::wire:
        text += " " + std::string(scenario::to_string(f.wire_kind));
        break;
      default: break;
    }
    faults.push_back({{"t", f.t},
                      {"action", scenario::to_string(f.action)},
                      {"target", f.target},
                      {"text", text}});
  }
  j["faults"] = faults;
  return j.dump();
}

std::string RunData::telemetry_json(std::size_t from, std::size_t to) const {
  std::vector<std::string> lines;
  {
    const std::lock_guard lock(mutex_);
    const std::size_t n = telemetry_.rows();
    if (from > to)
      throw RangeError("telemetry: from=" + std::to_string(from) +
                       " is after to=" + std::to_string(to));
    if (to > n)
      throw RangeError("telemetry: to=" + std::to_string(to) + " is past the last row (" +
                       std::to_string(n) + " ticks)");
    if (to - from > kMaxTelemetryRowsPerRequest)
      throw RangeError("telemetry: " + std::to_string(to - from) + " rows asked, at most " +
                       std::to_string(kMaxTelemetryRowsPerRequest) + " per request");
    lines = telemetry_.read_rows(from, to);
  }
  std::string out =
      "{\"from\":" + std::to_string(from) + ",\"to\":" + std::to_string(to) + ",\"rows\":[";
  out.reserve(out.size() + lines.size() * 700);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i > 0) out += ',';
    out += csv_line_to_json(lines[i], false);
  }
  out += "]}";
  return out;
}

std::string RunData::bus_json(double t0, double t1) const {
  if (!std::isfinite(t0) || !std::isfinite(t1))
    throw RangeError("bus: t0 and t1 must be finite numbers (s)");
  if (t0 > t1)
    throw RangeError("bus: t0=" + format_double(t0) + " is after t1=" + format_double(t1));
  if (t1 - t0 > kMaxBusWindowS)
    throw RangeError("bus: window of " + format_double(t1 - t0) + " s, at most " +
                     format_double(kMaxBusWindowS) + " s per request");
  std::vector<std::string> lines;
  {
    const std::lock_guard lock(mutex_);
    const auto& frames = bus_->frames();
    std::size_t lo = 0;
    std::size_t hi = frames.size();
    if (bus_->sorted()) {
      const double from = t0 - bus_->max_span();
      lo = static_cast<std::size_t>(
          std::lower_bound(frames.begin(), frames.end(), from,
                           [](const BusIndex::Frame& f, double t) { return f.t_queued < t; }) -
          frames.begin());
      hi = static_cast<std::size_t>(
          std::upper_bound(frames.begin(), frames.end(), t1,
                           [](double t, const BusIndex::Frame& f) { return t < f.t_queued; }) -
          frames.begin());
    }
    if (lo < hi) {
      const std::vector<std::string> candidates = bus_->read_rows(lo, hi);
      for (std::size_t i = lo; i < hi && i - lo < candidates.size(); ++i) {
        const BusIndex::Frame& f = frames[i];
        const bool meets = std::isfinite(f.t_start) ? (f.t_end >= t0 && f.t_start <= t1)
                                                    : (f.t_queued >= t0 && f.t_queued <= t1);
        if (meets) lines.push_back(candidates[i - lo]);
      }
    }
  }
  std::string out =
      "{\"t0\":" + format_double(t0) + ",\"t1\":" + format_double(t1) + ",\"frames\":[";
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i > 0) out += ',';
    out += csv_line_to_json(lines[i], true);
  }
  out += "]}";
  return out;
}

std::string RunData::bus_rows_json(std::size_t from, std::size_t to) const {
  std::vector<std::string> lines;
  {
    const std::lock_guard lock(mutex_);
    to = std::min(to, bus_->rows());
    if (from < to) lines = bus_->read_rows(from, to);
  }
  std::string out = "[";
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i > 0) out += ',';
    out += csv_line_to_json(lines[i], true);
  }
  out += "]";
  return out;
}

std::string RunData::utilization_json() const {
  json j;
  json columns = json::array({"t", "utilization"});
  for (std::string_view n : model::kNodeNames) columns.push_back(n);
  j["columns"] = columns;
  // The windows the bus's duty cap is enforced over (bus.duty_window_ms), aligned to t = 0;
  // widened to a whole multiple of it if a long run would have too many.
  const double duty_window_s = scenario_.bus.duty_window_ms / 1000.0;
  double window_s = duty_window_s;
  const double span_s = std::max(scenario_.duration_s, 1.0) + 1.0;
  if (span_s / window_s > static_cast<double>(kMaxUtilizationWindows))
    window_s *= std::ceil(span_s / window_s / static_cast<double>(kMaxUtilizationWindows));
  j["window_s"] = window_s;
  j["duty_window_s"] = duty_window_s;
  j["duty_cap"] = scenario_.bus.duty_cap;
  // The busiest sliding duty window the bus itself measured (summary.json's bus
  // max_window_duty, which the sweep's bus_utilization_peak falls back to): the windows here never
  // exceed it while the cap is on. null until the run is over; 0 with the cap off (the bus
  // measures it only then).
  const json summary = json::parse(read_file(dir_ / "summary.json"), nullptr, false);
  const json* bus = summary.is_object() && summary.contains("bus") ? &summary["bus"] : nullptr;
  j["max_window_duty"] = bus != nullptr && bus->is_object() && bus->contains("max_window_duty")
                             ? (*bus)["max_window_duty"]
                             : json(nullptr);
  // Each window's share of bus time, total and per sending node, from bus.csv's frames so
  // far (a frame is bus time from t_start to t_end; a frame across a boundary counts in
  // both windows by its part in each). The frames only grow, so the windows are kept and
  // each call counts the frames that came since the last.
  std::vector<std::array<double, model::kNodeCount + 1>> busy;
  const auto max_windows = static_cast<std::size_t>(std::ceil(span_s / window_s));
  {
    const std::lock_guard lock(mutex_);
    const std::vector<BusIndex::Frame>& frames = bus_->frames();
    std::vector<std::array<double, model::kNodeCount + 1>>& kept = busy_windows_;
    for (std::size_t i = busy_frames_counted_; i < frames.size(); ++i) {
      const BusIndex::Frame& f = frames[i];
      if (!std::isfinite(f.t_start) || !std::isfinite(f.t_end) || f.t_end <= f.t_start ||
          f.t_start < 0)
        continue;
      for (auto w = static_cast<std::size_t>(std::floor(f.t_start / window_s));
           w < max_windows && static_cast<double>(w) * window_s < f.t_end; ++w) {
        const double lo = static_cast<double>(w) * window_s;
        const double overlap = std::min(f.t_end, lo + window_s) - std::max(f.t_start, lo);
        if (overlap <= 0) continue;
        if (kept.size() <= w) kept.resize(w + 1, {});
        kept[w][0] += overlap;
        if (f.src >= 0) kept[w][static_cast<std::size_t>(f.src) + 1] += overlap;
      }
    }
    busy_frames_counted_ = frames.size();
    busy = kept;
  }
  json rows = json::array();
  for (std::size_t w = 0; w < busy.size(); ++w) {
    json r = json::array({static_cast<double>(w) * window_s});
    for (double b : busy[w]) r.push_back(b / window_s);
    rows.push_back(r);
  }
  j["source"] = "bus.csv";
  j["rows"] = rows;
  return j.dump();
}

std::string RunData::summary_json() const {
  const json summary = json::parse(read_file(dir_ / "summary.json"), nullptr, false);
  return summary.is_discarded() ? "null" : summary.dump();
}

std::string RunData::terrain_json() const {
  json j;
  try {
    const physics::Terrain terrain(scenario_.terrain, scenario_.seed);
    json boxes = json::array();
    for (const physics::TerrainBox& b : terrain.boxes()) {
      boxes.push_back({{"center", {b.center.x, b.center.y, b.center.z}},
                       {"half", {b.half_extents.x, b.half_extents.y, b.half_extents.z}},
                       {"pitch", b.pitch},
                       {"yaw", b.yaw},
                       {"feature", b.feature}});
    }
    json fields = json::array();
    for (const physics::TerrainHeightfield& h : terrain.heightfields()) {
      json z = json::array();
      for (double v : h.z) z.push_back(std::round(v * 1e5) / 1e5);
      fields.push_back({{"x0", h.x0},
                        {"y0", h.y0},
                        {"dx", h.dx},
                        {"dy", h.dy},
                        {"nx", h.nx},
                        {"ny", h.ny},
                        {"z", z},
                        {"feature", h.feature}});
    }
    j["boxes"] = boxes;
    j["heightfields"] = fields;
    j["flat_ground"] = terrain.flat_ground();
    j["min_x"] = terrain.min_x();
    j["max_x"] = terrain.max_x();
    j["half_width"] = physics::Terrain::kGroundHalfWidth;
  } catch (const std::invalid_argument& e) {
    j["error"] = e.what();
  }
  json features = json::array();
  for (const scenario::TerrainFeature& f : scenario_.terrain)
    features.push_back({{"type", scenario::to_string(f.type)}, {"x", f.x}, {"line", f.line}});
  j["features"] = features;
  return j.dump();
}

}  // namespace hannibal::viewer
