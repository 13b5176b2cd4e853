#include "hannibal/cluster/control.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "hannibal/scenario/validate.hpp"

namespace hannibal::cluster {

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
