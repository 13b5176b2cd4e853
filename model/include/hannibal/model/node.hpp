// Node identity, the one home of it: the seven controller nodes of Hannibal (the body's
// master processor and one satellite per leg, paper §2.4), their ids, names, process names
// and I²C addresses. One id scheme everywhere: 0 = body, 1..6 = L1 L2 L3 R1 R2 R3 (leg
// index + 1, see model::Leg), 0xFF = broadcast (the I²C general call).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hannibal/model/robot_model.hpp"

namespace hannibal::model {

using NodeId = std::uint8_t;
inline constexpr std::size_t kNodeCount = 7;
inline constexpr NodeId kBodyNode = 0;
inline constexpr NodeId kBroadcastNode = 0xFF;

inline constexpr std::array<std::string_view, kNodeCount> kNodeNames = {"body", "L1", "L2", "L3",
                                                                        "R1",   "R2", "R3"};

constexpr bool is_node(NodeId n) noexcept {
  return n < kNodeCount;
}
constexpr bool is_leg_node(NodeId n) noexcept {
  return n >= 1 && n < kNodeCount;
}
constexpr NodeId node_of(Leg leg) noexcept {
  return static_cast<NodeId>(static_cast<int>(leg) + 1);
}
// Node id of leg index 0..5.
constexpr NodeId leg_node(int leg) noexcept {
  return static_cast<NodeId>(leg + 1);
}
// Leg index 0..5 of a leg node; nullopt for the body and anything else.
constexpr std::optional<int> leg_index(NodeId n) noexcept {
  return is_leg_node(n) ? std::optional<int>(n - 1) : std::nullopt;
}

// "body", "L1".."R3", "all" for the broadcast, "" for anything else.
constexpr std::string_view node_name(NodeId n) noexcept {
  if (is_node(n)) return kNodeNames[n];
  return n == kBroadcastNode ? std::string_view("all") : std::string_view();
}
// The nine cluster processes: physics, the bus, and the seven nodes' hosts in node-id order.
inline constexpr std::array<std::string_view, 2 + kNodeCount> kProcessNames = {
    "physics", "bus", "body", "leg_L1", "leg_L2", "leg_L3", "leg_R1", "leg_R2", "leg_R3"};
// The cluster process that hosts a node: "body", "leg_L1".."leg_R3"; "" for anything else.
constexpr std::string_view process_name(NodeId n) noexcept {
  return is_node(n) ? kProcessNames[2 + n] : std::string_view();
}
// Accepts "body", "L1".."R3" and the process names "leg_L1".."leg_R3"; "all" gives the
// broadcast. nullopt for anything else.
std::optional<NodeId> node_from_name(std::string_view name) noexcept;

// 7-bit I²C addresses. 0x00-0x07 and 0x78-0x7F are reserved by the I²C specification, so
// the nodes sit at 0x10-0x16 in node-id order; the broadcast is the general call 0x00.
inline constexpr std::uint8_t kGeneralCallAddress = 0x00;
inline constexpr std::uint8_t kFirstNodeAddress = 0x10;
inline constexpr std::uint8_t kUnusedAddress = 0x7F;  // reserved: never a node's
constexpr std::uint8_t bus_address(NodeId n) noexcept {
  if (n == kBroadcastNode) return kGeneralCallAddress;
  return is_node(n) ? static_cast<std::uint8_t>(kFirstNodeAddress + n) : kUnusedAddress;
}
// The node at a 7-bit address (not the general call).
constexpr std::optional<NodeId> node_at_address(std::uint8_t address) noexcept {
  if (address < kFirstNodeAddress || address >= kFirstNodeAddress + kNodeCount) return std::nullopt;
  return static_cast<NodeId>(address - kFirstNodeAddress);
}

}  // namespace hannibal::model
