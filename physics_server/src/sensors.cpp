#include "hannibal/physics_server/sensors.hpp"

#include <cmath>

namespace hannibal::physics {

std::int16_t to_counts(double value, double lsb) noexcept {
  if (std::isnan(value)) return 0;
  const double c = std::nearbyint(value / lsb);
  if (!(c > -32768.0)) return -32768;
  if (!(c < 32767.0)) return 32767;
  return static_cast<std::int16_t>(c);
}

std::string_view to_string(SensorChannel c) noexcept {
  switch (c) {
    case SensorChannel::joint_angle: return "joint_angle";
    case SensorChannel::joint_velocity: return "joint_velocity";
    case SensorChannel::load: return "load";
    case SensorChannel::horizontal_force: return "horizontal_force";
    case SensorChannel::ankle: return "ankle";
    case SensorChannel::inclinometer: return "inclinometer";
    case SensorChannel::spine: return "spine";
    case SensorChannel::all: return "all";
  }
  return "?";
}

std::optional<SensorChannel> sensor_channel_from_string(std::string_view s) noexcept {
  for (auto c : {SensorChannel::joint_angle, SensorChannel::joint_velocity, SensorChannel::load,
                 SensorChannel::horizontal_force, SensorChannel::ankle, SensorChannel::inclinometer,
                 SensorChannel::spine, SensorChannel::all}) {
    if (to_string(c) == s) return c;
  }
  if (s == "strain") return SensorChannel::horizontal_force;
  if (s == "velocity") return SensorChannel::joint_velocity;
  return std::nullopt;
}

bool channel_on_node(SensorChannel c, int node) noexcept {
  if (node < 0 || node >= kNumNodes) return false;
  if (c == SensorChannel::all) return true;
  const bool body_channel = c == SensorChannel::inclinometer || c == SensorChannel::spine;
  return node == kBodyNode ? body_channel : !body_channel;
}

}  // namespace hannibal::physics
