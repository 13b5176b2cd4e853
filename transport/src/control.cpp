#include "hannibal/transport/control.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

namespace hannibal::transport {

std::optional<std::uint8_t> node_of_target(std::string_view target) noexcept {
  if (target.rfind("leg_", 0) == 0) target.remove_prefix(4);
  if (target == "body") return 0;
  for (std::size_t i = 0; i < scenario::kLegNames.size(); ++i) {
    if (target == scenario::kLegNames[i]) return static_cast<std::uint8_t>(i + 1);
  }
  return std::nullopt;
}

namespace {
hannibal_msg_RunControl base(const scenario::Fault& f, hannibal_msg_ControlKind kind) {
  hannibal_msg_RunControl c{};
  c.kind = kind;
  c.t = f.t;
  c.target = node_of_target(f.target).value_or(255);
  return c;
}
void set_text(hannibal_msg_RunControl& c, std::string_view text) {
  const std::size_t n = std::min(text.size(), sizeof c.text - 1);
  std::memcpy(c.text, text.data(), n);
  c.text[n] = '\0';
}
}  // namespace

std::vector<hannibal_msg_RunControl> to_control(const scenario::Fault& f) {
  using A = scenario::FaultAction;
  std::vector<hannibal_msg_RunControl> out;
  switch (f.action) {
    case A::sensor: {
      auto c = base(f, hannibal_msg_CONTROL_SENSOR_FAULT);
      c.ivalue = static_cast<std::int32_t>(f.sensor_kind);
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
    default:
      throw std::invalid_argument(std::string("a '") + std::string(scenario::to_string(f.action)) +
                                  "' fault is the launcher's (use the scenario's faults list)");
  }
  return out;
}

std::optional<scenario::Fault> physics_fault(const hannibal_msg_RunControl& c) {
  if (c.kind != hannibal_msg_CONTROL_SENSOR_FAULT && c.kind != hannibal_msg_CONTROL_JOINT_FAULT) return std::nullopt;
  scenario::Fault f;
  f.t = c.t;
  f.target = c.target == 0 ? "body" : (c.target <= 6 ? std::string(scenario::kLegNames[c.target - 1u]) : "?");
  if (c.kind == hannibal_msg_CONTROL_SENSOR_FAULT) {
    f.action = scenario::FaultAction::sensor;
    f.sensor_kind = static_cast<scenario::SensorFaultKind>(c.ivalue);
    f.channel = c.text;
    f.value = c.fvalue;
  } else {
    f.action = scenario::FaultAction::joint;
    f.joint_kind = static_cast<scenario::JointFaultKind>(c.ivalue);
    f.joint = static_cast<scenario::JointId>(c.ivalue2);
  }
  return f;
}

std::optional<scenario::Fault> bus_fault(const hannibal_msg_RunControl& c) {
  scenario::Fault f;
  f.t = c.t;
  if (c.kind == hannibal_msg_CONTROL_PARTITION) {
    if (c.target > 6) return std::nullopt;
    f.action = c.ivalue != 0 ? scenario::FaultAction::partition : scenario::FaultAction::heal;
    f.target = c.target == 0 ? "body" : "leg_" + std::string(scenario::kLegNames[c.target - 1u]);
    return f;
  }
  if (c.kind != hannibal_msg_CONTROL_BUS_FAULT) return std::nullopt;
  f.action = scenario::FaultAction::bus;
  const std::string_view knob = c.text;
  for (const scenario::BusKnob& k : scenario::kBusKnobs) {
    if (knob == k.name) {
      f.*k.fault = c.fvalue;
      return f;
    }
  }
  return std::nullopt;
  return f;
}

}  // namespace hannibal::transport
