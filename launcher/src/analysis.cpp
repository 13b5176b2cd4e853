#include "hannibal/launcher/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace hannibal::launcher {

std::optional<std::size_t> Table::find(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  return std::nullopt;
}

std::size_t Table::index(const std::string& name) const {
  if (auto i = find(name)) return *i;
  throw std::runtime_error("telemetry has no column '" + name + "'");
}

std::vector<double> Table::column(const std::string& name) const {
  const std::size_t i = index(name);
  std::vector<double> out;
  out.reserve(rows.size());
  for (const auto& r : rows)
    out.push_back(i < r.size() ? r[i] : std::numeric_limits<double>::quiet_NaN());
  return out;
}

Table read_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  Table t;
  std::string line;
  if (!std::getline(in, line)) return t;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) t.columns.push_back(cell);
  }
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    row.reserve(t.columns.size());
    std::size_t start = 0;
    while (start <= line.size()) {
      const std::size_t comma = line.find(',', start);
      const std::string cell =
          line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      row.push_back(end != cell.c_str() ? v : std::numeric_limits<double>::quiet_NaN());
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    // A row cut short by a crash mid-write is dropped rather than misread.
    if (row.size() == t.columns.size()) t.rows.push_back(std::move(row));
  }
  return t;
}

namespace {
template <typename F>
double fraction(const Table& tel, double t_from, double t_to, F&& predicate) {
  const std::size_t ti = tel.index("t");
  std::size_t n = 0;
  std::size_t hits = 0;
  for (const auto& r : tel.rows) {
    if (r[ti] < t_from || r[ti] >= t_to) continue;
    ++n;
    if (predicate(r)) ++hits;
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN()
                : static_cast<double>(hits) / static_cast<double>(n);
}
}  // namespace

double duty_factor(const Table& tel, const std::string& leg, double t_from, double t_to) {
  const std::size_t c = tel.index(leg + "_contact");
  return fraction(tel, t_from, t_to, [c](const std::vector<double>& r) { return r[c] > 0.5; });
}

double duty_factor_phase(const Table& tel, const std::string& leg, double t_from, double t_to) {
  const std::size_t c = tel.index(leg + "_recovery");
  return fraction(tel, t_from, t_to, [c](const std::vector<double>& r) { return r[c] < 0.5; });
}

std::vector<SwingContact> swing_contacts(const Table& tel, const std::string& leg, double t_from,
                                         double t_to, double stage_s) {
  const std::size_t ti = tel.index("t");
  const std::size_t c = tel.index(leg + "_contact");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<SwingContact> out;
  for (double onset : recovery_onsets(tel, leg, t_from, t_to)) {
    const double end = onset + 2.0 * stage_s;
    if (end >= t_to) break;
    // The row nearest the middle of the recovery, then outwards while the foot is off.
    std::size_t mid = 0;
    while (mid + 1 < tel.rows.size() && tel.rows[mid][ti] < onset + stage_s) ++mid;
    if (tel.rows[mid][c] > 0.5) {
      out.push_back({nan, nan});
      continue;
    }
    std::size_t first = mid;
    while (first > 0 && tel.rows[first - 1][c] < 0.5) --first;
    std::size_t last = mid;
    while (last + 1 < tel.rows.size() && tel.rows[last + 1][c] < 0.5) ++last;
    // Lift-off: the first row without contact; touch-down: the first row with it again.
    const double touch = last + 1 < tel.rows.size() ? tel.rows[last + 1][ti] : nan;
    out.push_back({tel.rows[first][ti] - onset, touch - end});
  }
  return out;
}

std::vector<double> recovery_onsets(const Table& tel, const std::string& leg, double t_from,
                                    double t_to) {
  const std::size_t ti = tel.index("t");
  const std::size_t c = tel.index(leg + "_recovery");
  std::vector<double> out;
  double prev = 1.0;  // an onset needs a preceding support row
  bool have_prev = false;
  for (const auto& r : tel.rows) {
    if (r[ti] < t_from || r[ti] >= t_to) {
      have_prev = false;
      continue;
    }
    if (have_prev && prev < 0.5 && r[c] > 0.5) out.push_back(r[ti]);
    prev = r[c];
    have_prev = true;
  }
  return out;
}

namespace {
bool bit_set(double mask, unsigned bit) {
  const bool valid = std::isfinite(mask) && mask >= 0.0 && mask < 65536.0;
  return valid && ((static_cast<unsigned>(mask) >> bit) & 1U) != 0;
}
}  // namespace

BehaviourActivity behaviour_activity(const Table& tel, unsigned bit) {
  BehaviourActivity a;
  const std::size_t ti = tel.index("t");
  std::vector<std::string> hosts(kLegs.begin(), kLegs.end());
  hosts.emplace_back("body");
  for (const std::string& host : hosts) {
    const auto c = tel.find(host + "_behaviours");
    if (!c) continue;
    bool was = false;
    double last_t = 0.0;
    int edges = 0;
    for (const auto& r : tel.rows) {
      const bool on = bit_set(r[*c], bit);
      if (on && !was) ++edges;
      if (on) a.active_s += r[ti] - last_t;
      last_t = r[ti];
      was = on;
    }
    a.activations += edges;
    if (edges > 0) a.activations_by_host[host] = edges;
  }
  return a;
}

namespace {
// The first sim time at or after `from` when `host`'s bit `bit` is `set`.
std::optional<double> first_with(const Table& tel, const std::string& host, unsigned bit,
                                 double from, bool set) {
  const auto c = tel.find(host + "_behaviours");
  if (!c) return std::nullopt;
  const std::size_t ti = tel.index("t");
  for (const auto& r : tel.rows) {
    if (r[ti] >= from - 1e-9 && bit_set(r[*c], bit) == set) return r[ti];
  }
  return std::nullopt;
}
}  // namespace

std::optional<double> first_active(const Table& tel, const std::string& host, unsigned bit,
                                   double from) {
  return first_with(tel, host, bit, from, true);
}

std::optional<double> first_inactive(const Table& tel, const std::string& host, unsigned bit,
                                     double from) {
  return first_with(tel, host, bit, from, false);
}

std::optional<double> first_clear(const Table& tel, unsigned bit, double from) {
  std::vector<std::size_t> columns;
  for (const std::string& leg : kLegs)
    if (const auto c = tel.find(leg + "_behaviours")) columns.push_back(*c);
  if (const auto c = tel.find("body_behaviours")) columns.push_back(*c);
  const std::size_t ti = tel.index("t");
  for (const auto& r : tel.rows) {
    if (r[ti] < from - 1e-9) continue;
    bool any = false;
    for (const std::size_t c : columns) any = any || bit_set(r[c], bit);
    if (!any) return r[ti];
  }
  return std::nullopt;
}

double mean_phase_lag(const std::vector<double>& a, const std::vector<double>& b, double period) {
  if (a.empty() || b.empty() || period <= 0) return std::numeric_limits<double>::quiet_NaN();
  // Circular mean of (b_next - a) / period, so lags near 0 and 1 average correctly.
  double sx = 0;
  double sy = 0;
  int n = 0;
  for (double ta : a) {
    auto it = std::lower_bound(b.begin(), b.end(), ta - 1e-9);
    if (it == b.end()) break;
    const double lag = std::fmod((*it - ta) / period, 1.0);
    sx += std::cos(2 * std::numbers::pi * lag);
    sy += std::sin(2 * std::numbers::pi * lag);
    ++n;
  }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  double phase = std::atan2(sy, sx) / (2 * std::numbers::pi);
  if (phase < 0) phase += 1.0;
  return phase;
}

namespace {
std::optional<double> median_in(const Table& tel, std::size_t column, double from, double to) {
  const std::size_t ti = tel.index("t");
  std::vector<double> v;
  for (const auto& r : tel.rows)
    if (r[ti] >= from - 1e-9 && r[ti] <= to + 1e-9) v.push_back(r[column]);
  if (v.empty()) return std::nullopt;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}
}  // namespace

FaultResponse fault_response(const Table& tel, const std::string& leg, double fault_t, double at) {
  FaultResponse out;
  const std::size_t ti = tel.index("t");
  const double end = tel.rows.empty() ? 0.0 : tel.rows.back()[ti];
  if (const auto mi = tel.find("M")) {
    // M just before the recognition's row (the network may answer in that very row).
    std::optional<double> last;
    for (const auto& r : tel.rows) {
      if (std::isnan(r[*mi])) continue;
      if (r[ti] < at - 1e-9) {
        last = r[*mi];
        continue;
      }
      if (r[ti] > at + kFaultResponseWindowS) break;
      if (!out.m_before) out.m_before = last.value_or(r[*mi]);
      if (r[*mi] != *out.m_before) {
        out.m_after = r[*mi];
        out.m_changed_t = r[ti];
        break;
      }
    }
  }
  if (const auto ci = tel.find(leg + "_contact")) {
    std::optional<double> off_since;
    bool held = false;  // off for kLiftedClearS
    for (const auto& r : tel.rows) {
      if (r[ti] < at - 1e-9) continue;
      if (r[*ci] != 0.0) {
        off_since.reset();
        continue;
      }
      if (!off_since) off_since = r[ti];
      if (r[ti] - *off_since >= kLiftedClearS - 1e-9) {
        held = true;
        break;
      }
    }
    // Or off from there to the run's end, for at least a second.
    if (off_since && (held || end - *off_since >= 1.0 - 1e-9)) out.lifted_clear_t = off_since;
  }
  // A fault in the first second has no height of the settled body to compare with.
  if (fault_t >= 1.0) {
    const auto before = median_in(tel, tel.index("z"), fault_t - 1.0, fault_t);
    const auto after = median_in(tel, tel.index("z"), at + 1.0, at + 3.0);
    if (before && after) out.body_raise_m = *after - *before;
  }
  return out;
}

Motion motion(const Table& tel, double t_from, double t_to) {
  Motion m;
  const std::size_t ti = tel.index("t");
  const std::size_t xi = tel.index("x");
  const std::size_t yi = tel.index("y");
  const std::size_t zi = tel.index("z");
  const std::size_t ri = tel.index("roll");
  const std::size_t pi = tel.index("pitch");
  const std::size_t wi = tel.index("yaw");
  const double rad2deg = 180.0 / std::numbers::pi;
  bool first = true;
  double x0 = 0;
  double y0 = 0;
  double z0 = 0;
  double prev_yaw = 0;
  double prev_x = 0;
  double prev_y = 0;
  double heading = 0;
  m.min_z = std::numeric_limits<double>::infinity();
  for (const auto& r : tel.rows) {
    if (r[ti] < t_from || r[ti] > t_to) continue;
    if (first) {
      x0 = r[xi];
      y0 = r[yi];
      z0 = r[zi];
      prev_yaw = r[wi];
      prev_x = x0;
      prev_y = y0;
      first = false;
    }
    double dyaw = r[wi] - prev_yaw;
    while (dyaw > std::numbers::pi) dyaw -= 2 * std::numbers::pi;
    while (dyaw < -std::numbers::pi) dyaw += 2 * std::numbers::pi;
    heading += dyaw;
    prev_yaw = r[wi];
    m.travel_m += (r[xi] - prev_x) * std::cos(r[wi]) + (r[yi] - prev_y) * std::sin(r[wi]);
    prev_x = r[xi];
    prev_y = r[yi];
    m.distance_m = r[xi] - x0;
    m.lateral_m = r[yi] - y0;
    m.max_abs_roll_deg = std::max(m.max_abs_roll_deg, std::abs(r[ri]) * rad2deg);
    m.max_abs_pitch_deg = std::max(m.max_abs_pitch_deg, std::abs(r[pi]) * rad2deg);
    m.min_z = std::min(m.min_z, r[zi] - z0);
  }
  m.heading_change_deg = heading * rad2deg;
  // Fallen: tipped past 30 degrees. (Slopes up to the figure 17 limits stay well below.)
  m.fell = m.max_abs_roll_deg > 30.0 || m.max_abs_pitch_deg > 30.0;
  if (first) m.min_z = 0;
  return m;
}

std::pair<double, double> steady_window(const scenario::Scenario& s, double sim_end) {
  const int m = scenario::stages_per_period(s.gait);
  const double period = m * s.controller.stage_s;
  double t_to = sim_end;
  for (const auto& c : s.commands) {
    if (c.gait || c.direction) {
      t_to = std::min(t_to, c.t);
      break;
    }
  }
  // Whole periods only, so that every leg's recovery is counted as often as its support.
  const double t_from = std::min(2.0 * period, t_to);
  if (period <= 0.0 || t_to - t_from < period) return {t_from, t_to};
  return {t_from, t_from + std::floor((t_to - t_from) / period + 1e-9) * period};
}

double predicted_distance_m(const scenario::Scenario& s, double t_from, double t_to) {
  const int m = scenario::stages_per_period(s.gait);
  if (m <= 2) return std::numeric_limits<double>::quiet_NaN();
  const double centre_share = 1.0 - std::abs(s.turn);
  return centre_share * s.controller.stride_m * (t_to - t_from) / ((m - 2) * s.controller.stage_s);
}

double stall_s(const Table& tel, double stage_s, double t_from, double t_to) {
  const std::size_t ti = tel.index("t");
  std::vector<std::size_t> legs;
  legs.reserve(kLegs.size());
  for (const std::string& leg : kLegs) legs.push_back(tel.index(leg + "_recovery"));
  double longest = 0.0;
  double start = std::numeric_limits<double>::quiet_NaN();
  double last = 0.0;
  for (const auto& r : tel.rows) {
    if (r[ti] < t_from || r[ti] >= t_to) continue;
    const bool all_support =
        std::all_of(legs.begin(), legs.end(), [&r](std::size_t c) { return r[c] < 0.5; });
    if (all_support && std::isnan(start)) start = r[ti];
    if (!all_support && !std::isnan(start)) {
      longest = std::max(longest, r[ti] - start);
      start = std::numeric_limits<double>::quiet_NaN();
    }
    last = r[ti];
  }
  if (!std::isnan(start)) longest = std::max(longest, last - start);
  // Rows are a tick apart: a stretch of exactly one stage can measure a hair over it.
  const double tick = tel.size() >= 2 ? tel.rows[1][ti] - tel.rows[0][ti] : 0.0;
  return longest > stage_s + 0.5 * tick ? longest : 0.0;
}

}  // namespace hannibal::launcher
