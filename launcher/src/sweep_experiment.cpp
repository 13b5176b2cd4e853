// Experiment files: parsing, grid expansion and the validation of every run's scenario
// through the scenario parser, with the experiment file's positions in every error.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/sweep.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/scenario/yaml_input.hpp"  // the same untrusted-YAML checks as scenarios

namespace hannibal::launcher {

namespace {

using scenario::ScenarioError;

constexpr int kMaxSeeds = 1000;
constexpr int kMaxSteps = 1000;
constexpr std::size_t kMaxRuns = 10'000;

struct Where {
  std::string file;
  int line = 0;
  int column = 0;
};

Where where(const std::string& file, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  return {file, m.line >= 0 ? m.line + 1 : 0, m.column >= 0 ? m.column + 1 : 0};
}

[[noreturn]] void fail(const Where& w, const std::string& key, const std::string& problem) {
  throw ScenarioError(w.file, w.line, w.column, key, problem);
}

std::string text_of(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + scenario::detail::shown(node.Scalar()) + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

double number(const std::string& file, const YAML::Node& node, const std::string& key) {
  double v = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, v) || !std::isfinite(v))
    fail(where(file, node), key, "expected a finite number, got " + text_of(node));
  return v;
}

long long integer(const std::string& file, const YAML::Node& node, const std::string& key,
                  long long lo, long long hi) {
  long long v = 0;
  if (!node.IsScalar() || !YAML::convert<long long>::decode(node, v) || v < lo || v > hi) {
    fail(where(file, node), key,
         "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
             text_of(node));
  }
  return v;
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::stringstream ss(path);
  std::string seg;
  while (std::getline(ss, seg, '.')) out.push_back(seg);
  return out;
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// A file-name-safe form of a value that is also a valid scenario name: letters, digits, '.'
// and '-' kept, the rest '_'.
std::string sanitized(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '-';
    out += keep ? c : '_';
  }
  return out.substr(0, 40);
}

YAML::Node value_node(const std::string& text, bool scalar) {
  return scalar ? YAML::Node(text) : YAML::Load(text);
}

std::string flow_text(const YAML::Node& node) {
  YAML::Emitter em;
  em.SetMapFormat(YAML::Flow);
  em.SetSeqFormat(YAML::Flow);
  em << node;
  return em.c_str();
}

// A setting the experiment applies to the base: an axis value or a `set` entry.
struct Setting {
  std::string key_path;
  std::string text;
  bool scalar = true;
  Where at;      // the value
  Where key_at;  // its key (unknown keys are reported there)
};

// Sets `path` in the mapping `root`, creating mappings on the way; a scalar or a list in the
// way is an error at the setting.
void apply(const YAML::Node& root, const Setting& s) {
  const std::vector<std::string> segs = split_path(s.key_path);
  YAML::Node node;
  node.reset(root);
  for (std::size_t i = 0; i + 1 < segs.size(); ++i) {
    YAML::Node next;
    next.reset(node[segs[i]]);
    if (!next.IsDefined() || next.IsNull()) {
      node[segs[i]] = YAML::Node(YAML::NodeType::Map);
      next.reset(node[segs[i]]);
    } else if (!next.IsMap()) {
      std::string prefix;
      for (std::size_t j = 0; j <= i; ++j) prefix += (j ? "." : "") + segs[j];
      fail(s.key_at, s.key_path, "'" + prefix + "' is not a mapping in the base scenario");
    }
    node.reset(next);
  }
  node[segs.back()] = value_node(s.text, s.scalar);
}

bool covers(const std::string& setting_path, const std::string& error_key) {
  if (error_key == setting_path) return true;
  if (error_key.size() <= setting_path.size()) return false;
  const char next = error_key[setting_path.size()];
  return error_key.starts_with(setting_path) && (next == '.' || next == '[');
}

// The deepest node of `root` along the error's key path (for errors in the base itself).
YAML::Node locate(const YAML::Node& root, const std::string& key) {
  YAML::Node node;
  node.reset(root);
  std::string clean = key;
  std::replace(clean.begin(), clean.end(), '[', '.');
  clean.erase(std::remove(clean.begin(), clean.end(), ']'), clean.end());
  for (const std::string& seg : split_path(clean)) {
    YAML::Node next;
    if (node.IsMap()) {
      for (const auto& kv : node) {
        if (kv.first.Scalar() == seg) next = kv.second;
      }
    } else if (node.IsSequence()) {
      char* end = nullptr;
      const unsigned long i = std::strtoul(seg.c_str(), &end, 10);
      if (end != seg.c_str() && i < node.size()) next = node[i];
    }
    if (!next.IsDefined()) break;
    node.reset(next);
  }
  return node;
}

class Builder {
 public:
  Builder(const YAML::Node& base, std::string base_file)
      : base_(base), base_file_(std::move(base_file)) {}

  // The resolved scenario of the base with the settings; scenario errors are reported at
  // the setting they concern, or in the base.
  std::string build(const std::vector<Setting>& settings, const std::string& context) const {
    YAML::Node node = YAML::Clone(base_);
    for (const Setting& s : settings) apply(node, s);
    YAML::Emitter em;
    em << node;
    try {
      return scenario::to_yaml(
          scenario::parse_scenario(em.c_str(), base_file_, controller::has_wire));
    } catch (const ScenarioError& e) {
      const std::string suffix = context.empty() ? "" : " (" + context + ")";
      // The last setting wins, as in apply().
      for (std::size_t i = settings.size(); i-- > 0;) {
        const Setting& s = settings[i];
        if (!covers(s.key_path, e.key())) continue;
        const bool unknown_key = e.problem().starts_with("unknown key");
        fail(unknown_key ? s.key_at : s.at, e.key(), e.problem() + suffix);
      }
      fail(where(base_file_, locate(base_, e.key())), e.key(), e.problem() + suffix);
    }
  }

 private:
  YAML::Node base_;
  std::string base_file_;
};

std::string read_text(const std::filesystem::path& path, const Where& from) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(from, "base", "cannot read the base scenario " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A key path a point may set: dotted scenario keys, and not the two the sweep sets itself.
void check_key_path(const std::string& file, const std::string& section, const YAML::Node& key) {
  const std::string& path = key.Scalar();
  if (path.empty() || path.front() == '.' || path.back() == '.' ||
      path.find("..") != std::string::npos) {
    fail(where(file, key), section,
         "expected a scenario key path such as bus.latency_ms, got '" + path + "'");
  }
  if (path == "seed") fail(where(file, key), section + ".seed", "the sweep sets it: use 'seeds:'");
  if (path == "name") fail(where(file, key), section + ".name", "the sweep sets it: use 'name:'");
}

Axis parse_axis(const std::string& file, const std::string& key_path, const YAML::Node& key,
                const YAML::Node& spec) {
  Axis a;
  a.key_path = key_path;
  const Where at = where(file, key);
  a.line = at.line;
  a.column = at.column;
  check_key_path(file, "axes", key);
  const std::string k = "axes." + key_path;
  if (spec.IsSequence()) {
    if (spec.size() == 0) fail(where(file, spec), k, "expected at least one value");
    for (const auto& v : spec) {
      const Where w = where(file, v);
      a.values.push_back({v.IsScalar() ? v.Scalar() : flow_text(v), w.line, w.column});
    }
    return a;
  }
  if (!spec.IsMap()) {
    fail(where(file, spec), k,
         "expected a list of values or a range {from, to, steps, scale}, got " + text_of(spec));
  }
  YAML::Node range = spec;
  if (spec["range"]) {
    scenario::detail::only_keys(file, spec, k, {"range"});
    range = spec["range"];
    if (!range.IsMap())
      fail(where(file, range), k + ".range", "expected a mapping, got " + text_of(range));
  }
  scenario::detail::only_keys(file, range, k, {"from", "to", "steps", "scale"});
  for (const char* need : {"from", "to", "steps"}) {
    if (!range[need]) fail(where(file, range), k, std::string("a range needs '") + need + "'");
  }
  const double from = number(file, range["from"], k + ".from");
  const double to = number(file, range["to"], k + ".to");
  const int steps = static_cast<int>(integer(file, range["steps"], k + ".steps", 1, kMaxSteps));
  if (auto s = range["scale"]) {
    if (!s.IsScalar() || (s.Scalar() != "lin" && s.Scalar() != "log"))
      fail(where(file, s), k + ".scale", "expected one of lin, log, got " + text_of(s));
    a.log_scale = s.Scalar() == "log";
  }
  if (a.log_scale && (from <= 0 || to <= 0))
    fail(where(file, range), k, "a log range needs from > 0 and to > 0");
  const Where w = where(file, range);
  for (double v : range_values(from, to, steps, a.log_scale))
    a.values.push_back({format_number(v), w.line, w.column});
  return a;
}

}  // namespace

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = {"distance_m",
                                                 "distance_ratio",
                                                 "fell",
                                                 "stall_s",
                                                 "max_abs_roll_deg",
                                                 "max_abs_pitch_deg",
                                                 "heading_change_deg",
                                                 "bus_utilization",
                                                 "bus_utilization_peak",
                                                 "latency_p50_us",
                                                 "latency_p99_us",
                                                 "duty_deferrals",
                                                 "dropped",
                                                 "lost",
                                                 "deadline_misses",
                                                 "real_time_factor",
                                                 "fault_latency_s"};
  return names;
}

bool is_metric(std::string_view name) {
  const auto& names = metric_names();
  if (std::find(names.begin(), names.end(), name) != names.end()) return true;
  constexpr std::string_view kPrefix = "behaviour_events.";
  if (!name.starts_with(kPrefix)) return false;
  const std::string_view rest = name.substr(kPrefix.size());
  for (std::string_view b : controller::kBehaviours) {
    if (rest.starts_with(b) && rest.size() > b.size() && rest[b.size()] == '.') {
      const std::string_view field = rest.substr(b.size() + 1);
      return field == "activations" || field == "active_s";
    }
  }
  return false;
}

std::vector<double> range_values(double from, double to, int steps, bool log_scale) {
  std::vector<double> out;
  if (steps <= 0) return out;
  if (steps == 1) return {from};
  for (int i = 0; i < steps; ++i) {
    const double f = static_cast<double>(i) / (steps - 1);
    out.push_back(log_scale ? from * std::pow(to / from, f) : from + f * (to - from));
  }
  out.back() = to;  // exactly the end the file names, whatever the rounding
  return out;
}

Experiment parse_experiment(std::string_view yaml_text, const std::string& file_name,
                            const std::filesystem::path& dir) {
  const std::string& file = file_name;
  const YAML::Node root = scenario::detail::load_untrusted(yaml_text, file);
  if (!root.IsDefined() || root.IsNull()) throw ScenarioError(file, 1, 1, "", "empty experiment");
  if (!root.IsMap()) fail(where(file, root), "", "expected a mapping, got " + text_of(root));
  scenario::detail::only_keys(file, root, "",
                              {"name", "description", "base", "set", "axes", "seeds", "metrics"});

  Experiment e;
  e.file = file;
  e.name = sanitized(std::filesystem::path(file).stem().string());
  if (auto n = root["name"]) {
    if (!n.IsScalar() || n.Scalar().empty())
      fail(where(file, n), "name", "expected a non-empty string, got " + text_of(n));
    e.name = sanitized(n.Scalar());
  }

  // The base: a file (checked on its own first, so its errors point into it) or inline.
  const YAML::Node base = root["base"];
  if (!base) throw ScenarioError(file, 1, 1, "base", "missing: a scenario file or mapping");
  YAML::Node base_node;
  std::string base_file = file;
  if (base.IsScalar()) {
    std::filesystem::path p = base.Scalar();
    if (p.is_relative()) p = dir / p;
    base_file = p.lexically_normal().string();
    const std::string text = read_text(p, where(file, base));
    (void)scenario::parse_scenario(text, base_file, controller::has_wire);
    base_node.reset(scenario::detail::load_untrusted(text, base_file));
  } else if (base.IsMap()) {
    base_node.reset(base);
  } else {
    fail(where(file, base), "base", "expected a file name or a mapping, got " + text_of(base));
  }
  const Builder builder(base_node, base_file);

  std::vector<Setting> fixed;
  if (auto s = root["set"]) {
    if (!s.IsMap()) fail(where(file, s), "set", "expected a mapping, got " + text_of(s));
    for (const auto& kv : s) {
      check_key_path(file, "set", kv.first);
      fixed.push_back({kv.first.Scalar(),
                       kv.second.IsScalar() ? kv.second.Scalar() : flow_text(kv.second),
                       kv.second.IsScalar(), where(file, kv.second), where(file, kv.first)});
    }
  }

  if (auto axes = root["axes"]) {
    if (!axes.IsMap()) fail(where(file, axes), "axes", "expected a mapping, got " + text_of(axes));
    for (const auto& kv : axes) {
      e.axes.push_back(parse_axis(file, kv.first.Scalar(), kv.first, kv.second));
      for (const Setting& s : fixed) {
        if (covers(s.key_path, e.axes.back().key_path) ||
            covers(e.axes.back().key_path, s.key_path)) {
          fail(where(file, kv.first), "axes." + e.axes.back().key_path,
               "also in 'set' (" + s.key_path + ")");
        }
      }
    }
  }

  Where seeds_at{file, 1, 1};
  if (auto s = root["seeds"]) {
    seeds_at = where(file, s);
    if (s.IsSequence()) {
      if (s.size() == 0) fail(seeds_at, "seeds", "expected at least one seed");
      std::set<std::uint64_t> seen;
      for (const auto& v : s) {
        const auto seed = static_cast<std::uint64_t>(integer(file, v, "seeds", 0, (1LL << 53)));
        if (!seen.insert(seed).second)
          fail(where(file, v), "seeds", "seed " + std::to_string(seed) + " is listed twice");
        e.seeds.push_back(seed);
      }
    } else {
      const auto n = integer(file, s, "seeds", 1, kMaxSeeds);
      for (long long i = 1; i <= n; ++i) e.seeds.push_back(static_cast<std::uint64_t>(i));
    }
  } else {
    e.seeds = {1};
  }

  if (auto m = root["metrics"]) {
    if (!m.IsSequence()) fail(where(file, m), "metrics", "expected a list, got " + text_of(m));
    for (const auto& v : m) {
      if (!v.IsScalar() || !is_metric(v.Scalar())) {
        fail(where(file, v), "metrics",
             "unknown metric " + text_of(v) + "; expected one of: " + join(metric_names()) +
                 ", behaviour_events.<behaviour>.activations|active_s");
      }
      if (std::find(e.metrics.begin(), e.metrics.end(), v.Scalar()) == e.metrics.end())
        e.metrics.push_back(v.Scalar());
    }
  }

  // Each value on its own first, so that its error points at it; then the whole grid.
  auto setting = [&](const Axis& a, const AxisValue& v) {
    const bool scalar = v.text.empty() || (v.text.front() != '{' && v.text.front() != '[');
    return Setting{a.key_path, v.text, scalar, Where{file, v.line, v.column},
                   Where{file, a.line, a.column}};
  };
  (void)builder.build(fixed, "");
  for (const Axis& a : e.axes) {
    for (const AxisValue& v : a.values) {
      std::vector<Setting> settings = fixed;
      settings.push_back((setting(a, v)));
      (void)builder.build(settings, "");
    }
  }

  std::size_t n_points = 1;
  for (const Axis& a : e.axes) n_points *= a.values.size();
  if (n_points * e.seeds.size() > kMaxRuns) {
    fail(where(file, root["axes"]), "axes",
         "the grid has " + std::to_string(n_points * e.seeds.size()) + " runs, more than " +
             std::to_string(kMaxRuns));
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < n_points; ++i) {
    Point p;
    std::size_t rest = i;
    p.value_index.resize(e.axes.size());
    for (std::size_t k = e.axes.size(); k-- > 0;) {
      p.value_index[k] = rest % e.axes[k].values.size();
      rest /= e.axes[k].values.size();
    }
    for (std::size_t k = 0; k < e.axes.size(); ++k) {
      const std::string& path = e.axes[k].key_path;
      const std::string last =
          path.substr(path.rfind('.') == std::string::npos ? 0 : path.rfind('.') + 1);
      p.name += (k ? "_" : "") + last + "-" + sanitized(e.axes[k].values[p.value_index[k]].text);
    }
    if (p.name.empty()) p.name = "base";
    if (!names.insert(p.name).second) p.name += "-" + std::to_string(i);
    e.points.push_back(std::move(p));
  }

  for (std::size_t pi = 0; pi < e.points.size(); ++pi) {
    const Point& p = e.points[pi];
    for (std::uint64_t seed : e.seeds) {
      SweepRun r;
      r.point = pi;
      r.seed = seed;
      r.name = p.name + "-s" + std::to_string(seed);
      std::vector<Setting> settings = fixed;
      for (std::size_t k = 0; k < e.axes.size(); ++k)
        settings.push_back((setting(e.axes[k], e.axes[k].values[p.value_index[k]])));
      settings.push_back({"seed", std::to_string(seed), true, seeds_at, seeds_at});
      settings.push_back(
          {"name", e.name + "-" + r.name, true, Where{file, 1, 1}, Where{file, 1, 1}});
      r.scenario_yaml =
          builder.build(settings, "point " + p.name + ", seed " + std::to_string(seed));
      e.runs.push_back(std::move(r));
    }
  }
  return e;
}

Experiment load_experiment(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path.string(), 0, 0, "", "cannot read the experiment file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_experiment(ss.str(), path.string(), path.parent_path());
}

}  // namespace hannibal::launcher
