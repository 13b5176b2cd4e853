#include "hannibal/scenario/commands_csv.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>

#include "hannibal/scenario/validate.hpp"

namespace hannibal::scenario {

std::size_t format_commands_row(char* out, std::size_t size, std::uint32_t tick, double t,
                                const Command& change, std::string_view source) noexcept {
  std::array<char, 32> turn{};
  if (change.turn)
    std::snprintf(turn.data(), turn.size(), "%.*g", kYamlDoublePrecision, *change.turn);
  const std::string_view gait = change.gait ? to_string(*change.gait) : std::string_view{};
  const std::string_view direction =
      change.direction ? to_string(*change.direction) : std::string_view{};
  const int n = std::snprintf(out, size, "%.9g,%u,%.*s,%s,%.*s,%.*s\n", t, tick,
                              static_cast<int>(gait.size()), gait.data(), turn.data(),
                              static_cast<int>(direction.size()), direction.data(),
                              static_cast<int>(source.size()), source.data());
  return n > 0 && static_cast<std::size_t>(n) < size ? static_cast<std::size_t>(n) : 0;
}

namespace {

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t from = 0;
  for (std::size_t comma = line.find(','); comma != std::string_view::npos;
       comma = line.find(',', from)) {
    cells.push_back(line.substr(from, comma - from));
    from = comma + 1;
  }
  cells.push_back(line.substr(from));
  return cells;
}

bool parse_number(std::string_view cell, double& out) {
  if (cell.empty()) return false;
  const std::string text(cell);  // strtod needs a terminated string
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(out);
}

// A row as the body writes it, or nothing.
std::optional<RecordedCommand> parse_row(std::string_view line) {
  const std::vector<std::string_view> c = split(line);
  if (c.size() != 6) return std::nullopt;
  RecordedCommand r;
  if (!parse_number(c[0], r.t) || r.t < 0.0) return std::nullopt;
  const auto [end, ec] = std::from_chars(c[1].data(), c[1].data() + c[1].size(), r.tick);
  if (ec != std::errc{} || end != c[1].data() + c[1].size() || c[1].empty()) return std::nullopt;
  if (!c[2].empty()) {
    r.change.gait = gait_from_string(c[2]);
    if (!r.change.gait) return std::nullopt;
  }
  if (!c[3].empty()) {
    double turn = 0.0;
    if (!parse_number(c[3], turn) || std::abs(turn) > 1.0) return std::nullopt;
    r.change.turn = turn;
  }
  if (!c[4].empty()) {
    r.change.direction = direction_from_string(c[4]);
    if (!r.change.direction) return std::nullopt;
  }
  if (!r.change.gait && !r.change.turn && !r.change.direction) return std::nullopt;
  r.source = std::string(c[5]);
  return r;
}

}  // namespace

std::vector<RecordedCommand> read_commands_csv(const std::filesystem::path& file,
                                               std::size_t* skipped) {
  std::vector<RecordedCommand> rows;
  std::size_t bad = 0;
  std::ifstream in(file);
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    // a torn last line has no newline: getline then hits the end of the file
    const bool whole = !in.eof();
    if (header) {
      header = false;
      if (line + "\n" == kCommandsCsvHeader) continue;
    }
    if (auto r = whole ? parse_row(line) : std::nullopt) {
      rows.push_back(std::move(*r));
    } else if (!line.empty()) {
      ++bad;
    }
  }
  if (skipped) *skipped = bad;
  return rows;
}

double replay_time(const Scenario& s, std::uint32_t tick) {
  const double tick_s = s.controller.tick_ms / 1000.0;
  const double t = static_cast<double>(tick) * tick_s;  // the tick loop's t(k)
  // An input applies at the first tick with t(k) >= t (1e-9 of slack). t(k) as scenario.yaml
  // prints it normally lands there; a tick whose time needs more digits than the file keeps
  // gets the middle of the tick before it instead.
  const double written = round_to_yaml_precision(t);
  const double at = std::abs(written - t) <= 1e-10
                        ? written
                        : round_to_yaml_precision(t - (tick > 0 ? tick_s / 2 : 0));
  return std::min(at, s.duration_s);
}

namespace {

// Adds each recorded input (`what` picks it out of its row) to `timeline` at its tick's
// replay time, after the scenario's own inputs of that time; rows after the last tick are
// left out.
template <typename Row, typename Input, typename What>
void add_at_ticks(const Scenario& s, const std::vector<Row>& rows, std::vector<Input>& timeline,
                  What what) {
  const std::uint32_t last = last_tick(s);
  for (const Row& r : rows) {
    if (r.tick > last) continue;
    Input input = what(r);
    input.t = replay_time(s, r.tick);
    input.line = 0;
    timeline.push_back(input);
  }
  std::stable_sort(timeline.begin(), timeline.end(),
                   [](const Input& x, const Input& y) { return x.t < y.t; });
}

}  // namespace

Scenario with_injected_faults(Scenario s, const std::vector<RecordedFault>& faults) {
  add_at_ticks(s, faults, s.faults, [](const RecordedFault& r) { return r.fault; });
  return s;
}

Scenario with_recorded_commands(Scenario s, const std::vector<RecordedCommand>& rows) {
  add_at_ticks(s, rows, s.commands, [](const RecordedCommand& r) { return r.change; });
  return s;
}

}  // namespace hannibal::scenario
