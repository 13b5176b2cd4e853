// Vocabulary of the I²C bus model: node ids and addresses, the frame format and its bit
// count, messages, deliveries and per-frame trace records. Pure C++, no DDS.
//
// Frame (write transfer, MSB first, every byte acknowledged by the receiver):
//
//   S | A6..A0 R/W=0 | ACK | SRC7..0 | ACK | WIRE7..0 | ACK | VAL15..8 | ACK | VAL7..0 | ACK | P
//   1 +      8       +  1  +    8    +  1  +    8     +  1  +    8     +  1  +    8    +  1  + 1 =
//   47 bits
//
// A frame to nobody (absent or partitioned destination, or a broadcast nobody can hear)
// is NACKed after the address phase: S + 8 + NACK + P = 11 bits. See bus_emulator/README.md.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "hannibal/model/bus_frame.hpp"
#include "hannibal/model/node.hpp"

namespace hannibal::bus {

// Node identity is model's (model/node.hpp): 0 = body, 1..6 = L1 L2 L3 R1 R2 R3, and the
// broadcast, "every node but the sender", the I²C general call (address 0x00).
using model::NodeId;
inline constexpr int kNodeCount = static_cast<int>(model::kNodeCount);
inline constexpr NodeId kBody = model::kBodyNode;
inline constexpr NodeId kBroadcast = model::kBroadcastNode;
inline constexpr NodeId kL1 = model::node_of(model::Leg::L1);
inline constexpr NodeId kL2 = model::node_of(model::Leg::L2);
inline constexpr NodeId kL3 = model::node_of(model::Leg::L3);
inline constexpr NodeId kR1 = model::node_of(model::Leg::R1);
inline constexpr NodeId kR2 = model::node_of(model::Leg::R2);
inline constexpr NodeId kR3 = model::node_of(model::Leg::R3);
using model::is_node;
using model::kGeneralCallAddress;
using model::node_at_address;
using model::node_from_name;
using model::node_name;
constexpr bool is_destination(NodeId n) noexcept {
  return is_node(n) || n == kBroadcast;
}
// On a simultaneous start the frame with the lowest bit string wins arbitration: first the
// destination address (a broadcast, 0x00, beats everything; then body < L1 < ... < R3),
// then the source byte (the sender's address).
constexpr std::uint8_t address_of(NodeId n) noexcept {
  return model::bus_address(n);
}

// ---- Frame format --------------------------------------------------------------------
inline constexpr int kStartBits = 1;
inline constexpr int kAddressPhaseBits = 9;  // 7-bit address + R/W + ACK
inline constexpr int kByteBits = 9;          // 8 data bits + ACK
inline constexpr int kStopBits = 1;
inline constexpr int kPayloadBytes = 4;  // source address, wire id, value MSB, value LSB
inline constexpr int kPayloadBits = 8 * kPayloadBytes;  // bits a corruption can flip
inline constexpr int kFrameBits =
    kStartBits + kAddressPhaseBits + kPayloadBytes * kByteBits + kStopBits;        // 47
inline constexpr int kNackFrameBits = kStartBits + kAddressPhaseBits + kStopBits;  // 11
inline constexpr std::uint16_t kMaxWireId = 255;  // the wire id travels in one byte

// ---- Time ---------------------------------------------------------------------------
// The model keeps time in integer nanoseconds (exact tick boundaries, bit-identical runs);
// the API also takes seconds as double and converts with llround.
using Nanos = std::int64_t;
inline constexpr Nanos kNanosPerSecond = 1'000'000'000;
inline constexpr Nanos kNoTime = -1;  // "never happened" (a frame that never reached the bus)
// The model's clock stops here (advance_to beyond it counts as a bad time): far beyond
// any run a scenario can ask for, and it bounds the per-second statistics, which hold one
// entry per sim second up to now.
inline constexpr Nanos kMaxTimeNs = 1'000'000 * kNanosPerSecond;
// Seconds -> ns; nullopt for NaN, infinities and |t| beyond ±9e9 s.
std::optional<Nanos> to_nanos(double seconds) noexcept;
constexpr double to_seconds(Nanos t) noexcept {
  return static_cast<double>(t) * 1e-9;
}
// Duration of `bits` bit times at `bitrate_bps`, rounded to the nanosecond (at least 1 ns).
Nanos bits_to_nanos(int bits, double bitrate_bps) noexcept;

// ---- Messages -----------------------------------------------------------------------
// What a node hands to the bus (the sender is the `src` argument of BusModel::submit).
struct Message {
  NodeId dst = kBroadcast;  // node id 0..6 or kBroadcast
  std::uint16_t wire = 0;   // wire id 0..kMaxWireId
  std::uint16_t value = 0;  // the 16-bit message (paper §2.5)
  friend bool operator==(const Message&, const Message&) = default;
};

// Outcome of one frame (trace) or one delivery: the bus frame's status (model/bus_frame.hpp).
using model::FrameStatus;
using model::to_string;

// One message handed to one node (or a NACK handed back to its sender).
struct Delivery {
  Nanos t_deliver = 0;  // transfer end + added latency + jitter (NACK: transfer end)
  NodeId to = 0;        // the node this delivery is for
  NodeId src = 0;       // sender as decoded by the receiver (a corrupted source byte shows here)
  NodeId dst = 0;       // the frame's destination (a node or kBroadcast)
  std::uint16_t wire = 0;
  std::uint16_t value = 0;
  FrameStatus status = FrameStatus::delivered;  // delivered | corrupted | duplicate | nacked
  bool corrupted = false;  // ground truth: the payload differs from what was sent
  Nanos t_queued = 0;
  Nanos t_start = 0;
  Nanos t_end = 0;
  std::uint64_t frame = 0;  // FrameRecord::frame of the message
  double t() const noexcept { return to_seconds(t_deliver); }
};

// One row of bus.csv: one frame, or one dropped message, or the second copy of a duplicate.
struct FrameRecord {
  std::uint64_t frame = 0;  // message sequence number, in submission order from 0
  Nanos t_queued = kNoTime;
  Nanos t_start = kNoTime;  // kNoTime if the message never reached the bus
  Nanos t_end = kNoTime;
  NodeId src = 0;  // as submitted (may be out of range when rejected)
  NodeId dst = 0;
  std::uint16_t wire = 0;  // as submitted, before any corruption
  std::uint16_t value = 0;
  FrameStatus status = FrameStatus::delivered;
  std::uint8_t bits = 0;         // bit times on the bus: kFrameBits, kNackFrameBits or 0
  std::uint8_t attempts = 0;     // arbitration rounds it took part in (1 = won at once)
  std::uint8_t receivers = 0;    // nodes it was delivered to
  std::int8_t flipped_bit = -1;  // payload bit 0..31 flipped (0 = MSB of the source byte)
  friend bool operator==(const FrameRecord&, const FrameRecord&) = default;
};

}  // namespace hannibal::bus
