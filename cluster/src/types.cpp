#include "hannibal/cluster/types.hpp"

namespace hannibal::cluster::topics {

namespace {
std::string named(std::string_view stream, model::NodeId node) {
  return "hannibal_" + std::string(stream) + "_" + std::string(model::node_name(node));
}
}  // namespace

std::string leg_sensors(model::NodeId leg_node) {
  return named("sensors", leg_node);
}
std::string body_sensors() {
  return named("sensors", model::kBodyNode);
}
std::string leg_command(model::NodeId leg_node) {
  return named("command", leg_node);
}
std::string body_command() {
  return named("command", model::kBodyNode);
}
std::string report(model::NodeId node) {
  return named("report", node);
}
std::string bus_transmit(model::NodeId node) {
  return named("bus_tx", node);
}
std::string bus_delivery(model::NodeId node) {
  return named("bus_rx", node);
}

}  // namespace hannibal::cluster::topics
