// Internal: World::Impl, the state behind the World's pimpl, with the helpers both of its
// files use: world_build.cpp builds the terrain and the multibody; world.cpp steps it
// (servos, contacts, sensor sampling) and is the public API.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include "bullet_parts.hpp"
#include "hannibal/physics_server/world.hpp"
#include "sensor_model.hpp"

namespace hannibal::physics {

using model::kJointsPerLeg;
using model::kNumDof;
using model::kNumLegs;
using model::LegJoints;
using model::Vec3;

// Collision filter groups: the robot touches the terrain only (not itself).
constexpr int kTerrainGroup = 1 << 6;
constexpr int kRobotGroup = 1 << 7;
constexpr int kSpineServo = kNumDof - 1;
constexpr int kFootChild = 0;  // child index of the foot in the extension link's compound
constexpr double kContactDistance = 1e-3;  // m: a foot this close to the terrain touches it
// WorldOptions::position_gain is the fraction of the error removed per this much time.
constexpr double kServoGainStep = 1e-3;  // s

inline btVector3 bt(const Vec3& v) {
  return {v.x, v.y, v.z};
}
inline Vec3 vec(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}

// Multibody links: 0 = spine frame, then per leg 3 links (chain: swing -> lift ->
// extension; the foot is part of the extension link).
constexpr int kLinksPerLeg = 3;
constexpr int kNumLinks = 1 + kNumLegs * kLinksPerLeg;

// Multibody link index of a leg joint.
inline int link_of(int leg, int joint) {
  const int base = 1 + kLinksPerLeg * leg;
  switch (static_cast<model::Joint>(joint)) {
    case model::Joint::swing: return base;
    case model::Joint::lift: return base + 1;
    case model::Joint::extension: return base + 2;
  }
  return base;
}

struct Rpy {
  double roll, pitch, yaw;
};

inline Rpy rpy(const btQuaternion& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  return {std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
          std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0)),
          std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))};
}

enum class ServoMode { normal, locked, limp };

struct Servo {
  int link = 0;
  int node = 0;
  const model::JointLimits* limits = nullptr;
  ServoMotor* motor = nullptr;
  // The joint-range constraint is in the world only while the joint is near an end of
  // its range (or limp): two solver rows per joint are the costliest part of a step.
  btMultiBodyJointLimitConstraint* limit = nullptr;
  bool limit_in_world = false;
  double limit_margin = 0.0;
  double setpoint = 0.0;
  ServoMode fault = ServoMode::normal;
  double locked_at = 0.0;
};

// Per-tick contact accumulators of one leg.
struct LegContact {
  btVector3 force{0, 0, 0};  // world frame, summed over the tick's steps
  double foot_normal = 0.0;  // N, summed over the tick's steps
  bool touching = false;     // during the tick's last step
};

struct World::Impl {
  model::RobotModel model;
  scenario::PhysicsConfig config;
  WorldOptions options;
  Terrain terrain;
  double dt = 0.001;
  double servo_gain = 0.2;  // the motors' kp per physics step: position_gain scaled to dt
  SensorModel sensors;

  std::unique_ptr<btDefaultCollisionConfiguration> collision_config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> terrain_objects;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::vector<std::unique_ptr<btMultiBodyJointLimitConstraint>> limit_constraints;

  std::array<Servo, kNumDof> servos{};
  std::array<LegCommand, kNumLegs> leg_cmd{};
  BodyCommand body_cmd{};
  CommandCounters counters;
  std::array<bool, kNumSlots> absent{};

  std::array<LegContact, kNumLegs> contact{};

  std::uint64_t steps = 0;
  std::uint64_t ticks = 0;

  // world_build.cpp
  Impl(const model::RobotModel& m, const scenario::PhysicsConfig& c,
       const std::vector<scenario::TerrainFeature>& features, std::uint64_t seed,
       const WorldOptions& o);
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  template <class Shape, class... Args>
  Shape* make_shape(Args&&... args) {
    auto s = std::make_unique<Shape>(std::forward<Args>(args)...);
    Shape* raw = s.get();
    shapes.push_back(std::move(s));
    return raw;
  }
  void build_terrain();
  void add_terrain_object(std::unique_ptr<btCollisionObject> obj);
  btMultiBodyLinkCollider* add_collider(int link, btCollisionShape* shape);
  void build_robot();
  // world.cpp: one tick is round(tick/step) steps of update_servos, a Bullet step and
  // accumulate_contacts, then sample_sensors
  void update_servos() noexcept;
  void accumulate_contacts(bool last_step) noexcept;
  void sample_sensors(int substeps) noexcept;
  void step_tick(int substep_count) noexcept;
  // Ground truth of one leg (leg index checked by the caller).
  model::LegJoints joint_positions(int leg) const noexcept;
  model::Vec3 foot_position(int leg) const noexcept;
  int substeps(double tick_s) const noexcept;
};

}  // namespace hannibal::physics
