#include "hannibal/transport/types.hpp"

#include <array>

namespace hannibal::transport {

std::string_view node_name(std::uint8_t node) noexcept {
  static constexpr std::array<std::string_view, 7> kNames = {"body", "L1", "L2", "L3", "R1", "R2", "R3"};
  return node < kNames.size() ? kNames[node] : std::string_view("?");
}

namespace topics {
std::string leg_sensors(std::uint8_t leg_node) { return "hannibal_sensors_" + std::string(node_name(leg_node)); }
std::string body_sensors() { return "hannibal_sensors_body"; }
std::string leg_command(std::uint8_t leg_node) { return "hannibal_command_" + std::string(node_name(leg_node)); }
std::string body_command() { return "hannibal_command_body"; }
std::string bus_transmit(std::uint8_t node) { return "hannibal_bus_tx_" + std::string(node_name(node)); }
std::string bus_delivery(std::uint8_t node) { return "hannibal_bus_rx_" + std::string(node_name(node)); }
}  // namespace topics

}  // namespace hannibal::transport
