// Hannibal's DDS types (idl/hannibal.idl) registered with transport's TopicTraits, and the
// topic names: one topic per node and stream (docs/contracts.md, "DDS topics").
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "hannibal.h"
#include "hannibal/model/node.hpp"
#include "hannibal/transport/dds.hpp"

namespace hannibal::transport {

#define HANNIBAL_TOPIC_TYPE(T)                                                       \
  template <>                                                                        \
  struct TopicTraits<T> {                                                            \
    static const dds_topic_descriptor_t* descriptor() noexcept { return &T##_desc; } \
  };

HANNIBAL_TOPIC_TYPE(hannibal_msg_LegSensorFrame)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BodySensorFrame)
HANNIBAL_TOPIC_TYPE(hannibal_msg_LegCommand)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BodyCommand)
HANNIBAL_TOPIC_TYPE(hannibal_msg_ControllerReport)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BusTransmitBatch)
HANNIBAL_TOPIC_TYPE(hannibal_msg_BusDeliveryBatch)
HANNIBAL_TOPIC_TYPE(hannibal_msg_RunControl)
HANNIBAL_TOPIC_TYPE(hannibal_msg_Status)
#undef HANNIBAL_TOPIC_TYPE

}  // namespace hannibal::transport

namespace hannibal::cluster {

namespace topics {
std::string leg_sensors(model::NodeId leg_node);  // "hannibal_sensors_L1"
std::string body_sensors();                       // "hannibal_sensors_body"
std::string leg_command(model::NodeId leg_node);  // "hannibal_command_L1"
std::string body_command();
std::string report(model::NodeId node);        // "hannibal_report_L1", "hannibal_report_body"
std::string bus_transmit(model::NodeId node);  // "hannibal_bus_tx_L1"
std::string bus_delivery(model::NodeId node);  // "hannibal_bus_rx_L1"
inline std::string control() {
  return "hannibal_control";
}
inline std::string status() {
  return "hannibal_status";
}
// Drive commands (hannibal drive, the viewer) to the body alone: its own topic, so that the
// body's acknowledgement is the one a sender waits for and a restarted body gets no history.
inline std::string drive() {
  return "hannibal_drive";
}
}  // namespace topics

}  // namespace hannibal::cluster
