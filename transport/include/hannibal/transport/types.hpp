// The generated Hannibal types registered with TopicTraits, and topic names.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "hannibal.h"
#include "hannibal/transport/dds.hpp"

namespace hannibal::transport {

#define HANNIBAL_TOPIC_TYPE(T)                                                 \
  template <>                                                                  \
  struct TopicTraits<T> {                                                      \
    static const dds_topic_descriptor_t* descriptor() noexcept { return &T##_desc; } \
  };

HANNIBAL_TOPIC_TYPE(hannibal_msg_LegSensorFrame)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BodySensorFrame)
HANNIBAL_TOPIC_TYPE(hannibal_msg_LegCommand)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BodyCommand)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BusTransmitBatch)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BusDeliveryBatch)
HANNIBAL_TOPIC_TYPE(hannibal_msg_RunControl)
HANNIBAL_TOPIC_TYPE(hannibal_msg_Status)
HANNIBAL_TOPIC_TYPE(hannibal_msg_Telemetry)
#undef HANNIBAL_TOPIC_TYPE

// Node ids: 0 body, 1..6 legs L1 L2 L3 R1 R2 R3 (same as the IDL constants).
inline constexpr std::uint8_t kBodyNode = 0;
inline constexpr int kLegCount = 6;
inline constexpr int kControllerCount = 7;

// Node name ("body", "L1".."R3") for a controller node id.
std::string_view node_name(std::uint8_t node) noexcept;

// One topic per node and stream (the fastest layout measured, DESIGN.md §4).
namespace topics {
std::string leg_sensors(std::uint8_t leg_node);   // "hannibal_sensors_L1"
std::string body_sensors();                        // "hannibal_sensors_body"
std::string leg_command(std::uint8_t leg_node);   // "hannibal_command_L1"
std::string body_command();
std::string bus_transmit(std::uint8_t node);      // "hannibal_bus_tx_L1"
std::string bus_delivery(std::uint8_t node);      // "hannibal_bus_rx_L1"
inline std::string control() { return "hannibal_control"; }
inline std::string status() { return "hannibal_status"; }
inline std::string telemetry() { return "hannibal_telemetry"; }
}  // namespace topics

}  // namespace hannibal::transport
