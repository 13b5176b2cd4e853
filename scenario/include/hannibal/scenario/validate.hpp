// Pure checks of scenario values, one home for each rule: the YAML parser uses them on what
// it reads, and code that gets scenario values from elsewhere (a fault decoded from a
// control sample, whose integers may be anything) uses them before trusting a value.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::scenario {

// body, leg_L1 .. leg_R3 (the processes a partition, kill or restart may name).
bool is_controller_process(std::string_view s) noexcept;
// body, L1 .. R3 (the targets of sensor and joint faults).
bool is_leg_or_body(std::string_view s) noexcept;

// Finite and inside the knob's range.
bool in_range(const BusKnob& knob, double value) noexcept;
// "[0, 1]" or "(0, 1]".
std::string range_text(const BusKnob& knob);
// The knob called `name`, if there is one.
const BusKnob* bus_knob(std::string_view name) noexcept;

// Sensor fault channels: all, joint_angle, joint_velocity, load, horizontal_force, ankle
// (legs), inclinometer, spine (the body).
bool is_sensor_channel(std::string_view channel) noexcept;
// "" if `target` (body or L1 .. R3) has `channel`, else why not.
std::string sensor_channel_problem(std::string_view target, std::string_view channel);
// "" if `joint` belongs to `target`, else why not.
std::string joint_problem(std::string_view target, JointId joint);
// A sensor fault's `joint` (one reading of a leg's joint channel): empty if `joint` names one
// of the leg's joints on the joint_angle or joint_velocity channel, else what is wrong.
std::string sensor_joint_problem(std::string_view channel, JointId joint);

// Enumerators from integers off the wire: nullopt unless the value names one.
std::optional<SensorFaultKind> sensor_fault_kind_from(int value) noexcept;
std::optional<JointFaultKind> joint_fault_kind_from(int value) noexcept;
std::optional<JointId> joint_from(int value) noexcept;
std::optional<Gait> gait_from(int value) noexcept;
std::optional<Direction> direction_from(int value) noexcept;

// Significant digits of every number in a written scenario (scenario.yaml): a value that
// must come back bit for bit from it (a recorded drive command's turn) is rounded to them
// first. The nearest double to a decimal of 10 digits prints as those digits again.
inline constexpr int kYamlDoublePrecision = 10;
double round_to_yaml_precision(double value) noexcept;

inline constexpr double kMaxSensorFaultValue = 1e6;  // |stuck value, bias, noise sigma|

// Wire faults. A wire is named after its source, an AFSM's output: "<host>.<afsm>.<port>"
// with host body or L1 .. R3 (`hannibal afsms --wires` lists them). Values are integers:
// stuck [-32768, 32767] (a message is a 16-bit integer), noise amplitude [1, 32767], delay
// [1, kMaxWireDelayTicks] ticks; cut and clear take none.
inline constexpr int kMaxWireDelayTicks = 100;  // = behavior::kMaxWireDelayTicks (checked there)
std::optional<WireFaultKind> wire_fault_kind_from(int value) noexcept;
// "" if `name` has the form of a wire name, else why not (whether the network has that
// wire is the controller's to say: the parser's WireNameCheck).
std::string wire_name_problem(std::string_view name);
// The host a well-formed wire name starts with ("L2" of "L2.step.hold").
std::string_view wire_host(std::string_view name) noexcept;
// The integer range the kind's value must lie in ("" = it takes no value).
struct WireValueRange {
  long long lo = 0, hi = 0;
  bool takes_value = false;
};
WireValueRange wire_value_range(WireFaultKind kind) noexcept;
// "" if `value` suits the kind (an integer in its range, 0 for cut and clear).
std::string wire_value_problem(WireFaultKind kind, double value);

// "" if `f` is a fault the parser would have produced (t in [0, max_t], enums named,
// targets, channels and joints that fit the action, bus knobs in range, at least one
// knob for a bus fault), else what is wrong with it, naming the value.
std::string check_fault(const Fault& f, double max_t = kMaxDurationS);

}  // namespace hannibal::scenario
