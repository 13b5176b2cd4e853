// The physics WORLD: Hannibal (a 19-DOF Bullet btMultiBody built from model::RobotModel)
// on the scenario's terrain, the satellite servos of the seven nodes, sensor synthesis,
// fault hooks and telemetry. No DDS here: the physics server's main drives one World by
// calling set_*_command() for the commands of a tick, step_tick(), then reading
// leg_sensors()/body_sensors()/telemetry(). Bullet stays behind the pimpl.
//
// Time: step_tick(T) runs the servos at the control tick T (the satellites' 100 Hz) and
// integrates T/step physics steps (PhysicsConfig::step_ms, 500 Hz by default). Within a
// tick each servo moves its setpoint towards the commanded target at no more than the
// commanded velocity (per physics step), and its motor (a btMultiBodyJointMotor) drives
// the joint to the setpoint with at most the commanded force, never faster than the
// commanded velocity.
//
// Determinism: one World is single-threaded and uses its own seeded generator, so the
// same model, config, terrain, seed and call sequence give bit-identical results.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/sensors.hpp"
#include "hannibal/physics_server/terrain.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::physics {

// A leg satellite's command: per joint (lift, swing, extension) the target position and
// the velocity and force limits the servo may use to get there.
struct LegCommand {
  model::LegJoints target;        // rad, rad, m; inside the model's joint ranges
  model::LegJoints max_velocity;  // rad/s, rad/s, m/s; in (0, model max_velocity]
  model::LegJoints max_force;     // N·m, N·m, N;     in [0, model max_force]
};

// The body satellite's command: the spine.
struct BodyCommand {
  double spine_target = 0.0;  // rad, inside model.spine
  double max_velocity = 0.0;  // rad/s, in (0, model.spine.max_velocity]
  double max_force = 0.0;     // N·m, in [0, model.spine.max_force]
};

// A command that holds `target` with the model's full velocity and force limits.
LegCommand full_power_command(const model::RobotModel& m, const model::LegJoints& target);
BodyCommand full_power_body_command(const model::RobotModel& m, double spine_target);

enum class CommandStatus {
  accepted,
  bad_node,      // leg index outside 0..5
  not_finite,    // a NaN or infinite value
  out_of_range,  // a target outside the joint range, or a limit outside its bounds
};
std::string_view to_string(CommandStatus s) noexcept;

enum class TickStatus {
  stepped,
  invalid_tick,  // the tick length is not a finite positive number of seconds
};

struct CommandCounters {
  std::uint64_t accepted = 0;
  std::uint64_t bad_node = 0;
  std::uint64_t not_finite = 0;
  std::uint64_t out_of_range = 0;
  std::uint64_t rejected() const noexcept { return bad_node + not_finite + out_of_range; }
};

// Ground truth for the run directory, one row per tick (docs/contracts.md §6.4).
struct Telemetry {
  double t = 0.0;                                   // sim time, s
  double x = 0.0, y = 0.0, z = 0.0;                 // body centre, world frame, m
  double roll = 0.0, pitch = 0.0, yaw = 0.0;        // body, rad (ZYX Euler, REP 103)
  std::array<bool, model::kNumLegs> contact{};      // foot touches the terrain
  std::array<model::Vec3, model::kNumLegs> foot{};  // foot sphere centre, world frame, m
  // Measured joint positions (lift, swing, extension: rad, rad, m), as joint_positions().
  std::array<model::LegJoints, model::kNumLegs> joints{};
  double spine = 0.0;  // rad, as spine_angle()
};

struct WorldOptions {
  // Motor position gain: the fraction of the position error a motor asks to remove per
  // millisecond (btMultiBodyJointMotor kp at 1 ms steps; 0.2 is the configuration known to
  // walk). Scaled to the physics step (kp = gain · step / 1 ms, at most 1) so the servo
  // behaves the same at every step size.
  double position_gain = 0.2;
  // Hard joint-range constraints (also what stops a limp joint).
  bool joint_limits = true;
  // Noise levels, used when PhysicsConfig::sensor_noise is on.
  SensorNoise noise;
};

class World {
 public:
  // Builds the terrain and the robot standing at the model's clearance above the ground
  // at the origin, facing +x, every joint holding its standing pose with full power.
  // Throws std::invalid_argument for an invalid model, config or terrain.
  World(const model::RobotModel& model, const scenario::PhysicsConfig& config,
        const std::vector<scenario::TerrainFeature>& terrain, std::uint64_t seed,
        const WorldOptions& options = {});
  ~World();
  World(World&& other) noexcept;
  World& operator=(World&& other) noexcept;
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // --- commands (the latest accepted command of a node stays in force) ---
  CommandStatus set_leg_command(int leg, const LegCommand& cmd) noexcept;
  CommandStatus set_body_command(const BodyCommand& cmd) noexcept;
  const LegCommand& leg_command(int leg) const;  // the one in force
  const BodyCommand& body_command() const noexcept;
  const CommandCounters& command_counters() const noexcept;
  std::uint64_t rejected_commands() const noexcept { return command_counters().rejected(); }

  // --- time ---
  // One control tick of tick_s seconds: the servos, then round(tick_s/step) >= 1 physics
  // steps, then the sensor frames. A tick_s that is not a finite positive number steps
  // nothing and returns invalid_tick.
  TickStatus step_tick(double tick_s = 0.01) noexcept;
  double sim_time() const noexcept;
  std::uint64_t ticks() const noexcept;
  std::uint64_t physics_steps() const noexcept;
  double step_s() const noexcept;
  int substeps_per_tick(double tick_s) const noexcept;

  // --- sensor frames of the last tick (quantised; noise and faults applied) ---
  LegSensors leg_sensors(int leg) const;  // throws std::out_of_range for a bad leg index
  const std::array<LegSensors, model::kNumLegs>& leg_sensor_frames() const noexcept;
  BodySensors body_sensors() const noexcept;
  Telemetry telemetry() const noexcept;

  // --- faults ---
  // Sensor fault on a node's channel (SensorChannel::all = every channel of the node):
  //   stuck: the reading stays at `value`, or at its last reading if value is NaN
  //   noise: adds Gaussian noise of sigma `value`
  //   bias:  adds `value`
  //   dead:  the reading is 0
  //   clear: back to normal
  // `joint`: only that joint's reading of joint_angle or joint_velocity (one pot, one
  // tachometer); nullopt: every reading of the channel.
  // Returns false (and changes nothing) for a bad node, a channel the node lacks, or a
  // joint on another channel.
  bool set_sensor_fault(model::NodeId node, SensorChannel channel, scenario::SensorFaultKind kind,
                        double value = std::numeric_limits<double>::quiet_NaN(),
                        std::optional<scenario::JointId> joint = std::nullopt) noexcept;
  // Joint fault: locked (held where it is, commands ignored), limp (no motor force),
  // clear (back to the command in force). JointId::spine only for the body, lift/swing/
  // extension only for legs; returns false otherwise.
  bool set_joint_fault(model::NodeId node, scenario::JointId joint,
                       scenario::JointFaultKind kind) noexcept;
  // Applies a scenario fault of action sensor or joint (target "L1".."R3" or "body",
  // channel names as sensor_channel_from_string); false if it is not one of those or
  // does not apply.
  bool apply_fault(const scenario::Fault& fault) noexcept;
  // A node declared absent (missed its deadline): its joints hold the last command
  // (PhysicsConfig::AbsentPolicy::hold) or go limp (limp) until it is present again.
  void set_node_absent(model::NodeId node, bool absent) noexcept;
  bool node_absent(model::NodeId node) const noexcept;

  // --- ground truth and queries (not sensors: exact, no noise) ---
  model::LegJoints joint_positions(int leg) const;
  model::LegJoints joint_velocities(int leg) const;
  double spine_angle() const;
  model::Vec3 foot_position(int leg) const;  // foot centre, world frame
  model::Vec3 body_position() const;         // body centre, world frame
  // Height of the body's bottom face centre above the terrain straight below it.
  double body_clearance() const;
  double terrain_height(double x, double y) const noexcept;  // from the terrain boxes
  // Height of the first terrain surface a vertical ray from far above hits at (x, y),
  // asked of Bullet's collision world; nullopt if it hits nothing.
  std::optional<double> raycast_height(double x, double y) const;
  const Terrain& terrain() const noexcept;
  const model::RobotModel& model() const noexcept;
  const scenario::PhysicsConfig& config() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hannibal::physics
