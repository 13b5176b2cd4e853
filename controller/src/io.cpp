#include "hannibal/controller/io.hpp"

#include <string>

#include "agents.hpp"

namespace hannibal::controller {

HostMap::HostMap(const behavior::Network& net) {
  to_node_.fill(kBroadcastNode);
  to_host_.fill(behavior::kBroadcast);
  const auto hosts = net.hosts();
  for (std::size_t h = 0; h < hosts.size(); ++h) {
    if (auto n = model::node_from_name(hosts[h]); n && model::is_node(*n)) {
      to_node_[h] = *n;
      to_host_[*n] = static_cast<behavior::HostId>(h);
    }
  }
}

LegIo::LegIo(const behavior::Network& net, std::string_view leg)
    : lift_(net.reg(names::leg_actuator(leg, "lift_cmd"))),
      swing_(net.reg(names::leg_actuator(leg, "swing_cmd"))),
      ext_(net.reg(names::leg_actuator(leg, "ext_cmd"))),
      clock_(net.reg(names::leg_actuator(leg, "clock"))) {
  for (std::size_t i = 0; i < names::kLegBehaviours.size(); ++i) {
    behaviours_[i] = net.reg(names::behaviour_actuator(leg, names::kLegBehaviours[i]));
  }
  for (std::size_t i = 0; i < names::kLegSensors.size(); ++i) {
    inputs_[i].sensor = net.sensor(names::leg_sensor(leg, names::kLegSensors[i]));
  }
}

LegSensorValues sensor_values(const LegReadings& r) noexcept {
  // Same order as names::kLegSensors.
  return {to_value(r.lift, units::kAngle),
          to_value(r.swing, units::kAngle),
          to_value(r.extension, units::kExtension),
          to_value(r.load, units::kLoad),
          to_value(r.horizontal_force, units::kLoad),
          to_value(r.ankle, units::kAnkle)};
}

std::array<double, 3> joint_targets(const LegTargetValues& v) noexcept {
  return {v[0] * units::kAngle, v[1] * units::kAngle, v[2] * units::kExtension};
}

std::span<const behavior::SensorInput> LegIo::sensors(const LegReadings& r) noexcept {
  const LegSensorValues v = sensor_values(r);
  for (std::size_t i = 0; i < v.size(); ++i) inputs_[i].value = v[i];
  return inputs_;
}

std::span<const behavior::SensorInput> LegIo::sensors(const LegSensorValues& v,
                                                      unsigned mask) noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if ((mask & (1U << i)) == 0) continue;
    masked_[n] = {inputs_[i].sensor, v[i]};
    ++n;
  }
  return {masked_.data(), n};
}

LegTargetValues LegIo::target_values(const behavior::Context& ctx) const noexcept {
  return {ctx.value(lift_), ctx.value(swing_), ctx.value(ext_)};
}

LegTargets LegIo::targets(const behavior::Context& ctx) const noexcept {
  LegTargets t;
  const std::array<double, 3> j = joint_targets(target_values(ctx));
  t.lift = j[0];
  t.swing = j[1];
  t.extension = j[2];
  t.clock = ctx.value(clock_);
  t.recovery = agents::in_recovery(t.clock);
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    if (ctx.value(behaviours_[i]) != 0) {
      t.behaviours |= kLegBehaviourMasks[i];
    }
  }
  return t;
}

bool LegIo::has_targets(const behavior::Context& ctx) const noexcept {
  return ctx.value(ext_) != 0;
}

BodyIo::BodyIo(const behavior::Network& net)
    : pitch_(net.sensor(names::kBodyPitch)),
      roll_(net.sensor(names::kBodyRoll)),
      spine_pos_(net.sensor(names::kBodySpinePos)),
      gait_(net.sensor(names::kBodyGait)),
      direction_(net.sensor(names::kBodyDirection)),
      turn_(net.sensor(names::kBodyTurn)),
      spine_(net.reg(names::kBodySpine)),
      stages_(net.reg(names::kBodyStages)) {
  for (std::size_t i = 0; i < names::kBodyBehaviours.size(); ++i) {
    behaviours_[i] = net.reg(names::behaviour_actuator(kBodyHost, names::kBodyBehaviours[i]));
  }
}

std::span<const behavior::SensorInput> BodyIo::sensors(const BodyReadings& r) noexcept {
  return with_commands(r, std::nullopt, std::nullopt, std::nullopt);
}

std::span<const behavior::SensorInput> BodyIo::with_commands(const BodyReadings& r,
                                                             std::optional<int> m,
                                                             std::optional<int> direction,
                                                             std::optional<double> turn) noexcept {
  std::size_t n = 0;
  inputs_[n++] = {pitch_, to_value(r.pitch, units::kAngle)};
  inputs_[n++] = {roll_, to_value(r.roll, units::kAngle)};
  inputs_[n++] = {spine_pos_, to_value(r.spine, units::kAngle)};
  if (m) inputs_[n++] = {gait_, static_cast<behavior::Value>(*m)};
  if (direction) inputs_[n++] = {direction_, static_cast<behavior::Value>(*direction < 0 ? -1 : 1)};
  if (turn) inputs_[n++] = {turn_, to_value(*turn, units::kTurn)};
  return {inputs_.data(), n};
}

double BodyIo::spine_target(const behavior::Context& ctx) const noexcept {
  return ctx.value(spine_) * units::kAngle;
}
int BodyIo::stages(const behavior::Context& ctx) const noexcept {
  return ctx.value(stages_);
}
std::uint16_t BodyIo::behaviours(const behavior::Context& ctx) const noexcept {
  std::uint16_t mask = 0;
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    if (ctx.value(behaviours_[i]) != 0) {
      mask |= kBodyBehaviourMasks[i];
    }
  }
  return mask;
}

}  // namespace hannibal::controller
