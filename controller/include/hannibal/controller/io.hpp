// Adapters between a built network and the outside world: sensor readings in, joint
// targets out, and bus messages between the network's host ids and the bus's node ids
// (0 body, 1..6 = L1 L2 L3 R1 R2 R3, 255 broadcast). Per-tick calls are noexcept and
// allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/controller/hannibal_network.hpp"

namespace hannibal::controller {

using model::kBroadcastNode;

// Translates between the network's HostIds and bus node ids.
class HostMap {
 public:
  explicit HostMap(const behavior::Network& net);
  std::uint8_t node(behavior::HostId h) const noexcept {
    return h == behavior::kBroadcast ? kBroadcastNode : to_node_[h];
  }
  behavior::HostId host(std::uint8_t node) const noexcept {
    return node == kBroadcastNode
               ? behavior::kBroadcast
               : (node < to_host_.size() ? to_host_[node] : behavior::kBroadcast);
  }

 private:
  std::array<std::uint8_t, 256> to_node_{};
  std::array<behavior::HostId, 7> to_host_{};
};

struct LegReadings {
  double lift = 0.0, swing = 0.0, extension = 0.0;  // rad, rad, m
  double load = 0.0;                                // N
  double horizontal_force = 0.0;                    // N
  double ankle = 0.0;                               // m
};

struct LegTargets {
  double lift = 0.0, swing = 0.0, extension = 0.0;
  int clock = 0;
  bool recovery = false;         // clock 1 or 2: the recovery phase is excited (figure 10)
  std::uint16_t behaviours = 0;  // bit i: kBehaviours[i] active (behaviour_bit)
};

// A leg's readings on their sensors' 16-bit grids, in the order of names::kLegSensors: what
// the network reads, and what a satellite sends its master (model/bus_frame.hpp kSensorWire).
using LegSensorValues = std::array<behavior::Value, 6>;
LegSensorValues sensor_values(const LegReadings& r) noexcept;
// The servo's joint targets (lift, swing, extension) as register values, what a master sends
// its satellite (model/bus_frame.hpp kTargetWire), and back in rad, rad, m.
using LegTargetValues = std::array<behavior::Value, 3>;
std::array<double, 3> joint_targets(const LegTargetValues& v) noexcept;

class LegIo {
 public:
  LegIo(const behavior::Network& net, std::string_view leg);
  std::span<const behavior::SensorInput> sensors(const LegReadings& r) noexcept;
  // The channels whose bit is set in `mask` (bit i: names::kLegSensors[i]), with these values.
  std::span<const behavior::SensorInput> sensors(const LegSensorValues& v, unsigned mask) noexcept;
  LegTargetValues target_values(const behavior::Context& ctx) const noexcept;
  LegTargets targets(const behavior::Context& ctx) const noexcept;
  // True before the servo has produced its first targets.
  bool has_targets(const behavior::Context& ctx) const noexcept;

 private:
  std::array<behavior::SensorInput, 6> inputs_{};
  std::array<behavior::SensorInput, 6> masked_{};
  behavior::RegisterId lift_, swing_, ext_, clock_;
  std::array<behavior::RegisterId, names::kLegBehaviours.size()> behaviours_{};
};

struct BodyReadings {
  double pitch = 0.0, roll = 0.0;  // inclinometer, rad
  double spine = 0.0;              // spine potentiometer, rad
};

class BodyIo {
 public:
  explicit BodyIo(const behavior::Network& net);
  std::span<const behavior::SensorInput> sensors(const BodyReadings& r) noexcept;
  // Commands to inject this tick (gait M, direction +-1, turn -1..1); only the given ones.
  std::span<const behavior::SensorInput> with_commands(const BodyReadings& r, std::optional<int> m,
                                                       std::optional<int> direction,
                                                       std::optional<double> turn) noexcept;
  double spine_target(const behavior::Context& ctx) const noexcept;
  int stages(const behavior::Context& ctx) const noexcept;
  // The body's active behaviours, as bits of kBehaviours (behaviour_bit).
  std::uint16_t behaviours(const behavior::Context& ctx) const noexcept;

 private:
  std::array<behavior::SensorInput, 6> inputs_{};
  behavior::SensorId pitch_, roll_, spine_pos_, gait_, direction_, turn_;
  behavior::RegisterId spine_, stages_;
  std::array<behavior::RegisterId, names::kBodyBehaviours.size()> behaviours_{};
};

}  // namespace hannibal::controller
