#include "hannibal/scenario/validate.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace hannibal::scenario {

namespace {
std::string number_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
// "all, joint_angle, ..., inclinometer or spine": every SensorChannel name, `all` first.
std::string channel_names() {
  std::string out(to_string(SensorChannel::all));
  for (std::size_t i = 0; i + 1 < kSensorChannels.size(); ++i) {
    out += (i + 2 < kSensorChannels.size() ? ", " : " or ") +
           std::string(to_string(kSensorChannels[i]));
  }
  return out;
}
}  // namespace

bool is_controller_process(std::string_view s) noexcept {
  return is_process_name(s) && s != "physics" && s != "bus";
}

bool is_leg_or_body(std::string_view s) noexcept {
  return s == "body" || std::find(kLegNames.begin(), kLegNames.end(), s) != kLegNames.end();
}

bool in_range(const BusKnob& knob, double value) noexcept {
  return std::isfinite(value) && (knob.lo_open ? value > knob.lo : value >= knob.lo) &&
         value <= knob.hi;
}

std::string range_text(const BusKnob& knob) {
  return (knob.lo_open ? "(" : "[") + number_text(knob.lo) + ", " + number_text(knob.hi) + "]";
}

const BusKnob* bus_knob(std::string_view name) noexcept {
  for (const BusKnob& k : kBusKnobs) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

bool is_sensor_channel(std::string_view channel) noexcept {
  return sensor_channel_from_string(channel).has_value();
}

std::string sensor_channel_problem(std::string_view target, std::string_view channel) {
  const auto c = sensor_channel_from_string(channel);
  if (!c) return "expected " + channel_names() + ", got '" + std::string(channel) + "'";
  if (sensor_channel_on(*c, target == "body")) return {};
  return target == "body" ? "the body has the channels all, inclinometer and spine; got '" +
                                std::string(channel) + "'"
                          : "legs have no '" + std::string(channel) +
                                "' channel (inclinometer and spine are the body's)";
}

std::string joint_problem(std::string_view target, JointId joint) {
  if ((joint == JointId::spine) == (target == "body")) return {};
  return "the spine joint belongs to body; legs have lift, swing, extension";
}

std::string sensor_joint_problem(std::string_view channel, JointId joint) {
  if (channel != "joint_angle" && channel != "joint_velocity") {
    return "only the joint_angle and joint_velocity channels have a reading per joint; got "
           "channel '" +
           std::string(channel) + "'";
  }
  if (joint == JointId::spine) return "expected lift, swing or extension (a leg's joints)";
  return {};
}

std::optional<SensorFaultKind> sensor_fault_kind_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(SensorFaultKind::clear)) return std::nullopt;
  return static_cast<SensorFaultKind>(value);
}
std::optional<JointFaultKind> joint_fault_kind_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(JointFaultKind::clear)) return std::nullopt;
  return static_cast<JointFaultKind>(value);
}
std::optional<Gait> gait_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(Gait::tripod)) return std::nullopt;
  return static_cast<Gait>(value);
}
std::optional<Direction> direction_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(Direction::backward)) return std::nullopt;
  return static_cast<Direction>(value);
}
double round_to_yaml_precision(double value) noexcept {
  if (!std::isfinite(value)) return value;
  std::array<char, 64> text{};
  std::snprintf(text.data(), text.size(), "%.*g", kYamlDoublePrecision, value);
  return std::strtod(text.data(), nullptr);
}
std::optional<JointId> joint_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(JointId::spine)) return std::nullopt;
  return static_cast<JointId>(value);
}

std::optional<WireFaultKind> wire_fault_kind_from(int value) noexcept {
  if (value < 0 || value > static_cast<int>(WireFaultKind::clear)) return std::nullopt;
  return static_cast<WireFaultKind>(value);
}

std::string wire_name_problem(std::string_view name) {
  const auto part_ok = [](std::string_view p) {
    return !p.empty() && std::all_of(p.begin(), p.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
    });
  };
  const std::size_t a = name.find('.');
  const std::size_t b = a == std::string_view::npos ? a : name.find('.', a + 1);
  const bool shaped = b != std::string_view::npos &&
                      name.find('.', b + 1) == std::string_view::npos &&
                      part_ok(name.substr(a + 1, b - a - 1)) && part_ok(name.substr(b + 1));
  if (!shaped) {
    return "expected a wire name <host>.<afsm>.<port> (hannibal afsms --wires lists them), got '" +
           std::string(name) + "'";
  }
  if (!is_leg_or_body(name.substr(0, a)))
    return "the host of a wire is body or L1 .. R3, got '" + std::string(name.substr(0, a)) + "'";
  return {};
}

std::string_view wire_host(std::string_view name) noexcept {
  return name.substr(0, name.find('.'));
}

WireValueRange wire_value_range(WireFaultKind kind) noexcept {
  switch (kind) {
    case WireFaultKind::stuck: return {-32768, 32767, true};
    case WireFaultKind::noise: return {1, 32767, true};
    case WireFaultKind::delay: return {1, kMaxWireDelayTicks, true};
    case WireFaultKind::cut:
    case WireFaultKind::clear: break;
  }
  return {};
}

std::string wire_value_problem(WireFaultKind kind, double value) {
  const WireValueRange r = wire_value_range(kind);
  if (!r.takes_value) {
    return value == 0.0 ? "" : "a '" + std::string(to_string(kind)) + "' wire fault takes no value";
  }
  if (!std::isfinite(value) || value != std::floor(value) || value < static_cast<double>(r.lo) ||
      value > static_cast<double>(r.hi)) {
    return "expected an integer in [" + std::to_string(r.lo) + ", " + std::to_string(r.hi) +
           "] for a '" + std::string(to_string(kind)) + "' wire fault, got " + number_text(value);
  }
  return {};
}

std::string check_fault(const Fault& f, double max_t) {
  if (!(std::isfinite(f.t) && f.t >= 0.0 && f.t <= max_t)) {
    return "t: expected a number in [0, " + number_text(max_t) + "], got " + number_text(f.t);
  }
  const auto target_problem = [&](const char* expected) {
    return "target: expected " + std::string(expected) + ", got '" + f.target + "'";
  };
  switch (f.action) {
    case FaultAction::kill:
    case FaultAction::restart:
    case FaultAction::partition:
    case FaultAction::heal:
      return is_controller_process(f.target) ? "" : target_problem("body or leg_L1 .. leg_R3");
    case FaultAction::pause:
    case FaultAction::resume:
      return is_process_name(f.target) ? "" : target_problem("a process name");
    case FaultAction::sensor: {
      if (!is_leg_or_body(f.target)) return target_problem("L1 .. R3 or body");
      if (!sensor_fault_kind_from(static_cast<int>(f.sensor_kind))) {
        return "kind: no sensor fault kind " + std::to_string(static_cast<int>(f.sensor_kind));
      }
      if (std::string p = sensor_channel_problem(f.target, f.channel); !p.empty())
        return "channel: " + p;
      if (f.sensor_joint) {
        if (std::string p = sensor_joint_problem(f.channel, *f.sensor_joint); !p.empty())
          return "joint: " + p;
      }
      if (!(std::isfinite(f.value) && std::abs(f.value) <= kMaxSensorFaultValue)) {
        return "value: expected a number in [-1e+06, 1e+06], got " + number_text(f.value);
      }
      return {};
    }
    case FaultAction::joint:
      if (!is_leg_or_body(f.target)) return target_problem("L1 .. R3 or body");
      if (!joint_fault_kind_from(static_cast<int>(f.joint_kind))) {
        return "kind: no joint fault kind " + std::to_string(static_cast<int>(f.joint_kind));
      }
      if (!joint_from(static_cast<int>(f.joint)))
        return "joint: no joint " + std::to_string(static_cast<int>(f.joint));
      if (std::string p = joint_problem(f.target, f.joint); !p.empty()) return "joint: " + p;
      return {};
    case FaultAction::bus: {
      bool any = false;
      for (const BusKnob& k : kBusKnobs) {
        const std::optional<double>& v = f.*k.fault;
        if (!v) continue;
        any = true;
        if (!in_range(k, *v)) {
          return std::string(k.name) + ": expected a number in " + range_text(k) + ", got " +
                 number_text(*v);
        }
      }
      return any ? "" : "expected at least one bus knob";
    }
    case FaultAction::wire: {
      if (std::string p = wire_name_problem(f.target); !p.empty()) return "name: " + p;
      if (!wire_fault_kind_from(static_cast<int>(f.wire_kind)))
        return "kind: no wire fault kind " + std::to_string(static_cast<int>(f.wire_kind));
      if (std::string p = wire_value_problem(f.wire_kind, f.value); !p.empty())
        return "value: " + p;
      return {};
    }
  }
  return "action: no fault action " + std::to_string(static_cast<int>(f.action));
}

}  // namespace hannibal::scenario
