#include "hannibal/physics_server/sensors.hpp"

#include <algorithm>
#include <cmath>

#include "sensor_model.hpp"

namespace hannibal::physics {

using scenario::SensorFaultKind;

std::int16_t to_counts(double value, double lsb) noexcept {
  if (std::isnan(value)) return 0;
  const double c = std::nearbyint(value / lsb);
  if (!(c > -32768.0)) return -32768;
  if (!(c < 32767.0)) return 32767;
  return static_cast<std::int16_t>(c);
}

bool channel_on_node(SensorChannel c, int node) noexcept {
  if (node < 0 || node >= kNumSlots) return false;
  return scenario::sensor_channel_on(c, node == kBodySlot);
}

// --- SensorModel -------------------------------------------------------------------------

SensorModel::SensorModel(const model::RobotModel& m, bool noise_on, const SensorNoise& noise,
                         std::uint64_t world_seed)
    : ankle_stiffness_(m.ankle_stiffness),
      ankle_travel_(m.ankle_travel),
      noise_on_(noise_on),
      noise_(noise),
      rng_(mix_seed(world_seed, 0x5e750125ULL)) {
  if (noise_on_) draw_biases();
}

void SensorModel::draw_biases() {
  const SensorNoise& n = noise_;
  auto draw = [this](double sigma) { return sigma * rng_.gaussian(); };
  auto bias = [this](int node, SensorChannel c) -> ChannelValues& {
    return bias_[static_cast<std::size_t>(node)][static_cast<std::size_t>(c)];
  };
  for (int node = 0; node < model::kNumLegs; ++node) {
    for (std::size_t j = 0; j < 3; ++j) {
      bias(node, SensorChannel::joint_angle)[j] =
          draw(j == 2 ? n.extension.bias_sigma : n.joint_angle.bias_sigma);
      bias(node, SensorChannel::joint_velocity)[j] =
          draw(j == 2 ? n.extension_velocity.bias_sigma : n.joint_velocity.bias_sigma);
    }
    bias(node, SensorChannel::load)[0] = draw(n.load.bias_sigma);
    bias(node, SensorChannel::horizontal_force)[0] = draw(n.horizontal_force.bias_sigma);
    bias(node, SensorChannel::ankle)[0] = draw(n.ankle.bias_sigma);
  }
  bias(kBodySlot, SensorChannel::inclinometer)[0] = draw(n.inclinometer.bias_sigma);
  bias(kBodySlot, SensorChannel::inclinometer)[1] = draw(n.inclinometer.bias_sigma);
  bias(kBodySlot, SensorChannel::spine)[0] = draw(n.spine.bias_sigma);
  bias(kBodySlot, SensorChannel::spine)[1] = draw(n.spine.bias_sigma);
}

double SensorModel::read(int node, SensorChannel channel, std::size_t k, double raw,
                         const NoiseSpec& spec, double lsb) noexcept {
  double v = raw;
  if (noise_on_) {
    v += bias_[static_cast<std::size_t>(node)][static_cast<std::size_t>(channel)][k];
    if (spec.sigma > 0.0) v += spec.sigma * rng_.gaussian();
  }
  const ChannelFault& f = fault(node, channel);
  switch (f.kind[k]) {
    case SensorFaultKind::stuck: v = f.stuck[k]; break;
    case SensorFaultKind::dead: v = 0.0; break;
    case SensorFaultKind::bias: v += f.value[k]; break;
    case SensorFaultKind::noise: v += f.value[k] * rng_.gaussian(); break;
    case SensorFaultKind::clear: break;
  }
  return quantize(v, lsb);
}

void SensorModel::sample(const std::array<LegReading, model::kNumLegs>& legs,
                         const BodyReading& body) noexcept {
  const SensorNoise& n = noise_;
  for (int leg = 0; leg < model::kNumLegs; ++leg) {
    const auto li = static_cast<std::size_t>(leg);
    const LegReading& r = legs[li];
    LegSensors& out = legs_[li];
    for (std::size_t j = 0; j < 3; ++j) {
      out.angle[j] = read(leg, SensorChannel::joint_angle, j, r.angle[j],
                          j == 2 ? n.extension : n.joint_angle, joint_angle_lsb(j));
      out.velocity[j] =
          read(leg, SensorChannel::joint_velocity, j, r.velocity[j],
               j == 2 ? n.extension_velocity : n.joint_velocity, joint_velocity_lsb(j));
    }
    out.load = read(leg, SensorChannel::load, 0, r.load, n.load, scale::kForce);
    out.horizontal_force = read(leg, SensorChannel::horizontal_force, 0, r.horizontal_force,
                                n.horizontal_force, scale::kForce);
    // The ankle pad is a spring: compression = normal load / stiffness, up to its travel.
    const double ankle = std::clamp(r.foot_normal / ankle_stiffness_, 0.0, ankle_travel_);
    out.ankle = read(leg, SensorChannel::ankle, 0, ankle, n.ankle, scale::kAnkle);
    out.contact = r.touching;
  }
  body_.pitch =
      read(kBodySlot, SensorChannel::inclinometer, 0, body.pitch, n.inclinometer, scale::kAngle);
  body_.roll =
      read(kBodySlot, SensorChannel::inclinometer, 1, body.roll, n.inclinometer, scale::kAngle);
  body_.spine = read(kBodySlot, SensorChannel::spine, 0, body.spine, n.spine, scale::kAngle);
  body_.spine_velocity = read(kBodySlot, SensorChannel::spine, 1, body.spine_velocity, n.spine,
                              scale::kAngularVelocity);
}

SensorModel::ChannelValues SensorModel::current_reading(int node,
                                                        SensorChannel channel) const noexcept {
  if (node == kBodySlot) {
    if (channel == SensorChannel::inclinometer) return {body_.pitch, body_.roll, 0.0};
    return {body_.spine, body_.spine_velocity, 0.0};
  }
  const LegSensors& s = legs_[static_cast<std::size_t>(node)];
  switch (channel) {
    case SensorChannel::joint_angle: return {s.angle.lift, s.angle.swing, s.angle.extension};
    case SensorChannel::joint_velocity:
      return {s.velocity.lift, s.velocity.swing, s.velocity.extension};
    case SensorChannel::load: return {s.load, 0.0, 0.0};
    case SensorChannel::horizontal_force: return {s.horizontal_force, 0.0, 0.0};
    default: return {s.ankle, 0.0, 0.0};
  }
}

bool SensorModel::set_fault(int node, SensorChannel channel, SensorFaultKind kind, double value,
                            int element) noexcept {
  if (!channel_on_node(channel, node)) return false;
  // One reading of a leg's joint channel (a pot, a tachometer), or all of them.
  const bool per_joint =
      channel == SensorChannel::joint_angle || channel == SensorChannel::joint_velocity;
  if (element != -1 && !(per_joint && element >= 0 && element < 3)) return false;
  if ((kind == SensorFaultKind::bias || kind == SensorFaultKind::noise) && !std::isfinite(value))
    return false;
  if (kind == SensorFaultKind::stuck && std::isinf(value)) return false;
  for (std::size_t ch = 0; ch < kNumChannels; ++ch) {
    const auto c = static_cast<SensorChannel>(ch);
    if (channel != SensorChannel::all && channel != c) continue;
    if (!channel_on_node(c, node)) continue;
    ChannelFault& f = fault(node, c);
    const ChannelValues now = current_reading(node, c);
    for (std::size_t k = 0; k < f.kind.size(); ++k) {
      if (element >= 0 && k != static_cast<std::size_t>(element)) continue;
      f.kind[k] = kind;
      f.value[k] = value;
      if (kind == SensorFaultKind::stuck) f.stuck[k] = std::isnan(value) ? now[k] : value;
    }
  }
  return true;
}

}  // namespace hannibal::physics
