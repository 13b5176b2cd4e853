#include "hannibal/cluster/control.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "hannibal/scenario/validate.hpp"

namespace hannibal::cluster {

DriveRequestError::DriveRequestError(std::string key, std::string value, const std::string& problem)
    : std::invalid_argument(problem), key_(std::move(key)), value_(std::move(value)) {}

namespace {
constexpr std::size_t kMaxDriveRequest = 4096;

std::string quoted(std::string_view v) {
  std::string out = "'";
  for (const char ch : v.substr(0, 64)) out += (ch >= 0x20 && ch < 0x7f) ? ch : '?';
  if (v.size() > 64) out += "...";
  return out + "'";
}

[[noreturn]] void refuse(std::string_view key, std::string_view value, const std::string& what) {
  throw DriveRequestError(
      std::string(key), std::string(value),
      "key '" + std::string(key) + "': expected " + what + ", got " + quoted(value));
}

// Whitespace-separated items: newlines between the viewer's lines, spaces on a command line.
std::vector<std::string_view> drive_items(std::string_view text) {
  std::vector<std::string_view> items;
  std::size_t i = 0;
  auto space = [](char ch) { return ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r'; };
  while (i < text.size()) {
    while (i < text.size() && space(text[i])) ++i;
    const std::size_t from = i;
    while (i < text.size() && !space(text[i])) ++i;
    if (i > from) items.push_back(text.substr(from, i - from));
  }
  return items;
}
}  // namespace

scenario::Command parse_drive_request(std::string_view text) {
  if (text.size() > kMaxDriveRequest)
    throw DriveRequestError("", "",
                            "a request of " + std::to_string(text.size()) +
                                " bytes: expected at most " + std::to_string(kMaxDriveRequest));
  const std::vector<std::string_view> items = drive_items(text);
  if (items.empty())
    throw DriveRequestError("", "",
                            "an empty request: expected key=value items, keys gait, turn, "
                            "direction (e.g. gait=ripple turn=0.5)");
  scenario::Command c;
  for (const std::string_view item : items) {
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos)
      throw DriveRequestError(std::string(item), "",
                              quoted(item) + " is not key=value (keys gait, turn, direction)");
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "gait") {
      if (c.gait) refuse(key, value, "one gait (the key is given twice)");
      c.gait = scenario::gait_from_string(value);
      if (!c.gait) refuse(key, value, "stand, slow_wave, ripple or tripod");
    } else if (key == "direction") {
      if (c.direction) refuse(key, value, "one direction (the key is given twice)");
      c.direction = scenario::direction_from_string(value);
      if (!c.direction) refuse(key, value, "forward or backward");
    } else if (key == "turn") {
      if (c.turn) refuse(key, value, "one turn (the key is given twice)");
      double turn = 0.0;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), turn);
      if (value.empty() || ec != std::errc{} || end != value.data() + value.size() ||
          !std::isfinite(turn) || std::abs(turn) > 1.0)
        refuse(key, value, "a number in [-1, 1] (positive turns left)");
      c.turn = scenario::round_to_yaml_precision(turn);
    } else {
      throw DriveRequestError(std::string(key), std::string(value),
                              "unknown key " + quoted(key) + ": expected gait, turn or direction");
    }
  }
  return c;
}

std::vector<hannibal_msg_RunControl> to_control(const scenario::Command& drive,
                                                std::string_view source) {
  if (!is_drive_source(source))
    throw std::invalid_argument("drive sender name " + quoted(source) +
                                ": expected 1 to 31 of a-z, 0-9, '_', '-'");
  std::vector<hannibal_msg_RunControl> out;
  auto sample = [&](hannibal_msg_ControlKind kind) -> hannibal_msg_RunControl& {
    hannibal_msg_RunControl c{};
    c.kind = kind;
    c.t = 0.0;  // at the body's next tick
    c.target = model::kBodyNode;
    std::memcpy(c.text, source.data(), source.size());
    c.text[source.size()] = '\0';
    return out.emplace_back(c);
  };
  if (drive.gait) sample(hannibal_msg_CONTROL_GAIT).ivalue = static_cast<std::int32_t>(*drive.gait);
  if (drive.turn) sample(hannibal_msg_CONTROL_TURN).fvalue = *drive.turn;
  if (drive.direction)
    sample(hannibal_msg_CONTROL_DIRECTION).ivalue = static_cast<std::int32_t>(*drive.direction);
  return out;
}

std::optional<model::NodeId> node_of_target(std::string_view target) noexcept {
  const auto n = model::node_from_name(target);
  return n && model::is_node(*n) ? n : std::nullopt;
}

namespace {
hannibal_msg_RunControl base(const scenario::Fault& f, hannibal_msg_ControlKind kind) {
  hannibal_msg_RunControl c{};
  c.kind = kind;
  c.t = f.t;
  c.target = node_of_target(f.target).value_or(model::kBroadcastNode);
  return c;
}
void set_text(hannibal_msg_RunControl& c, std::string_view text) {
  const std::size_t n = std::min(text.size(), sizeof c.text - 1);
  std::memcpy(c.text, text.data(), n);
  c.text[n] = '\0';
}
bool valid_time(double t) noexcept {
  return std::isfinite(t) && t >= 0.0;
}
// The fault if it is one the scenario parser would have produced (scenario/validate.hpp).
std::optional<scenario::Fault> checked(scenario::Fault f) {
  return scenario::check_fault(f).empty() ? std::optional<scenario::Fault>(std::move(f))
                                          : std::nullopt;
}
}  // namespace

std::vector<hannibal_msg_RunControl> to_control(const scenario::Fault& f) {
  using A = scenario::FaultAction;
  std::vector<hannibal_msg_RunControl> out;
  switch (f.action) {
    case A::sensor: {
      auto c = base(f, hannibal_msg_CONTROL_SENSOR_FAULT);
      c.ivalue = static_cast<std::int32_t>(f.sensor_kind);
      // The joint of a one-pot fault, plus 1; 0: every reading of the channel.
      c.ivalue2 = f.sensor_joint ? static_cast<std::int32_t>(*f.sensor_joint) + 1 : 0;
      c.fvalue = f.value;
      set_text(c, f.channel);
      out.push_back(c);
      break;
    }
    case A::joint: {
      auto c = base(f, hannibal_msg_CONTROL_JOINT_FAULT);
      c.ivalue = static_cast<std::int32_t>(f.joint_kind);
      c.ivalue2 = static_cast<std::int32_t>(f.joint);
      out.push_back(c);
      break;
    }
    case A::bus: {
      for (const scenario::BusKnob& k : scenario::kBusKnobs) {
        if (!(f.*k.fault)) continue;
        auto c = base(f, hannibal_msg_CONTROL_BUS_FAULT);
        set_text(c, k.name);
        c.fvalue = *(f.*k.fault);
        out.push_back(c);
      }
      break;
    }
    case A::partition:
    case A::heal: {
      auto c = base(f, hannibal_msg_CONTROL_PARTITION);
      c.ivalue = f.action == A::partition ? 1 : 0;
      out.push_back(c);
      break;
    }
    case A::wire: {
      hannibal_msg_RunControl c{};
      c.kind = hannibal_msg_CONTROL_WIRE_FAULT;
      c.t = f.t;
      c.target = node_of_target(scenario::wire_host(f.target)).value_or(model::kBroadcastNode);
      c.ivalue = static_cast<std::int32_t>(f.wire_kind);
      c.fvalue = f.value;
      if (f.target.size() >= sizeof c.text)
        throw std::invalid_argument("wire name '" + f.target +
                                    "' is too long for a control sample");
      set_text(c, f.target);
      out.push_back(c);
      break;
    }
    default:
      throw std::invalid_argument(std::string("a '") + std::string(scenario::to_string(f.action)) +
                                  "' fault is the launcher's (use the scenario's faults list)");
  }
  return out;
}

namespace {
// The sample's kind as its integer: a hostile writer can send any value, and loading an
// enum outside its range is undefined behaviour in C++.
std::int32_t kind_of(const hannibal_msg_RunControl& c) noexcept {
  std::int32_t kind = 0;
  static_assert(sizeof kind == sizeof c.kind);
  std::memcpy(&kind, &c.kind, sizeof kind);
  return kind;
}
}  // namespace

std::optional<scenario::Fault> physics_fault(const hannibal_msg_RunControl& c) {
  if (kind_of(c) != hannibal_msg_CONTROL_SENSOR_FAULT &&
      kind_of(c) != hannibal_msg_CONTROL_JOINT_FAULT)
    return std::nullopt;
  if (!model::is_node(c.target) || !valid_time(c.t)) return std::nullopt;
  scenario::Fault f;
  f.t = c.t;
  f.target = std::string(model::node_name(c.target));
  if (kind_of(c) == hannibal_msg_CONTROL_SENSOR_FAULT) {
    const auto kind = scenario::sensor_fault_kind_from(c.ivalue);
    const std::size_t len = strnlen(c.text, sizeof c.text);
    if (!kind || len == sizeof c.text) return std::nullopt;
    f.action = scenario::FaultAction::sensor;
    f.sensor_kind = *kind;
    f.channel = std::string(c.text, len);
    f.value = c.fvalue;
    if (c.ivalue2 != 0) {
      // Any int32 may come off the wire: a negative one must not be decremented past its
      // range (the samples fuzzer's INT32_MIN).
      const auto joint = c.ivalue2 > 0 ? scenario::joint_from(c.ivalue2 - 1) : std::nullopt;
      if (!joint) return std::nullopt;
      f.sensor_joint = *joint;
    }
  } else {
    const auto kind = scenario::joint_fault_kind_from(c.ivalue);
    const auto joint = scenario::joint_from(c.ivalue2);
    if (!kind || !joint) return std::nullopt;
    f.action = scenario::FaultAction::joint;
    f.joint_kind = *kind;
    f.joint = *joint;
  }
  return checked(std::move(f));
}

std::optional<scenario::Fault> wire_fault(const hannibal_msg_RunControl& c) {
  if (kind_of(c) != hannibal_msg_CONTROL_WIRE_FAULT || !valid_time(c.t)) return std::nullopt;
  const auto kind = scenario::wire_fault_kind_from(c.ivalue);
  const std::size_t len = strnlen(c.text, sizeof c.text);
  if (!kind || len == sizeof c.text) return std::nullopt;
  scenario::Fault f;
  f.t = c.t;
  f.action = scenario::FaultAction::wire;
  f.target = std::string(c.text, len);
  f.wire_kind = *kind;
  f.value = c.fvalue;
  // the node it is addressed to is the wire's host
  if (node_of_target(scenario::wire_host(f.target)) != std::optional<model::NodeId>(c.target))
    return std::nullopt;
  return checked(std::move(f));
}

std::filesystem::path controller_stats_path(const std::filesystem::path& run_dir,
                                            std::string_view process) {
  return run_dir / (std::string(process) + "_stats.json");
}

void write_controller_stats(const std::filesystem::path& run_dir, std::string_view process,
                            std::span<const scenario::RecordedFault> applied) {
  std::vector<lockstep::InjectedFault> injected;
  for (const scenario::RecordedFault& r : applied)
    injected.push_back({.fault = r.fault, .tick = r.tick, .applied = true});
  const std::filesystem::path path = controller_stats_path(run_dir, process);
  std::ofstream out(path);
  out << nlohmann::json{{"injected_faults", lockstep::injected_faults_json(injected)}}.dump(2)
      << "\n";
  out.flush();
  if (!out) spdlog::warn("{}: not written", path.string());
}

std::optional<scenario::Fault> bus_fault(const hannibal_msg_RunControl& c) {
  if (!valid_time(c.t)) return std::nullopt;
  scenario::Fault f;
  f.t = c.t;
  if (kind_of(c) == hannibal_msg_CONTROL_PARTITION) {
    if (!model::is_node(c.target) || (c.ivalue != 0 && c.ivalue != 1)) return std::nullopt;
    f.action = c.ivalue != 0 ? scenario::FaultAction::partition : scenario::FaultAction::heal;
    f.target = model::process_name(c.target);
    return checked(std::move(f));
  }
  if (kind_of(c) != hannibal_msg_CONTROL_BUS_FAULT || !std::isfinite(c.fvalue)) return std::nullopt;
  f.action = scenario::FaultAction::bus;
  const std::string_view knob(c.text, strnlen(c.text, sizeof c.text));
  for (const scenario::BusKnob& k : scenario::kBusKnobs) {
    if (knob == k.name) {
      f.*k.fault = c.fvalue;
      return checked(std::move(f));
    }
  }
  return std::nullopt;
}

hannibal_msg_RunControl node_exited_control(model::NodeId node, std::string_view detail,
                                            double wall_time) {
  hannibal_msg_RunControl c{};
  c.kind = hannibal_msg_CONTROL_NODE_EXITED;
  c.target = node;
  c.fvalue = wall_time;
  set_text(c, detail);
  return c;
}

std::optional<lockstep::NodeExit> node_exit(const hannibal_msg_RunControl& c) {
  if (kind_of(c) != hannibal_msg_CONTROL_NODE_EXITED || !model::is_node(c.target) ||
      !std::isfinite(c.fvalue))
    return std::nullopt;
  const std::size_t len = strnlen(c.text, sizeof c.text);
  if (len == sizeof c.text) return std::nullopt;
  return lockstep::NodeExit{
      .node = c.target, .detail = std::string(c.text, len), .wall_time = c.fvalue};
}

}  // namespace hannibal::cluster
