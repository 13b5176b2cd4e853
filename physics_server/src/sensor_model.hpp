// Internal: sensor synthesis. The World measures the exact physical values at the end of a
// tick (a LegReading per leg, a BodyReading); the SensorModel turns them into the frames
// the satellites report: bias and noise (when PhysicsConfig::sensor_noise is on), sensor
// faults, then 16-bit quantisation. No Bullet here.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/sensors.hpp"
#include "hannibal/scenario/scenario.hpp"
#include "rng.hpp"

namespace hannibal::physics {

// One leg's exact values, in the units and frames of LegSensors.
struct LegReading {
  model::LegJoints angle;
  model::LegJoints velocity;
  double load = 0.0;              // N, body +z, averaged over the tick's steps
  double horizontal_force = 0.0;  // N, body +x, averaged over the tick's steps
  double foot_normal = 0.0;       // N, the foot's normal force averaged over the tick's steps
  bool touching = false;          // the foot touches the terrain at the tick's last step
};

// The body's exact values, in the units of BodySensors.
struct BodyReading {
  double pitch = 0.0;
  double roll = 0.0;
  double spine = 0.0;
  double spine_velocity = 0.0;
};

class SensorModel {
 public:
  // Draws the per-sensor biases (when `noise_on`) from the sensors' own generator, seeded
  // from the world seed.
  SensorModel(const model::RobotModel& m, bool noise_on, const SensorNoise& noise,
              std::uint64_t world_seed);

  // The frames of one tick.
  void sample(const std::array<LegReading, model::kNumLegs>& legs,
              const BodyReading& body) noexcept;
  const LegSensors& leg(int leg) const noexcept { return legs_[static_cast<std::size_t>(leg)]; }
  const std::array<LegSensors, model::kNumLegs>& legs() const noexcept { return legs_; }
  const BodySensors& body() const noexcept { return body_; }

  // World::set_sensor_fault: false (and nothing changes) for a bad node, a channel the
  // node lacks, a non-finite bias or noise sigma, an infinite stuck value, or a reading
  // `element` (0..2; -1: every reading of the channel) it does not have.
  bool set_fault(int node, SensorChannel channel, scenario::SensorFaultKind kind, double value,
                 int element = -1) noexcept;

 private:
  // SensorChannel values before `all`: the channels that exist (on some node).
  static constexpr std::size_t kNumChannels = static_cast<std::size_t>(SensorChannel::all);
  // Up to three readings per channel (a leg's three joints, pitch and roll, spine angle
  // and velocity); k indexes them.
  using ChannelValues = std::array<double, 3>;
  // Per reading: a joint channel's pots can fail one by one.
  struct ChannelFault {
    std::array<scenario::SensorFaultKind, 3> kind{scenario::SensorFaultKind::clear,
                                                  scenario::SensorFaultKind::clear,
                                                  scenario::SensorFaultKind::clear};
    ChannelValues value{};
    ChannelValues stuck{};
  };

  void draw_biases();
  // One reading of `raw` on channel reading k of a node: bias and noise, the fault, then
  // quantisation to `lsb`.
  double read(int node, SensorChannel channel, std::size_t k, double raw, const NoiseSpec& spec,
              double lsb) noexcept;
  // The last reported values of a channel, for "stuck at its last reading".
  ChannelValues current_reading(int node, SensorChannel channel) const noexcept;
  ChannelFault& fault(int node, SensorChannel channel) noexcept {
    return faults_[static_cast<std::size_t>(node)][static_cast<std::size_t>(channel)];
  }

  double ankle_stiffness_;
  double ankle_travel_;
  bool noise_on_;
  SensorNoise noise_;
  Rng rng_;
  std::array<std::array<ChannelFault, kNumChannels>, kNumSlots> faults_{};
  std::array<std::array<ChannelValues, kNumChannels>, kNumSlots> bias_{};
  std::array<LegSensors, model::kNumLegs> legs_{};
  BodySensors body_{};
};

}  // namespace hannibal::physics
