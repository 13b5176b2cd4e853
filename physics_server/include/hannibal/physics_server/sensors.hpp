// Sensor frames of the physics server: what each leg's and the body's satellite reads,
// quantised to 16 bits like Hannibal's messages (paper §2.4–2.5). Every reported value is
// an int16 count times the LSB of its channel (see `scale`); to_counts() gives the count
// that goes on the wire. Units are SI, frames REP 103 (x forward, y left, z up).
#pragma once

#include <cstdint>
#include <numbers>

#include "hannibal/model/node.hpp"
#include "hannibal/model/robot_model.hpp"
#include "hannibal/model/sensor_scale.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::physics {

// Storage slots of the seven satellites inside physics: legs 0..5 in model order (L1 L2
// L3 R1 R2 R3), the body 6. Slots are not node ids: the API takes model/node.hpp's ids.
inline constexpr int kBodySlot = 6;
inline constexpr int kNumSlots = 7;
// The slot of node id `node`; -1 for anything that is not a node.
constexpr int slot_of(model::NodeId node) noexcept {
  if (node == model::kBodyNode) return kBodySlot;
  return model::is_leg_node(node) ? node - 1 : -1;
}

// LSB of each channel (value per count); the range is ±32768 counts (the grid is the
// wire contract with the controllers, so it lives in the model).
namespace scale = model::sensor_scale;

// Round to the nearest count, saturating at the int16 range; NaN gives 0.
std::int16_t to_counts(double value, double lsb) noexcept;
inline double from_counts(std::int16_t counts, double lsb) noexcept {
  return counts * lsb;
}
inline double quantize(double value, double lsb) noexcept {
  return from_counts(to_counts(value, lsb), lsb);
}
// LSB of a leg joint's position / velocity channel (index 0..2 = lift, swing, extension).
constexpr double joint_angle_lsb(std::size_t joint) noexcept {
  return joint == 2 ? scale::kExtension : scale::kAngle;
}
constexpr double joint_velocity_lsb(std::size_t joint) noexcept {
  return joint == 2 ? scale::kLinearVelocity : scale::kAngularVelocity;
}

// One leg's sensor frame, sampled at the end of a control tick.
struct LegSensors {
  model::LegJoints angle;     // joint potentiometers: lift, swing [rad], extension [m]
  model::LegJoints velocity;  // joint velocities: rad/s, rad/s, m/s
  // Strain gauges: the force the world exerts on the leg (all contacts on the thigh,
  // shank and foot), averaged over the tick's physics steps, in the body frame.
  double load = 0.0;              // N, along body +z (positive = the ground holds the leg up)
  double horizontal_force = 0.0;  // N, along body +x (negative = pushed back, e.g. by an
                                  // obstacle the leg swings into)
  double ankle = 0.0;             // m, ankle pad compression: foot normal load / stiffness,
                                  // clamped to [0, ankle_travel]
  bool contact = false;           // ground truth: the foot touches the terrain (not a
                                  // sensor: never noisy, faulted or quantised)
};

// The body's sensor frame.
struct BodySensors {
  double pitch = 0.0;           // inclinometer, rad (REP 103: positive = nose down)
  double roll = 0.0;            // inclinometer, rad (positive = left side up)
  double spine = 0.0;           // spine potentiometer, rad
  double spine_velocity = 0.0;  // rad/s
};

// Sensor channels, for faults: one declaration, the scenario's (a sensor fault names its
// channel there).
using scenario::sensor_channel_from_string;
using scenario::SensorChannel;
using scenario::to_string;
// Whether the channel exists on a node (legs: joint_angle .. ankle; body: inclinometer and
// spine; "all" everywhere); false for a bad node.
bool channel_on_node(SensorChannel c, int node) noexcept;

// Gaussian noise per reading (sigma) and a constant bias per sensor drawn once at start
// from N(0, bias_sigma). Used only when PhysicsConfig::sensor_noise is on.
struct NoiseSpec {
  double sigma = 0.0;
  double bias_sigma = 0.0;
};
struct SensorNoise {
  NoiseSpec joint_angle{0.002, 0.001};       // rad
  NoiseSpec extension{1e-4, 5e-5};           // m
  NoiseSpec joint_velocity{0.02, 0.0};       // rad/s
  NoiseSpec extension_velocity{0.002, 0.0};  // m/s
  NoiseSpec load{0.1, 0.1};                  // N
  NoiseSpec horizontal_force{0.1, 0.05};     // N
  NoiseSpec ankle{2e-5, 1e-5};               // m
  NoiseSpec inclinometer{0.002, 0.003};      // rad
  NoiseSpec spine{0.002, 0.001};             // rad (and /s for its velocity)
};

}  // namespace hannibal::physics
