// One message of Hannibal's I²C bus (paper §2.4-2.5), the one type every part uses for it:
// a controller writes it, the bus carries it, a controller reads it, with the outcome of
// the transfer so that the receiving network can tell a NACK from data.
#pragma once

#include <cstdint>
#include <string_view>

#include "hannibal/model/node.hpp"

namespace hannibal::model {

enum class FrameStatus : std::uint8_t {
  queued,            // written by a node, not yet on the bus
  delivered,         // reached every present, non-partitioned receiver intact
  corrupted,         // a payload bit flipped and the receiver could not tell: delivered altered
  duplicate,         // the second copy of a duplicated frame
  corrupt_detected,  // a flipped bit made the source byte invalid: the receiver dropped it
  lost,              // random or burst loss: bus time used, nothing delivered, sender not told
  nacked,            // nobody acknowledged the address: handed back to its sender
  dropped_queue,     // the sender's transmit queue was full
  partitioned,       // the sender is cut off from the bus
  sender_absent,     // the sender is declared absent (its queue is flushed)
  rejected,          // malformed: bad node id, dst == src, wire id > 255, bad time
};
std::string_view to_string(FrameStatus s) noexcept;

// Statuses under which a frame reaches a receiver as data (a corrupted frame cannot be
// told from an intact one; a duplicate is a second copy).
constexpr bool carries_data(FrameStatus s) noexcept {
  return s == FrameStatus::delivered || s == FrameStatus::corrupted || s == FrameStatus::duplicate;
}

struct BusFrame {
  NodeId src = 0;
  NodeId dst = kBroadcastNode;  // a node or the broadcast (general call)
  std::uint16_t wire = 0;       // the network's bus port; one byte on the wire
  std::uint16_t value = 0;      // the 16-bit message
  FrameStatus status = FrameStatus::queued;
  friend bool operator==(const BusFrame&, const BusFrame&) = default;
};

inline constexpr std::size_t kMaxFramesPerTick = 64;

// ---- Wire ids (one byte on the wire; docs/contracts.md §7.5) ----------------------------
// 0 .. kFirstSatelliteWire-1: the behaviour network's bus ports (inter-leg messages of the
// distributed hosting; controller::HostNode refuses a network with more ports).
// The centralised hosting's satellite traffic (paper §2.4) has fixed ids above them:
//   sensor  0xE0 + channel: a leg satellite's reading to the master, channel in the order
//           of controller::names::kLegSensors (lift, swing, extension, load,
//           horizontal_force, ankle), the value on that sensor's 16-bit grid;
//   command 0xF0 + joint: the master's position target to a leg satellite, joint 0 lift,
//           1 swing, 2 extension, the value on the angle/extension grid of the servo targets.
inline constexpr std::uint16_t kFirstSatelliteWire = 0xE0;
inline constexpr std::uint16_t kSensorWire = 0xE0;
inline constexpr std::uint16_t kSensorChannels = 6;
inline constexpr std::uint16_t kTargetWire = 0xF0;
inline constexpr std::uint16_t kTargetJoints = 3;

// What a frame carries, by its wire id: the split of bus_stats.json's `classes`.
enum class MessageClass : std::uint8_t { inter_leg, sensor, command };
inline constexpr std::size_t kMessageClassCount = 3;
constexpr MessageClass message_class(std::uint16_t wire) noexcept {
  if (wire >= kSensorWire && wire < kSensorWire + kSensorChannels) return MessageClass::sensor;
  if (wire >= kTargetWire && wire < kTargetWire + kTargetJoints) return MessageClass::command;
  return MessageClass::inter_leg;
}
constexpr std::string_view to_string(MessageClass c) noexcept {
  return c == MessageClass::sensor    ? "sensor"
         : c == MessageClass::command ? "command"
                                      : "inter_leg";
}  // per node and tick, each way

}  // namespace hannibal::model
