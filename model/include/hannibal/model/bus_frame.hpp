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

inline constexpr std::size_t kMaxFramesPerTick = 64;  // per node and tick, each way

}  // namespace hannibal::model
