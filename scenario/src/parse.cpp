#include "hannibal/scenario/parse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "hannibal/scenario/validate.hpp"
#include "hannibal/scenario/yaml_input.hpp"

namespace hannibal::scenario {

ScenarioError::ScenarioError(std::string file, int line, int column, std::string key,
                             std::string problem)
    : std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                         (key.empty() ? std::string() : "key '" + key + "': ") + problem),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)),
      problem_(std::move(problem)) {}

namespace {

// Walks the YAML tree with the file name and the dotted key path at hand, so that every
// error can say where it is.
class Reader {
 public:
  explicit Reader(std::string file, const WireNameCheck* known_wire = nullptr)
      : file_(std::move(file)), known_wire_(known_wire) {}
  // Whether the network has the wire (true when the caller gave no check).
  bool known_wire(std::string_view name) const {
    return known_wire_ == nullptr || !*known_wire_ || (*known_wire_)(name);
  }

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key,
                         const std::string& problem) const {
    detail::fail_at(file_, node.Mark(), key, problem);
  }

  static std::string text_of(const YAML::Node& node) {
    if (node.IsScalar()) return detail::shown(node.Scalar());
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a mapping";
    return "nothing";
  }

  void expect_map(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) fail(node, key, "expected a mapping, got " + text_of(node));
  }

  // The name of a mapping key. load_untrusted has already refused complex, empty and
  // duplicate keys; this only keeps a tree built some other way from being misread.
  const std::string& key_of(const YAML::Node& key, const std::string& prefix) const {
    if (!key.IsScalar()) fail(key, prefix, "expected a key (a plain name), got " + text_of(key));
    return key.Scalar();
  }

  // Rejects keys that are not in `allowed`, naming the allowed ones.
  void only_keys(const YAML::Node& node, const std::string& prefix,
                 std::initializer_list<std::string_view> allowed) const {
    detail::only_keys(file_, node, prefix, allowed);
  }

  double number(const YAML::Node& node, const std::string& key, double lo, double hi) const {
    double v = 0.0;
    // yaml-cpp reads .inf and .nan; an overflowing literal such as 1e999 does not decode.
    const bool decoded = node.IsScalar() && YAML::convert<double>::decode(node, v);
    if (!decoded || !std::isfinite(v) || v < lo || v > hi) {
      fail(node, key,
           std::string("expected a ") + (decoded && !std::isfinite(v) ? "finite " : "") +
               "number in [" + fmt(lo) + ", " + fmt(hi) + "], got '" + text_of(node) + "'");
    }
    return v;
  }

  double positive(const YAML::Node& node, const std::string& key, double hi) const {
    const double v = number(node, key, 0.0, hi);
    if (v <= 0.0)
      fail(node, key, "expected a number in (0, " + fmt(hi) + "], got '" + text_of(node) + "'");
    return v;
  }

  long long integer(const YAML::Node& node, const std::string& key, long long lo,
                    long long hi) const {
    long long v = 0;
    if (!node.IsScalar() || !YAML::convert<long long>::decode(node, v)) {
      fail(node, key,
           "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
               "], got '" + text_of(node) + "'");
    }
    if (v < lo || v > hi) {
      fail(node, key,
           "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
               "], got '" + text_of(node) + "'");
    }
    return v;
  }

  double knob(const YAML::Node& node, const std::string& key, const BusKnob& k) const {
    const double v = number(node, key, k.lo, k.hi);
    if (!in_range(k, v))
      fail(node, key, "expected a number in " + range_text(k) + ", got '" + text_of(node) + "'");
    return v;
  }

  bool boolean(const YAML::Node& node, const std::string& key) const {
    bool v = false;
    if (!node.IsScalar() || !YAML::convert<bool>::decode(node, v)) {
      fail(node, key, "expected true or false, got '" + text_of(node) + "'");
    }
    return v;
  }

  std::string string(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar() || node.Scalar().empty())
      fail(node, key, "expected a non-empty string, got " + text_of(node));
    return node.Scalar();
  }

  template <typename T>
  T choice(const YAML::Node& node, const std::string& key,
           std::optional<T> (*from)(std::string_view), const char* allowed) const {
    if (node.IsScalar()) {
      if (auto v = from(node.Scalar())) return *v;
    }
    fail(node, key, std::string("expected one of ") + allowed + ", got '" + text_of(node) + "'");
  }

  static std::string fmt(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }

 private:
  std::string file_;
  const WireNameCheck* known_wire_;
};

std::optional<SensorFaultKind> sensor_kind_from(std::string_view s) {
  for (auto k : {SensorFaultKind::stuck, SensorFaultKind::noise, SensorFaultKind::bias,
                 SensorFaultKind::dead, SensorFaultKind::clear}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}
std::optional<JointFaultKind> joint_kind_from(std::string_view s) {
  for (auto k : {JointFaultKind::locked, JointFaultKind::limp, JointFaultKind::clear}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}
std::optional<WireFaultKind> wire_kind_from(std::string_view s) {
  for (auto k : {WireFaultKind::cut, WireFaultKind::stuck, WireFaultKind::noise,
                 WireFaultKind::delay, WireFaultKind::clear}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}
std::optional<JointId> joint_from_name(std::string_view s) {
  for (auto k : {JointId::lift, JointId::swing, JointId::extension, JointId::spine}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}
std::optional<TerrainType> terrain_from(std::string_view s) {
  for (auto k : {TerrainType::box, TerrainType::gap, TerrainType::cliff, TerrainType::slope,
                 TerrainType::rocks, TerrainType::hills}) {
    if (s == to_string(k)) return k;
  }
  return std::nullopt;
}
std::optional<PhysicsConfig::AbsentPolicy> absent_from(std::string_view s) {
  if (s == "hold") return PhysicsConfig::AbsentPolicy::hold;
  if (s == "limp") return PhysicsConfig::AbsentPolicy::limp;
  return std::nullopt;
}

constexpr double kMaxX = 100.0;
// The physics step when the default one does not divide the control tick.
constexpr double kFallbackStepMs = 1.0;

// A tick is a whole number of physics steps.
bool divides(double step_ms, double tick_ms) {
  const double ratio = tick_ms / step_ms;
  return std::abs(ratio - std::round(ratio)) <= 1e-9;
}

void parse_bus(const Reader& r, const YAML::Node& node, const std::string& p, BusConfig& bus) {
  r.expect_map(node, p);
  r.only_keys(
      node, p,
      {"bitrate_bps", "duty_cap", "duty_window_ms", "latency_ms", "jitter_ms", "loss", "burst",
       "corruption", "duplication", "partition", "queue_limit", "node_duty_share"});
  for (const BusKnob& k : kBusKnobs) {
    const std::string name(k.name);
    if (auto n = node[name]) bus.*k.config = r.knob(n, p + "." + name, k);
  }
  if (auto n = node["duty_window_ms"])
    bus.duty_window_ms = r.number(n, p + ".duty_window_ms", 0.1, 10000.0);
  if (auto n = node["node_duty_share"])
    bus.node_duty_share = r.number(n, p + ".node_duty_share", 0.0, 1.0);
  if (auto n = node["queue_limit"])
    bus.queue_limit = static_cast<int>(r.integer(n, p + ".queue_limit", 1, 100000));
  if (auto n = node["burst"]) {
    r.expect_map(n, p + ".burst");
    r.only_keys(n, p + ".burst", {"p_enter", "p_exit", "loss_in_bad"});
    if (auto m = n["p_enter"]) bus.burst.p_enter = r.number(m, p + ".burst.p_enter", 0.0, 1.0);
    if (auto m = n["p_exit"]) bus.burst.p_exit = r.positive(m, p + ".burst.p_exit", 1.0);
    if (auto m = n["loss_in_bad"])
      bus.burst.loss_in_bad = r.number(m, p + ".burst.loss_in_bad", 0.0, 1.0);
  }
  if (auto n = node["partition"]) {
    if (!n.IsSequence())
      r.fail(n, p + ".partition", "expected a list of process names, got " + Reader::text_of(n));
    bus.partition.clear();
    for (const auto& item : n) {
      const std::string name = r.string(item, p + ".partition");
      if (!is_controller_process(name)) {
        r.fail(item, p + ".partition",
               "expected body or leg_L1 .. leg_R3, got '" + detail::shown(name) + "'");
      }
      bus.partition.push_back(name);
    }
  }
}

Command parse_command(const Reader& r, const YAML::Node& node, const std::string& p,
                      double duration) {
  r.expect_map(node, p);
  r.only_keys(node, p, {"t", "gait", "turn", "direction"});
  Command c;
  c.line = node.Mark().line + 1;
  if (!node["t"]) r.fail(node, p + ".t", "missing: every command needs a time t (sim seconds)");
  c.t = r.number(node["t"], p + ".t", 0.0, duration);
  if (auto n = node["gait"])
    c.gait = r.choice(n, p + ".gait", &gait_from_string, "stand, slow_wave, ripple, tripod");
  if (auto n = node["turn"]) c.turn = r.number(n, p + ".turn", -1.0, 1.0);
  if (auto n = node["direction"])
    c.direction = r.choice(n, p + ".direction", &direction_from_string, "forward, backward");
  if (!c.gait && !c.turn && !c.direction)
    r.fail(node, p, "a command needs at least one of gait, turn, direction");
  return c;
}

TerrainFeature parse_terrain(const Reader& r, const YAML::Node& node, const std::string& p) {
  r.expect_map(node, p);
  if (!node["type"])
    r.fail(node, p + ".type", "missing: expected one of box, gap, cliff, slope, rocks, hills");
  TerrainFeature f;
  f.line = node.Mark().line + 1;
  f.type =
      r.choice(node["type"], p + ".type", &terrain_from, "box, gap, cliff, slope, rocks, hills");
  auto need = [&](const char* key) -> YAML::Node {
    YAML::Node n = node[key];
    if (!n)
      r.fail(node, p + "." + key,
             std::string("missing: a ") + std::string(to_string(f.type)) + " needs " + key);
    return n;
  };
  switch (f.type) {
    case TerrainType::box:
      r.only_keys(node, p, {"type", "x", "y", "length", "width", "height"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      if (auto n = node["y"]) f.y = r.number(n, p + ".y", -kMaxX, kMaxX);
      f.length = r.positive(need("length"), p + ".length", 50.0);
      f.width = r.positive(need("width"), p + ".width", 50.0);
      f.height = r.positive(need("height"), p + ".height", 2.0);
      break;
    case TerrainType::gap:
      r.only_keys(node, p, {"type", "x", "width", "depth"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      f.width = r.positive(need("width"), p + ".width", 5.0);
      f.depth = 0.2;
      if (auto n = node["depth"]) f.depth = r.positive(n, p + ".depth", 5.0);
      break;
    case TerrainType::cliff:
      r.only_keys(node, p, {"type", "x", "depth"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      f.depth = r.positive(need("depth"), p + ".depth", 5.0);
      break;
    case TerrainType::slope:
      r.only_keys(node, p, {"type", "x", "length", "angle_deg"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      f.length = r.positive(need("length"), p + ".length", 50.0);
      f.angle_deg = r.number(need("angle_deg"), p + ".angle_deg", -45.0, 45.0);
      if (f.angle_deg == 0.0)
        r.fail(node["angle_deg"], p + ".angle_deg", "expected a non-zero angle in [-45, 45]");
      break;
    case TerrainType::rocks:
      r.only_keys(node, p, {"type", "x", "y", "length", "width", "density", "max_height", "seed"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      if (auto n = node["y"]) f.y = r.number(n, p + ".y", -kMaxX, kMaxX);
      f.length = r.positive(need("length"), p + ".length", 50.0);
      f.width = r.positive(need("width"), p + ".width", 50.0);
      f.density = r.positive(need("density"), p + ".density", 1000.0);
      f.max_height = r.positive(need("max_height"), p + ".max_height", 0.5);
      if (auto n = node["seed"])
        f.seed = static_cast<std::uint32_t>(r.integer(n, p + ".seed", 0, 0xffffffffLL));
      break;
    case TerrainType::hills:
      r.only_keys(node, p,
                  {"type", "x", "y", "length", "width", "amplitude", "wavelength", "seed"});
      f.x = r.number(need("x"), p + ".x", -kMaxX, kMaxX);
      if (auto n = node["y"]) f.y = r.number(n, p + ".y", -kMaxX, kMaxX);
      f.length = r.positive(need("length"), p + ".length", 50.0);
      f.width = kHillsDefaultWidth;
      if (auto n = node["width"]) f.width = r.positive(n, p + ".width", 50.0);
      f.amplitude = r.positive(need("amplitude"), p + ".amplitude", 0.5);
      // Shorter waves than this are finer than the 2 cm foot can feel.
      f.wavelength = r.number(need("wavelength"), p + ".wavelength", 0.05, 50.0);
      if (auto n = node["seed"])
        f.seed = static_cast<std::uint32_t>(r.integer(n, p + ".seed", 0, 0xffffffffLL));
      break;
  }
  return f;
}

// The `leg` key of a sensor or joint fault (at `key`): L1 .. R3 or body, required.
std::string leg_target(const Reader& r, const YAML::Node& n, const std::string& key) {
  if (!n["leg"]) r.fail(n, key + ".leg", "missing: expected L1 .. R3 or body");
  std::string target = r.string(n["leg"], key + ".leg");
  if (!is_leg_or_body(target))
    r.fail(n["leg"], key + ".leg",
           "expected L1 .. R3 or body, got '" + detail::shown(target) + "'");
  return target;
}

Fault parse_fault(const Reader& r, const YAML::Node& node, const std::string& p, double duration) {
  r.expect_map(node, p);
  Fault f;
  f.line = node.Mark().line + 1;
  if (!node["t"]) r.fail(node, p + ".t", "missing: every fault needs a time t (sim seconds)");
  f.t = r.number(node["t"], p + ".t", 0.0, duration);
  static const std::map<std::string, FaultAction> kProcessActions = {
      {"kill", FaultAction::kill},           {"restart", FaultAction::restart},
      {"pause", FaultAction::pause},         {"resume", FaultAction::resume},
      {"partition", FaultAction::partition}, {"heal", FaultAction::heal}};
  int actions = 0;
  for (const auto& kv : node) {
    if (r.key_of(kv.first, p) != "t") ++actions;
  }
  if (actions != 1) {
    r.fail(node, p,
           "expected exactly one action besides t: kill, restart, pause, resume, partition, heal, "
           "sensor, joint, bus or wire");
  }
  for (const auto& kv : node) {
    const std::string& k = r.key_of(kv.first, p);
    if (k == "t") continue;
    const std::string key = p + "." + k;
    if (auto it = kProcessActions.find(k); it != kProcessActions.end()) {
      f.action = it->second;
      f.target = r.string(kv.second, key);
      const bool controller_only =
          f.action == FaultAction::partition || f.action == FaultAction::heal;
      if (controller_only ? !is_controller_process(f.target) : !is_process_name(f.target)) {
        r.fail(kv.second, key,
               std::string("expected a process name (") +
                   (controller_only ? "" : "physics, bus, ") + "body, leg_L1 .. leg_R3), got '" +
                   detail::shown(f.target) + "'");
      }
      if ((f.action == FaultAction::kill || f.action == FaultAction::restart) &&
          !is_controller_process(f.target)) {
        r.fail(
            kv.second, key,
            "only controller processes (body, leg_L1 .. leg_R3) can be killed or restarted; got '" +
                detail::shown(f.target) + "'");
      }
    } else if (k == "sensor") {
      f.action = FaultAction::sensor;
      const YAML::Node& n = kv.second;
      r.expect_map(n, key);
      r.only_keys(n, key, {"leg", "kind", "channel", "joint", "value"});
      f.target = leg_target(r, n, key);
      if (!n["kind"])
        r.fail(n, key + ".kind", "missing: expected stuck, noise, bias, dead or clear");
      f.sensor_kind =
          r.choice(n["kind"], key + ".kind", &sensor_kind_from, "stuck, noise, bias, dead, clear");
      if (auto m = n["channel"]) {
        f.channel = r.string(m, key + ".channel");
        if (std::string problem = sensor_channel_problem(f.target, detail::shown(f.channel));
            !problem.empty()) {
          r.fail(m, key + ".channel", problem);
        }
      }
      if (auto m = n["joint"]) {
        f.sensor_joint = r.choice(m, key + ".joint", &joint_from_name, "lift, swing, extension");
        if (std::string problem = sensor_joint_problem(f.channel, *f.sensor_joint);
            !problem.empty()) {
          r.fail(m, key + ".joint", problem);
        }
      }
      if (auto m = n["value"])
        f.value = r.number(m, key + ".value", -kMaxSensorFaultValue, kMaxSensorFaultValue);
    } else if (k == "joint") {
      f.action = FaultAction::joint;
      const YAML::Node& n = kv.second;
      r.expect_map(n, key);
      r.only_keys(n, key, {"leg", "joint", "kind"});
      f.target = leg_target(r, n, key);
      if (!n["joint"])
        r.fail(n, key + ".joint", "missing: expected lift, swing, extension or spine");
      f.joint =
          r.choice(n["joint"], key + ".joint", &joint_from_name, "lift, swing, extension, spine");
      if (std::string problem = joint_problem(f.target, f.joint); !problem.empty())
        r.fail(n["joint"], key + ".joint", problem);
      if (!n["kind"]) r.fail(n, key + ".kind", "missing: expected locked, limp or clear");
      f.joint_kind = r.choice(n["kind"], key + ".kind", &joint_kind_from, "locked, limp, clear");
    } else if (k == "bus") {
      f.action = FaultAction::bus;
      const YAML::Node& n = kv.second;
      r.expect_map(n, key);
      r.only_keys(n, key,
                  {"loss", "latency_ms", "jitter_ms", "corruption", "duplication", "bitrate_bps",
                   "duty_cap"});
      for (const BusKnob& knob : kBusKnobs) {
        const std::string name(knob.name);
        if (auto m = n[name]) f.*knob.fault = r.knob(m, key + "." + name, knob);
      }
      if (n.size() == 0) r.fail(n, key, "expected at least one bus knob");
    } else if (k == "wire") {
      f.action = FaultAction::wire;
      const YAML::Node& n = kv.second;
      r.expect_map(n, key);
      r.only_keys(n, key, {"name", "kind", "value"});
      if (!n["name"]) r.fail(n, key + ".name", "missing: expected <host>.<afsm>.<port>");
      f.target = r.string(n["name"], key + ".name");
      if (std::string problem = wire_name_problem(detail::shown(f.target)); !problem.empty())
        r.fail(n["name"], key + ".name", problem);
      if (!r.known_wire(f.target)) {
        r.fail(n["name"], key + ".name",
               "no wire '" + detail::shown(f.target) +
                   "' in the network (hannibal afsms --wires lists them)");
      }
      if (!n["kind"])
        r.fail(n, key + ".kind", "missing: expected cut, stuck, noise, delay or clear");
      f.wire_kind =
          r.choice(n["kind"], key + ".kind", &wire_kind_from, "cut, stuck, noise, delay, clear");
      const WireValueRange range = wire_value_range(f.wire_kind);
      if (auto m = n["value"]) {
        if (!range.takes_value) {
          r.fail(m, key + ".value",
                 "a '" + std::string(to_string(f.wire_kind)) + "' wire fault takes no value");
        }
        f.value = static_cast<double>(r.integer(m, key + ".value", range.lo, range.hi));
      } else if (range.takes_value) {
        r.fail(n, key + ".value",
               "missing: a '" + std::string(to_string(f.wire_kind)) +
                   "' wire fault needs an integer value in [" + std::to_string(range.lo) + ", " +
                   std::to_string(range.hi) + "]");
      }
    } else {
      r.fail(kv.first, key,
             "unknown key; expected one of: t, kill, restart, pause, resume, partition, heal, "
             "sensor, joint, bus, wire");
    }
  }
  return f;
}

void parse_expect(const Reader& r, const YAML::Node& node, const std::string& p, Expect& e) {
  r.expect_map(node, p);
  r.only_keys(
      node, p,
      {"min_distance_m", "max_distance_m", "no_fall", "max_abs_roll_deg", "max_abs_pitch_deg",
       "min_heading_change_deg", "max_bus_utilization", "duty_factor_tolerance"});
  if (auto n = node["min_distance_m"])
    e.min_distance_m = r.number(n, p + ".min_distance_m", -1000.0, 1000.0);
  if (auto n = node["max_distance_m"])
    e.max_distance_m = r.number(n, p + ".max_distance_m", -1000.0, 1000.0);
  if (auto n = node["no_fall"]) e.no_fall = r.boolean(n, p + ".no_fall");
  if (auto n = node["max_abs_roll_deg"])
    e.max_abs_roll_deg = r.number(n, p + ".max_abs_roll_deg", 0.0, 180.0);
  if (auto n = node["max_abs_pitch_deg"])
    e.max_abs_pitch_deg = r.number(n, p + ".max_abs_pitch_deg", 0.0, 180.0);
  if (auto n = node["min_heading_change_deg"]) {
    e.min_heading_change_deg = r.number(n, p + ".min_heading_change_deg", -3600.0, 3600.0);
  }
  if (auto n = node["max_bus_utilization"])
    e.max_bus_utilization = r.number(n, p + ".max_bus_utilization", 0.0, 1.0);
  if (auto n = node["duty_factor_tolerance"]) {
    e.duty_factor_tolerance = r.positive(n, p + ".duty_factor_tolerance", 1.0);
  }
}

std::string stem_of(const std::string& file) {
  const std::filesystem::path path(file);
  std::string s = path.stem().string();
  return s.empty() ? "scenario" : s;
}

// Where an empty document is: its node's mark, or the start of the text if there is no node.
YAML::Mark start_of(const YAML::Node& node) {
  YAML::Mark mark = node.Mark();
  if (mark.line < 0 || mark.column < 0) mark.line = mark.column = 0;
  return mark;
}

// Any exception but ScenarioError escaping a parse is a bug; it still becomes a
// ScenarioError so that bad input never aborts a command (position unknown: 0:0).
template <typename F>
auto guarded(const std::string& file_name, F&& parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const ScenarioError&) {
    throw;
  } catch (const YAML::Exception& e) {
    detail::fail_at(file_name, e.mark, "", std::string("cannot read the YAML: ") + e.what());
  } catch (const std::exception& e) {
    throw ScenarioError(file_name, 0, 0, "", std::string("cannot read the input: ") + e.what());
  }
}

Scenario parse_scenario_tree(std::string_view yaml_text, const std::string& file_name,
                             const WireNameCheck& known_wire) {
  const Reader r(file_name, &known_wire);
  const YAML::Node root = detail::load_untrusted(yaml_text, file_name);
  Scenario s;
  s.source_file = file_name;
  s.name = stem_of(file_name);
  if (!root || root.IsNull()) {
    detail::fail_at(
        file_name, start_of(root), "",
        "empty document: expected a mapping of scenario keys (write {} for all the defaults)");
  }
  r.expect_map(root, "");
  r.only_keys(root, "",
              {"name", "duration_s", "seed", "mode", "gait", "direction", "turn", "hosting",
               "satellite_period_ms", "commands", "terrain", "bus", "physics", "controller",
               "lockstep", "faults", "expect"});
  if (auto n = root["name"]) {
    s.name = r.string(n, "name");
    const bool ok = std::all_of(s.name.begin(), s.name.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
    });
    if (!ok)
      r.fail(n, "name",
             "expected letters, digits, '_', '-' or '.', got '" + detail::shown(s.name) + "'");
  }
  if (auto n = root["duration_s"]) s.duration_s = r.positive(n, "duration_s", kMaxDurationS);
  if (auto n = root["seed"])
    s.seed =
        static_cast<std::uint64_t>(r.integer(n, "seed", 0, std::numeric_limits<long long>::max()));
  if (auto n = root["mode"]) s.mode = r.choice(n, "mode", &mode_from_string, "lockstep, realtime");
  if (auto n = root["gait"])
    s.gait = r.choice(n, "gait", &gait_from_string, "stand, slow_wave, ripple, tripod");
  if (auto n = root["direction"])
    s.direction = r.choice(n, "direction", &direction_from_string, "forward, backward");
  if (auto n = root["turn"]) s.turn = r.number(n, "turn", -1.0, 1.0);
  if (auto n = root["hosting"])
    s.hosting = r.choice(n, "hosting", &hosting_from_string, "distributed, centralised");
  if (auto n = root["satellite_period_ms"])
    s.satellite_period_ms = r.number(n, "satellite_period_ms", 1.0, 10000.0);
  if (auto n = root["bus"]) parse_bus(r, n, "bus", s.bus);
  if (auto n = root["physics"]) {
    r.expect_map(n, "physics");
    r.only_keys(n, "physics",
                {"step_ms", "solver_iterations", "friction", "sensor_noise", "absent_policy"});
    if (auto m = n["step_ms"]) s.physics.step_ms = r.number(m, "physics.step_ms", 0.1, 10.0);
    if (auto m = n["solver_iterations"]) {
      s.physics.solver_iterations =
          static_cast<int>(r.integer(m, "physics.solver_iterations", 1, 200));
    }
    if (auto m = n["friction"]) s.physics.friction = r.number(m, "physics.friction", 0.0, 10.0);
    if (auto m = n["sensor_noise"]) s.physics.sensor_noise = r.boolean(m, "physics.sensor_noise");
    if (auto m = n["absent_policy"])
      s.physics.absent_policy = r.choice(m, "physics.absent_policy", &absent_from, "hold, limp");
  }
  if (auto n = root["controller"]) {
    r.expect_map(n, "controller");
    r.only_keys(n, "controller", {"tick_ms", "stage_s", "stride_m"});
    if (auto m = n["tick_ms"]) s.controller.tick_ms = r.number(m, "controller.tick_ms", 1.0, 100.0);
    if (auto m = n["stage_s"]) s.controller.stage_s = r.number(m, "controller.stage_s", 0.05, 10.0);
    if (auto m = n["stride_m"]) s.controller.stride_m = r.positive(m, "controller.stride_m", 0.3);
  }
  if (auto n = root["lockstep"]) {
    r.expect_map(n, "lockstep");
    r.only_keys(n, "lockstep",
                {"deadline_ms", "realtime_factor", "actuation_delay_ticks", "realtime_priority"});
    if (auto m = n["deadline_ms"])
      s.lockstep.deadline_ms = r.number(m, "lockstep.deadline_ms", 1.0, 60000.0);
    if (auto m = n["realtime_factor"])
      s.lockstep.realtime_factor = r.positive(m, "lockstep.realtime_factor", 100.0);
    if (auto m = n["actuation_delay_ticks"]) {
      s.lockstep.actuation_delay_ticks =
          static_cast<int>(r.integer(m, "lockstep.actuation_delay_ticks", 0, 1));
    }
    if (auto m = n["realtime_priority"]) {
      s.lockstep.realtime_priority =
          static_cast<int>(r.integer(m, "lockstep.realtime_priority", 0, kMaxRealtimePriority));
    }
  }
  // Consistency between sections: the tick must be a whole number of physics steps and a
  // stage a whole number of ticks, so that every process counts time the same way.
  {
    // A tick the default step does not divide (an odd tick_ms) falls back to 1 ms steps,
    // so such scenarios stay valid without a physics section.
    const bool step_given = root["physics"] && root["physics"]["step_ms"];
    if (!step_given && !divides(s.physics.step_ms, s.controller.tick_ms))
      s.physics.step_ms = kFallbackStepMs;
    if (!divides(s.physics.step_ms, s.controller.tick_ms)) {
      const YAML::Node at = step_given ? root["physics"]["step_ms"] : root;
      r.fail(at, "physics.step_ms",
             "expected a divisor of controller.tick_ms (" + Reader::fmt(s.controller.tick_ms) +
                 " ms), got " + Reader::fmt(s.physics.step_ms));
    }
    // Likewise the satellite period: without the key, the default rounded to whole ticks.
    if (!root["satellite_period_ms"]) {
      s.satellite_period_ms =
          std::max(1.0, std::round(s.satellite_period_ms / s.controller.tick_ms)) *
          s.controller.tick_ms;
    }
    const double period_ticks = s.satellite_period_ms / s.controller.tick_ms;
    if (std::abs(period_ticks - std::round(period_ticks)) > 1e-6 || period_ticks < 0.5) {
      const YAML::Node at = root["satellite_period_ms"] ? root["satellite_period_ms"] : root;
      r.fail(at, "satellite_period_ms",
             "expected a whole number of control ticks (" + Reader::fmt(s.controller.tick_ms) +
                 " ms), got " + Reader::fmt(s.satellite_period_ms));
    }
    const double stage_ticks = s.controller.stage_s * 1000.0 / s.controller.tick_ms;
    if (std::abs(stage_ticks - std::round(stage_ticks)) > 1e-6) {
      const YAML::Node at = root["controller"] ? root["controller"] : root;
      r.fail(at, "controller.stage_s",
             "expected a whole number of control ticks (" + Reader::fmt(s.controller.tick_ms) +
                 " ms), got " + Reader::fmt(s.controller.stage_s) + " s");
    }
  }
  if (auto n = root["commands"]) {
    if (!n.IsSequence())
      r.fail(n, "commands",
             "expected a list of {t, gait|turn|direction}, got " + Reader::text_of(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      s.commands.push_back(
          parse_command(r, n[i], "commands[" + std::to_string(i) + "]", s.duration_s));
    }
    std::stable_sort(s.commands.begin(), s.commands.end(),
                     [](const Command& a, const Command& b) { return a.t < b.t; });
  }
  if (auto n = root["terrain"]) {
    if (!n.IsSequence() && !n.IsNull())
      r.fail(n, "terrain", "expected a list of features, got " + Reader::text_of(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      s.terrain.push_back(parse_terrain(r, n[i], "terrain[" + std::to_string(i) + "]"));
    }
  }
  if (auto n = root["faults"]) {
    if (!n.IsSequence() && !n.IsNull())
      r.fail(n, "faults", "expected a list of faults, got " + Reader::text_of(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      s.faults.push_back(parse_fault(r, n[i], "faults[" + std::to_string(i) + "]", s.duration_s));
    }
    std::stable_sort(s.faults.begin(), s.faults.end(),
                     [](const Fault& a, const Fault& b) { return a.t < b.t; });
  }
  if (auto n = root["expect"]) parse_expect(r, n, "expect", s.expect);
  return s;
}

}  // namespace

Scenario parse_scenario(std::string_view yaml_text, const std::string& file_name,
                        const WireNameCheck& known_wire) {
  return guarded(file_name, [&] { return parse_scenario_tree(yaml_text, file_name, known_wire); });
}

Fault parse_fault_text(std::string_view yaml_text, const std::string& source_name,
                       const WireNameCheck& known_wire) {
  return guarded(source_name, [&] {
    const Reader r(source_name, &known_wire);
    const YAML::Node root = detail::load_untrusted(yaml_text, source_name);
    if (!root || root.IsNull()) {
      detail::fail_at(source_name, start_of(root), "",
                      "empty fault: expected a mapping such as {t: 5, bus: {loss: 0.2}}");
    }
    return parse_fault(r, root, "fault", kMaxDurationS);
  });
}

Scenario load_scenario(const std::filesystem::path& path, const WireNameCheck& known_wire) {
  const std::string file = path.string();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ScenarioError(file, 0, 0, "", "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(file, 0, 0, "", "cannot read the file");
  // Read one byte past the limit, never more: the path may be a pipe or /dev/zero. In
  // chunks, so that a small file does not cost a zeroed megabyte (every process loads it).
  std::string text;
  std::array<char, std::size_t{16} * 1024> chunk{};
  while (text.size() <= detail::kMaxInputBytes && in) {
    const std::size_t want = std::min(chunk.size(), detail::kMaxInputBytes + 1 - text.size());
    in.read(chunk.data(), static_cast<std::streamsize>(want));
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw ScenarioError(file, 0, 0, "", "cannot read the file");
  return parse_scenario(text, file, known_wire);
}

}  // namespace hannibal::scenario
