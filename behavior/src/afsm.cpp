#include "hannibal/behavior/afsm.hpp"

#include <algorithm>

#include "hannibal/behavior/library.hpp"

namespace hannibal::behavior {

AfsmType::AfsmType(std::string name) : name_(std::move(name)) {
  if (name_.empty()) throw WiringError("an AFSM type needs a name");
}

void AfsmType::check_new_name(const std::string& what, const std::string& n) const {
  if (n.empty()) throw WiringError("AFSM type '" + name_ + "': a " + what + " needs a name");
  if (n.find_first_of(" \t\r\n") != std::string::npos)
    throw WiringError("AFSM type '" + name_ + "': " + what + " name '" + n +
                      "' contains whitespace");
  auto clash = [&](const std::string& kind, bool found) {
    if (found)
      throw WiringError("AFSM type '" + name_ + "': " + what + " '" + n + "' clashes with " + kind +
                        " '" + n + "'");
  };
  auto has_port = [&](const std::vector<Port>& v) {
    return std::any_of(v.begin(), v.end(), [&](const Port& p) { return p.name == n; });
  };
  if (what == "input" || what == "output") {
    clash("input", has_port(inputs_));
    clash("output", has_port(outputs_));
    if (n.find('.') != std::string::npos)
      throw WiringError("AFSM type '" + name_ + "': port name '" + n + "' must not contain '.'");
  } else if (what == "state") {
    clash("state", std::find(states_.begin(), states_.end(), n) != states_.end());
  } else if (what == "timer") {
    clash("timer",
          std::any_of(timers_.begin(), timers_.end(), [&](const Timer& t) { return t.name == n; }));
  } else if (what == "variable") {
    clash("variable",
          std::any_of(vars_.begin(), vars_.end(), [&](const Named& t) { return t.name == n; }));
  } else if (what == "param") {
    clash("param",
          std::any_of(params_.begin(), params_.end(), [&](const Named& t) { return t.name == n; }));
  }
}

InPort AfsmType::input(std::string name, PortOptions opts) {
  check_new_name("input", name);
  if (inputs_.size() >= 0xFFFF) throw WiringError("AFSM type '" + name_ + "': too many inputs");
  inputs_.push_back(Port{std::move(name), std::move(opts)});
  return InPort{static_cast<std::uint16_t>(inputs_.size() - 1)};
}

OutPort AfsmType::output(std::string name, PortOptions opts) {
  check_new_name("output", name);
  if (outputs_.size() >= Api::kMaxOutputs)
    throw WiringError("AFSM type '" + name_ + "': more than 64 outputs (output '" + name + "')");
  outputs_.push_back(Port{std::move(name), std::move(opts)});
  return OutPort{static_cast<std::uint16_t>(outputs_.size() - 1)};
}

StateId AfsmType::state(std::string name) {
  check_new_name("state", name);
  if (states_.size() >= 0xFFFF) throw WiringError("AFSM type '" + name_ + "': too many states");
  states_.push_back(std::move(name));
  return StateId{static_cast<std::uint16_t>(states_.size() - 1)};
}

TimerId AfsmType::timer(std::string name, Duration default_period) {
  check_new_name("timer", name);
  if (timers_.size() >= 0xFFFF) throw WiringError("AFSM type '" + name_ + "': too many timers");
  timers_.push_back(Timer{std::move(name), default_period});
  return TimerId{static_cast<std::uint16_t>(timers_.size() - 1)};
}

VarId AfsmType::variable(std::string name, std::int32_t initial) {
  check_new_name("variable", name);
  if (vars_.size() >= 0xFFFF) throw WiringError("AFSM type '" + name_ + "': too many variables");
  vars_.push_back(Named{std::move(name), initial});
  return VarId{static_cast<std::uint16_t>(vars_.size() - 1)};
}

ParamId AfsmType::param(std::string name, std::int32_t default_value) {
  check_new_name("param", name);
  if (params_.size() >= 0xFFFF) throw WiringError("AFSM type '" + name_ + "': too many params");
  params_.push_back(Named{std::move(name), default_value});
  return ParamId{static_cast<std::uint16_t>(params_.size() - 1)};
}

AfsmType& AfsmType::add_rule(When when, Action action, RuleCall direct, std::string rule_name) {
  if (!action)
    throw WiringError("AFSM type '" + name_ + "': rule '" + rule_name + "' has no action");
  if (when.kind() == When::Kind::received && when.arg() >= inputs_.size())
    throw WiringError("AFSM type '" + name_ + "': rule '" + rule_name +
                      "' waits on an input it does not declare");
  if (when.kind() == When::Kind::timer && when.arg() >= timers_.size())
    throw WiringError("AFSM type '" + name_ + "': rule '" + rule_name +
                      "' waits on a timer it does not declare");
  if (when.state_filter() >= 0 &&
      static_cast<std::size_t>(when.state_filter()) >= std::max<std::size_t>(1, states_.size()))
    throw WiringError("AFSM type '" + name_ + "': rule '" + rule_name +
                      "' names a state it does not declare");
  if (rule_name.empty()) rule_name = "rule" + std::to_string(rules_.size());
  rules_.push_back(Rule{std::move(rule_name), when, std::move(action), direct});
  return *this;
}

// --- library ------------------------------------------------------------------------

std::shared_ptr<const AfsmType> make_monostable(std::string type_name, Duration period, Value high,
                                                Value low) {
  auto t = std::make_shared<AfsmType>(std::move(type_name));
  const InPort trigger = t->input("trigger");
  const OutPort out = t->output("out");
  const StateId idle = t->state("idle");
  const StateId on = t->state("on");
  const TimerId timer = t->timer("period", period);
  t->whenever(
      When::received(trigger),
      [=](Api& a) {
        if (!a.in(on)) a.output(out, high);
        a.set_state(on);
        a.start_timer(timer);
      },
      "trigger");
  t->whenever(
      When::timer(timer).in_state(on),
      [=](Api& a) {
        a.output(out, low);
        a.set_state(idle);
      },
      "expire");
  return t;
}

std::shared_ptr<const AfsmType> make_relay(std::string type_name) {
  auto t = std::make_shared<AfsmType>(std::move(type_name));
  const InPort in = t->input("in");
  const OutPort out = t->output("out");
  t->whenever(
      When::received(in), [=](Api& a) { a.output(out, a.read(in)); }, "relay");
  return t;
}

}  // namespace hannibal::behavior
