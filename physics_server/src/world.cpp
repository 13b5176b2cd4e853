#include "hannibal/physics_server/world.hpp"

#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hannibal/model/kinematics.hpp"
#include "rng.hpp"

namespace hannibal::physics {

using model::kJointsPerLeg;
using model::kNumDof;
using model::kNumLegs;
using model::LegJoints;
using model::Vec3;
using scenario::JointFaultKind;
using scenario::JointId;
using scenario::SensorFaultKind;

LegCommand full_power_command(const model::RobotModel& m, const LegJoints& target) {
  return {target,
          {m.lift.max_velocity, m.swing.max_velocity, m.extension.max_velocity},
          {m.lift.max_force, m.swing.max_force, m.extension.max_force}};
}

BodyCommand full_power_body_command(const model::RobotModel& m, double spine_target) {
  return {spine_target, m.spine.max_velocity, m.spine.max_force};
}

std::string_view to_string(CommandStatus s) noexcept {
  switch (s) {
    case CommandStatus::accepted: return "accepted";
    case CommandStatus::bad_node: return "bad_node";
    case CommandStatus::not_finite: return "not_finite";
    case CommandStatus::out_of_range: return "out_of_range";
  }
  return "?";
}

std::optional<int> node_from_target(std::string_view target) noexcept {
  if (target == "body") return kBodyNode;
  if (target.substr(0, 4) == "leg_") target.remove_prefix(4);
  return model::leg_from_name(target);
}

namespace {

// Collision filter groups: the robot touches the terrain only (not itself).
constexpr int kTerrainGroup = 1 << 6;
constexpr int kRobotGroup = 1 << 7;
constexpr int kNumChannels = 7;  // SensorChannel values before `all`
constexpr int kSpineServo = kNumDof - 1;
constexpr double kContactDistance = 1e-3;  // m: a foot this close to the terrain touches it
constexpr double kMinInertia = 1e-6;       // kg·m², keeps tiny links well conditioned
constexpr double kLimitMarginAngular = 0.05;  // rad: range constraint active this close to an end
constexpr double kLimitMarginLinear = 0.005;  // m

btVector3 bt(const Vec3& v) { return {v.x, v.y, v.z}; }
Vec3 vec(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

btVector3 box_inertia(double m, double lx, double ly, double lz) {
  return {std::max(kMinInertia, m * (ly * ly + lz * lz) / 12.0),
          std::max(kMinInertia, m * (lx * lx + lz * lz) / 12.0),
          std::max(kMinInertia, m * (lx * lx + ly * ly) / 12.0)};
}

// A slender rod along local y.
btVector3 rod_inertia_y(double m, double length, double radius) {
  const double across = m * (3.0 * radius * radius + length * length) / 12.0;
  return {std::max(kMinInertia, across), std::max(kMinInertia, 0.5 * m * radius * radius),
          std::max(kMinInertia, across)};
}

// Multibody links: 0 = spine frame, then per leg 3 links (chain: swing -> lift ->
// extension; the foot is part of the extension link).
constexpr int kLinksPerLeg = 3;
constexpr int kNumLinks = 1 + kNumLegs * kLinksPerLeg;

// Multibody link index of a leg joint.
int link_of(int leg, int joint) {
  const int base = 1 + kLinksPerLeg * leg;
  switch (static_cast<model::Joint>(joint)) {
    case model::Joint::swing: return base;
    case model::Joint::lift: return base + 1;
    case model::Joint::extension: return base + 2;
  }
  return base;
}

// A sphere whose bounding box is padded. The foot is a child of the extension link's
// compound shape, and Bullet drops a compound child's contact manifold as soon as the
// child's bounding box stops touching the other object's, which with a tight box happens
// whenever a loaded foot rises by a micron: contacts would flicker and lose their warm
// start. The padding keeps the manifold (and so a steady contact) alive.
class PaddedSphere : public btSphereShape {
 public:
  PaddedSphere(btScalar radius, btScalar pad) : btSphereShape(radius), pad_(pad) {}
  void getAabb(const btTransform& t, btVector3& aabb_min, btVector3& aabb_max) const override {
    btSphereShape::getAabb(t, aabb_min, aabb_max);
    aabb_min -= btVector3(pad_, pad_, pad_);
    aabb_max += btVector3(pad_, pad_, pad_);
  }

 private:
  btScalar pad_;
};
constexpr int kFootChild = 0;  // child index of the foot in the extension link's compound

// A joint servo motor: Bullet's btMultiBodyJointMotor law (velocity target
// kp·(setpoint − q)/dt, clamped to ±max velocity, impulse clamped to ±max force·dt), but
// as a constraint between the link and the fixed world instead of between the multibody
// and itself. The joint Jacobian lives entirely on side A, so this saves the second,
// all-zero, articulated-body solve per row that btMultiBodyJointMotor spends on side B:
// the motors are the largest part of a step.
class ServoMotor : public btMultiBodyConstraint {
 public:
  ServoMotor(btMultiBody* body, int link, btScalar max_impulse)
      : btMultiBodyConstraint(body, nullptr, link, -1, 1, true, MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR) {
    m_maxAppliedImpulse = max_impulse;
  }

  void set(btScalar setpoint, btScalar kp, btScalar max_velocity, btScalar max_impulse) {
    setpoint_ = setpoint;
    kp_ = kp;
    max_velocity_ = max_velocity;
    m_maxAppliedImpulse = max_impulse;
  }
  btScalar applied_impulse() const { return m_data.size() > 0 ? m_data[0] : 0.0; }

  void finalizeMultiDof() override {
    allocateJacobiansMultiDof();
    jacobianA(0)[6 + m_bodyA->getLink(m_linkA).m_dofOffset] = 1;
    m_numDofsFinalized = m_jacSizeBoth;
  }

  int getIslandIdA() const override {
    const btMultiBodyLinkCollider* col = m_bodyA->getLink(m_linkA).m_collider;
    if (col == nullptr) col = m_bodyA->getBaseCollider();
    return col != nullptr ? col->getIslandTag() : -1;
  }
  int getIslandIdB() const override { return getIslandIdA(); }

  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
    if (m_numDofsFinalized != m_jacSizeBoth || m_maxAppliedImpulse == 0.0) return;
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    row.m_orgConstraint = this;
    row.m_orgDofIndex = 0;
    row.m_solverBodyIdA = data.m_fixedBodyId;
    row.m_solverBodyIdB = data.m_fixedBodyId;
    row.m_relpos1CrossNormal.setZero();
    row.m_contactNormal1.setZero();
    row.m_relpos2CrossNormal.setZero();
    row.m_contactNormal2.setZero();
    row.m_angularComponentA.setZero();
    row.m_angularComponentB.setZero();
    const btScalar q = m_bodyA->getJointPos(m_linkA);
    const btScalar rhs = btClamped(kp_ * (setpoint_ - q) / info.m_timeStep, -max_velocity_, max_velocity_);
    const btVector3 zero(0, 0, 0);
    fillMultiBodyConstraint(row, data, jacobianA(0), nullptr, zero, zero, zero, zero, 0.0, info,
                            -m_maxAppliedImpulse, m_maxAppliedImpulse, false, 1, false, rhs);
  }

  void debugDraw(btIDebugDraw* /*drawer*/) override {}

 private:
  btScalar setpoint_ = 0.0;
  btScalar kp_ = 0.2;
  btScalar max_velocity_ = 1.0;
};

struct Rpy {
  double roll, pitch, yaw;
};

Rpy rpy(const btQuaternion& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  return {std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
          std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0)),
          std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))};
}

bool finite(const LegJoints& j) {
  return std::isfinite(j.lift) && std::isfinite(j.swing) && std::isfinite(j.extension);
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

struct ChannelFault {
  SensorFaultKind kind = SensorFaultKind::clear;
  double value = 0.0;
  std::array<double, 3> stuck{};
};

// Per-tick contact accumulators of one leg.
struct LegContact {
  btVector3 force{0, 0, 0};  // world frame, summed over the tick's steps
  double foot_normal = 0.0;  // N, summed over the tick's steps
  bool touching = false;     // during the tick's last step
};

}  // namespace

struct World::Impl {
  model::RobotModel model;
  scenario::PhysicsConfig config;
  WorldOptions options;
  Terrain terrain;
  double dt = 0.001;
  Rng rng;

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
  std::array<bool, kNumNodes> absent{};

  std::array<LegContact, kNumLegs> contact{};
  std::array<LegSensors, kNumLegs> leg_sensors{};
  BodySensors body_sensors{};
  std::array<std::array<ChannelFault, kNumChannels>, kNumNodes> faults{};
  std::array<std::array<std::array<double, 3>, kNumChannels>, kNumNodes> bias{};

  std::uint64_t steps = 0;
  std::uint64_t ticks = 0;

  Impl(const model::RobotModel& m, const scenario::PhysicsConfig& c,
       const std::vector<scenario::TerrainFeature>& features, std::uint64_t seed,
       const WorldOptions& o)
      : model(m),
        config(c),
        options(o),
        terrain(features, seed),
        dt(config.step_ms / 1000.0),
        rng(mix_seed(seed, 0x5e750125ULL)) {
    collision_config = std::make_unique<btDefaultCollisionConfiguration>();
    dispatcher = std::make_unique<btCollisionDispatcher>(collision_config.get());
    broadphase = std::make_unique<btDbvtBroadphase>();
    solver = std::make_unique<btMultiBodyConstraintSolver>();
    world = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher.get(), broadphase.get(), solver.get(),
                                                       collision_config.get());
    world->setGravity(btVector3(0, 0, -model.gravity));
    btContactSolverInfo& info = world->getSolverInfo();
    info.m_numIterations = config.solver_iterations;
    info.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS;
    build_terrain();
    build_robot();
    init_noise();
    synthesize_sensors(1);
  }

  ~Impl() {
    for (auto& c : constraints) world->removeMultiBodyConstraint(c.get());
    for (Servo& sv : servos) {
      if (sv.limit_in_world) world->removeMultiBodyConstraint(sv.limit);
    }
    for (auto& c : colliders) world->removeCollisionObject(c.get());
    if (body) world->removeMultiBody(body.get());
    for (auto& o : terrain_objects) world->removeCollisionObject(o.get());
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  template <class Shape, class... Args>
  Shape* make_shape(Args&&... args) {
    auto s = std::make_unique<Shape>(std::forward<Args>(args)...);
    Shape* raw = s.get();
    shapes.push_back(std::move(s));
    return raw;
  }

  void build_terrain() {
    const bool plane = terrain.flat_ground();
    for (const TerrainBox& b : terrain.boxes()) {
      auto obj = std::make_unique<btCollisionObject>();
      if (plane && b.feature < 0) {
        obj->setCollisionShape(make_shape<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
        obj->setWorldTransform(btTransform::getIdentity());
      } else {
        auto* shape = make_shape<btBoxShape>(bt(b.half_extents));
        const double smallest = std::min({b.half_extents.x, b.half_extents.y, b.half_extents.z});
        shape->setMargin(std::min(0.004, 0.25 * smallest));
        const btQuaternion rot =
            btQuaternion(btVector3(0, 0, 1), b.yaw) * btQuaternion(btVector3(0, 1, 0), -b.pitch);
        obj->setCollisionShape(shape);
        obj->setWorldTransform(btTransform(rot, bt(b.center)));
      }
      obj->setFriction(1.0);
      obj->setRestitution(0.0);
      world->addCollisionObject(obj.get(), kTerrainGroup, kRobotGroup);
      terrain_objects.push_back(std::move(obj));
    }
  }

  btMultiBodyLinkCollider* add_collider(int link, btCollisionShape* shape) {
    auto col = std::make_unique<btMultiBodyLinkCollider>(body.get(), link);
    col->setCollisionShape(shape);
    col->setFriction(config.friction);
    col->setRestitution(0.0);
    col->setActivationState(DISABLE_DEACTIVATION);
    world->addCollisionObject(col.get(), kRobotGroup, kTerrainGroup);
    if (link < 0) {
      body->setBaseCollider(col.get());
    } else {
      body->getLink(link).m_collider = col.get();
    }
    btMultiBodyLinkCollider* raw = col.get();
    colliders.push_back(std::move(col));
    return raw;
  }

  void build_robot() {
    const model::RobotModel& m = model;
    body = std::make_unique<btMultiBody>(kNumLinks, m.body_mass,
                                         box_inertia(m.body_mass, m.body_length, m.body_width, m.body_height),
                                         false, false);
    const double z0 = terrain.height(0.0, 0.0) + m.body_center_height(m.clearance);
    body->setBaseWorldTransform(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, z0)));
    const btQuaternion id = btQuaternion::getIdentity();
    const btVector3 zero(0, 0, 0);
    // Spine frame: revolute about +y through the body centre.
    body->setupRevolute(0, m.spine_frame_mass,
                        box_inertia(m.spine_frame_mass, 0.8 * m.body_length, 0.8 * m.body_width, 0.02),
                        -1, id, btVector3(0, 1, 0), zero, zero, true);
    const double com_back = m.shank_com_from_foot;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double s = model::side_sign(leg);
      const int swing = link_of(leg, 1);
      const int lift = link_of(leg, 0);
      const int ext = link_of(leg, 2);
      body->setupRevolute(swing, m.hip_mass, box_inertia(m.hip_mass, 0.02, 0.02, 0.02), 0, id,
                          btVector3(0, 0, -s), bt(m.hip_position(leg)), zero, true);
      body->setupRevolute(lift, m.thigh_mass, rod_inertia_y(m.thigh_mass, m.thigh_length, m.thigh_radius),
                          swing, id, btVector3(s, 0, 0), zero, btVector3(0, s * m.thigh_length / 2.0, 0),
                          true);
      body->setupPrismatic(ext, m.shank_mass + m.foot_mass,
                           rod_inertia_y(m.shank_mass + m.foot_mass, m.shank_length + m.foot_diameter, m.shank_radius),
                           lift, id, btVector3(0, s, 0), btVector3(0, -s * m.thigh_length / 2.0, 0),
                           btVector3(0, -s * com_back, 0), true);
    }
    body->finalizeMultiDof();
    body->setHasSelfCollision(false);
    body->setCanSleep(false);
    world->addMultiBody(body.get(), kRobotGroup, kTerrainGroup);

    // Colliders: body box; hip yoke sphere; thigh capsule; shank capsule + foot sphere.
    // Every link needs one: Bullet solves a link's motor only if the link (or its
    // parent) has a collider, which gives the constraint its simulation island.
    add_collider(-1, make_shape<btBoxShape>(btVector3(m.body_length / 2, m.body_width / 2, m.body_height / 2)));
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double s = model::side_sign(leg);
      add_collider(link_of(leg, 1), make_shape<btSphereShape>(m.thigh_radius));
      add_collider(link_of(leg, 0),
                   make_shape<btCapsuleShape>(m.thigh_radius, m.thigh_length - 2.0 * m.thigh_radius));
      // Extension link: the foot sphere (child 0) at its end and the shank capsule
      // (child 1) spanning foot_radius .. foot_radius + shank_length above the foot.
      auto* compound = make_shape<btCompoundShape>(false, 2);
      auto* foot = make_shape<PaddedSphere>(m.foot_radius(), 0.01);
      auto* shank = make_shape<btCapsuleShape>(m.shank_radius, m.shank_length - 2.0 * m.shank_radius);
      compound->addChildShape(btTransform(id, btVector3(0, s * com_back, 0)), foot);
      compound->addChildShape(
          btTransform(id, btVector3(0, s * (com_back - m.foot_radius() - m.shank_length / 2.0), 0)), shank);
      add_collider(link_of(leg, 2), compound);
    }

    // Standing pose.
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const LegJoints q = model::standing_joints(m, leg);
      for (int j = 0; j < kJointsPerLeg; ++j) body->setJointPos(link_of(leg, j), q[static_cast<std::size_t>(j)]);
      leg_cmd[static_cast<std::size_t>(leg)] = full_power_command(m, q);
    }
    body->setJointPos(0, 0.0);
    body_cmd = full_power_body_command(m, 0.0);
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    body->forwardKinematics(scratch_q, scratch_m);
    body->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);

    // Servos: one motor per joint, plus the joint ranges.
    for (int i = 0; i < kNumDof; ++i) {
      Servo& sv = servos[static_cast<std::size_t>(i)];
      if (i == kSpineServo) {
        sv.link = 0;
        sv.node = kBodyNode;
        sv.limits = &model.spine;
      } else {
        sv.link = link_of(i / 3, i % 3);
        sv.node = i / 3;
        sv.limits = &model.limits(static_cast<std::size_t>(i % 3));
      }
      sv.setpoint = body->getJointPos(sv.link);
      auto motor = std::make_unique<ServoMotor>(body.get(), sv.link, sv.limits->max_force * dt);
      motor->set(sv.setpoint, options.position_gain, sv.limits->max_velocity, sv.limits->max_force * dt);
      sv.motor = motor.get();
      world->addMultiBodyConstraint(motor.get());
      constraints.push_back(std::move(motor));
      if (options.joint_limits) {
        auto lim = std::make_unique<btMultiBodyJointLimitConstraint>(body.get(), sv.link, sv.limits->min,
                                                                     sv.limits->max);
        sv.limit = lim.get();
        sv.limit_margin = i % 3 == 2 && i != kSpineServo ? kLimitMarginLinear : kLimitMarginAngular;
        limit_constraints.push_back(std::move(lim));
      }
    }
  }

  void init_noise() {
    if (!config.sensor_noise) return;
    const SensorNoise& n = options.noise;
    auto draw = [this](double sigma) { return sigma * rng.gaussian(); };
    for (int node = 0; node < kNumLegs; ++node) {
      auto& b = bias[static_cast<std::size_t>(node)];
      for (std::size_t j = 0; j < 3; ++j) {
        b[0][j] = draw(j == 2 ? n.extension.bias_sigma : n.joint_angle.bias_sigma);
        b[1][j] = draw(j == 2 ? n.extension_velocity.bias_sigma : n.joint_velocity.bias_sigma);
      }
      b[2][0] = draw(n.load.bias_sigma);
      b[3][0] = draw(n.horizontal_force.bias_sigma);
      b[4][0] = draw(n.ankle.bias_sigma);
    }
    auto& bb = bias[kBodyNode];
    bb[5][0] = draw(n.inclinometer.bias_sigma);
    bb[5][1] = draw(n.inclinometer.bias_sigma);
    bb[6][0] = draw(n.spine.bias_sigma);
    bb[6][1] = draw(n.spine.bias_sigma);
  }

  // --- servo ---

  void update_servos() {
    const bool limp_absent = config.absent_policy == scenario::PhysicsConfig::AbsentPolicy::limp;
    for (int i = 0; i < kNumDof; ++i) {
      Servo& sv = servos[static_cast<std::size_t>(i)];
      const model::JointLimits& lim = *sv.limits;
      const bool limp = sv.fault == ServoMode::limp || (limp_absent && absent[static_cast<std::size_t>(sv.node)]);
      if (sv.limit != nullptr) {
        const double q = body->getJointPos(sv.link);
        const bool need = limp || q < lim.min + sv.limit_margin || q > lim.max - sv.limit_margin;
        if (need != sv.limit_in_world) {
          if (need) {
            world->addMultiBodyConstraint(sv.limit);
          } else {
            world->removeMultiBodyConstraint(sv.limit);
          }
          sv.limit_in_world = need;
        }
      }
      if (limp) {
        sv.motor->set(sv.setpoint, options.position_gain, lim.max_velocity, 0.0);
        sv.setpoint = std::clamp(body->getJointPos(sv.link), lim.min, lim.max);
        continue;
      }
      double target, vmax, fmax;
      if (sv.fault == ServoMode::locked) {
        target = sv.locked_at;
        vmax = lim.max_velocity;
        fmax = lim.max_force;
      } else if (i == kSpineServo) {
        target = body_cmd.spine_target;
        vmax = body_cmd.max_velocity;
        fmax = body_cmd.max_force;
      } else {
        const LegCommand& c = leg_cmd[static_cast<std::size_t>(i / 3)];
        const auto j = static_cast<std::size_t>(i % 3);
        target = c.target[j];
        vmax = c.max_velocity[j];
        fmax = c.max_force[j];
      }
      const double max_step = vmax * dt;
      sv.setpoint += std::clamp(target - sv.setpoint, -max_step, max_step);
      sv.motor->set(sv.setpoint, options.position_gain, vmax, fmax * dt);
    }
  }

  // --- contacts ---

  void accumulate_contacts(bool last_step) {
    if (last_step) {
      for (auto& c : contact) c.touching = false;
    }
    const int n = dispatcher->getNumManifolds();
    for (int i = 0; i < n; ++i) {
      btPersistentManifold* mf = dispatcher->getManifoldByIndexInternal(i);
      const auto* col0 = btMultiBodyLinkCollider::upcast(mf->getBody0());
      const auto* col1 = btMultiBodyLinkCollider::upcast(mf->getBody1());
      const btMultiBodyLinkCollider* ours = nullptr;
      double sign = 1.0;
      if (col0 != nullptr && col0->m_multiBody == body.get()) {
        ours = col0;
      } else if (col1 != nullptr && col1->m_multiBody == body.get()) {
        ours = col1;
        sign = -1.0;
      }
      if (ours == nullptr || ours->m_link < 1) continue;  // the body box has no strain gauge
      const int leg = (ours->m_link - 1) / kLinksPerLeg;
      const bool ext_link = ours->m_link == link_of(leg, 2);
      LegContact& lc = contact[static_cast<std::size_t>(leg)];
      for (int k = 0; k < mf->getNumContacts(); ++k) {
        const btManifoldPoint& pt = mf->getContactPoint(k);
        const bool on_foot = ext_link && (sign > 0 ? pt.m_index0 : pt.m_index1) == kFootChild;
        const btVector3 impulse = pt.m_normalWorldOnB * pt.m_appliedImpulse +
                                  pt.m_lateralFrictionDir1 * pt.m_appliedImpulseLateral1 +
                                  pt.m_lateralFrictionDir2 * pt.m_appliedImpulseLateral2;
        lc.force += impulse * (sign / dt);
        if (!on_foot) continue;
        lc.foot_normal += pt.m_appliedImpulse / dt;
        if (last_step && pt.getDistance() <= kContactDistance) lc.touching = true;
      }
    }
  }

  // --- sensors ---

  double read(int node, int channel, std::size_t k, double raw, const NoiseSpec& spec, double lsb) {
    double v = raw;
    if (config.sensor_noise) {
      v += bias[static_cast<std::size_t>(node)][static_cast<std::size_t>(channel)][k];
      if (spec.sigma > 0.0) v += spec.sigma * rng.gaussian();
    }
    const ChannelFault& f = faults[static_cast<std::size_t>(node)][static_cast<std::size_t>(channel)];
    switch (f.kind) {
      case SensorFaultKind::stuck: v = f.stuck[k]; break;
      case SensorFaultKind::dead: v = 0.0; break;
      case SensorFaultKind::bias: v += f.value; break;
      case SensorFaultKind::noise: v += f.value * rng.gaussian(); break;
      case SensorFaultKind::clear: break;
    }
    return quantize(v, lsb);
  }

  void synthesize_sensors(int substeps) {
    const SensorNoise& n = options.noise;
    const btMatrix3x3 to_body = body->getBaseWorldTransform().getBasis().transpose();
    const double inv_n = 1.0 / substeps;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const auto li = static_cast<std::size_t>(leg);
      LegSensors& out = leg_sensors[li];
      const LegContact& lc = contact[li];
      for (std::size_t j = 0; j < 3; ++j) {
        const int link = link_of(leg, static_cast<int>(j));
        out.angle[j] = read(leg, 0, j, body->getJointPos(link), j == 2 ? n.extension : n.joint_angle,
                            joint_angle_lsb(j));
        out.velocity[j] = read(leg, 1, j, body->getJointVel(link),
                               j == 2 ? n.extension_velocity : n.joint_velocity, joint_velocity_lsb(j));
      }
      const btVector3 f = to_body * (lc.force * inv_n);
      out.load = read(leg, 2, 0, f.z(), n.load, scale::kForce);
      out.horizontal_force = read(leg, 3, 0, f.x(), n.horizontal_force, scale::kForce);
      const double ankle =
          std::clamp(lc.foot_normal * inv_n / model.ankle_stiffness, 0.0, model.ankle_travel);
      out.ankle = read(leg, 4, 0, ankle, n.ankle, scale::kAnkle);
      out.contact = lc.touching;
    }
    const Rpy r = rpy(body->getBaseWorldTransform().getRotation());
    body_sensors.pitch = read(kBodyNode, 5, 0, r.pitch, n.inclinometer, scale::kAngle);
    body_sensors.roll = read(kBodyNode, 5, 1, r.roll, n.inclinometer, scale::kAngle);
    body_sensors.spine = read(kBodyNode, 6, 0, body->getJointPos(0), n.spine, scale::kAngle);
    body_sensors.spine_velocity = read(kBodyNode, 6, 1, body->getJointVel(0), n.spine, scale::kAngularVelocity);
  }

  // The current (last reported) values of a channel, for "stuck at its last reading".
  std::array<double, 3> current_reading(int node, int channel) const {
    if (node == kBodyNode) {
      if (channel == 5) return {body_sensors.pitch, body_sensors.roll, 0.0};
      return {body_sensors.spine, body_sensors.spine_velocity, 0.0};
    }
    const LegSensors& s = leg_sensors[static_cast<std::size_t>(node)];
    switch (channel) {
      case 0: return {s.angle.lift, s.angle.swing, s.angle.extension};
      case 1: return {s.velocity.lift, s.velocity.swing, s.velocity.extension};
      case 2: return {s.load, 0.0, 0.0};
      case 3: return {s.horizontal_force, 0.0, 0.0};
      default: return {s.ankle, 0.0, 0.0};
    }
  }

  void step_tick(double tick_s) {
    if (!(std::isfinite(tick_s) && tick_s > 0.0)) {
      throw std::invalid_argument("step_tick: tick must be a finite positive number of seconds");
    }
    const int n = substeps(tick_s);
    for (auto& c : contact) c = LegContact{};
    for (int k = 0; k < n; ++k) {
      update_servos();
      world->stepSimulation(dt, 0, dt);
      ++steps;
      accumulate_contacts(k == n - 1);
    }
    ++ticks;
    synthesize_sensors(n);
  }

  int substeps(double tick_s) const noexcept {
    const double r = std::round(tick_s / dt);
    return r < 1.0 ? 1 : (r > 1e6 ? 1000000 : static_cast<int>(r));
  }
};

// --- World ---------------------------------------------------------------------------

namespace {

void check_config(const model::RobotModel& m, const scenario::PhysicsConfig& c) {
  if (const std::string why = model::validate(m); !why.empty()) {
    throw std::invalid_argument("invalid robot model: " + why);
  }
  if (!(std::isfinite(c.step_ms) && c.step_ms > 0.0 && c.step_ms <= 20.0)) {
    throw std::invalid_argument("physics.step_ms must be in (0, 20]");
  }
  if (c.solver_iterations < 1 || c.solver_iterations > 1000) {
    throw std::invalid_argument("physics.solver_iterations must be in 1..1000");
  }
  if (!(std::isfinite(c.friction) && c.friction >= 0.0)) {
    throw std::invalid_argument("physics.friction must be finite and >= 0");
  }
}

}  // namespace

World::World(const model::RobotModel& model, const scenario::PhysicsConfig& config,
             const std::vector<scenario::TerrainFeature>& terrain, std::uint64_t seed,
             const WorldOptions& options) {
  check_config(model, config);
  if (!(std::isfinite(options.position_gain) && options.position_gain > 0.0 && options.position_gain <= 1.0)) {
    throw std::invalid_argument("position_gain must be in (0, 1]");
  }
  impl_ = std::make_unique<Impl>(model, config, terrain, seed, options);
}

World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

CommandStatus World::set_leg_command(int leg, const LegCommand& cmd) noexcept {
  CommandCounters& c = impl_->counters;
  if (!model::is_valid_leg(leg)) {
    ++c.bad_node;
    return CommandStatus::bad_node;
  }
  if (!finite(cmd.target) || !finite(cmd.max_velocity) || !finite(cmd.max_force)) {
    ++c.not_finite;
    return CommandStatus::not_finite;
  }
  const model::RobotModel& m = impl_->model;
  for (std::size_t j = 0; j < 3; ++j) {
    const model::JointLimits& l = m.limits(j);
    if (!l.contains(cmd.target[j]) || !(cmd.max_velocity[j] > 0.0) || cmd.max_velocity[j] > l.max_velocity ||
        cmd.max_force[j] < 0.0 || cmd.max_force[j] > l.max_force) {
      ++c.out_of_range;
      return CommandStatus::out_of_range;
    }
  }
  impl_->leg_cmd[static_cast<std::size_t>(leg)] = cmd;
  ++c.accepted;
  return CommandStatus::accepted;
}

CommandStatus World::set_body_command(const BodyCommand& cmd) noexcept {
  CommandCounters& c = impl_->counters;
  if (!std::isfinite(cmd.spine_target) || !std::isfinite(cmd.max_velocity) || !std::isfinite(cmd.max_force)) {
    ++c.not_finite;
    return CommandStatus::not_finite;
  }
  const model::JointLimits& l = impl_->model.spine;
  if (!l.contains(cmd.spine_target) || !(cmd.max_velocity > 0.0) || cmd.max_velocity > l.max_velocity ||
      cmd.max_force < 0.0 || cmd.max_force > l.max_force) {
    ++c.out_of_range;
    return CommandStatus::out_of_range;
  }
  impl_->body_cmd = cmd;
  ++c.accepted;
  return CommandStatus::accepted;
}

const LegCommand& World::leg_command(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  return impl_->leg_cmd[static_cast<std::size_t>(leg)];
}
const BodyCommand& World::body_command() const noexcept { return impl_->body_cmd; }
const CommandCounters& World::command_counters() const noexcept { return impl_->counters; }

void World::step_tick(double tick_s) { impl_->step_tick(tick_s); }
double World::sim_time() const noexcept { return static_cast<double>(impl_->steps) * impl_->dt; }
std::uint64_t World::ticks() const noexcept { return impl_->ticks; }
std::uint64_t World::physics_steps() const noexcept { return impl_->steps; }
double World::step_s() const noexcept { return impl_->dt; }
int World::substeps_per_tick(double tick_s) const noexcept { return impl_->substeps(tick_s); }

LegSensors World::leg_sensors(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  return impl_->leg_sensors[static_cast<std::size_t>(leg)];
}
BodySensors World::body_sensors() const noexcept { return impl_->body_sensors; }

Telemetry World::telemetry() const {
  Telemetry t;
  t.t = sim_time();
  const btTransform tr = impl_->body->getBaseWorldTransform();
  t.x = tr.getOrigin().x();
  t.y = tr.getOrigin().y();
  t.z = tr.getOrigin().z();
  const Rpy r = rpy(tr.getRotation());
  t.roll = r.roll;
  t.pitch = r.pitch;
  t.yaw = r.yaw;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumLegs); ++i) t.contact[i] = impl_->contact[i].touching;
  return t;
}

bool World::set_sensor_fault(int node, SensorChannel channel, SensorFaultKind kind, double value) {
  if (!channel_on_node(channel, node)) return false;
  if ((kind == SensorFaultKind::bias || kind == SensorFaultKind::noise) && !std::isfinite(value)) return false;
  if (kind == SensorFaultKind::stuck && std::isinf(value)) return false;
  for (int ch = 0; ch < kNumChannels; ++ch) {
    const auto c = static_cast<SensorChannel>(ch);
    if (channel != SensorChannel::all && channel != c) continue;
    if (!channel_on_node(c, node)) continue;
    ChannelFault& f = impl_->faults[static_cast<std::size_t>(node)][static_cast<std::size_t>(ch)];
    f.kind = kind;
    f.value = value;
    if (kind == SensorFaultKind::stuck) {
      f.stuck = std::isnan(value) ? impl_->current_reading(node, ch) : std::array<double, 3>{value, value, value};
    }
  }
  return true;
}

bool World::set_joint_fault(int node, JointId joint, JointFaultKind kind) {
  int servo = -1;
  if (node == kBodyNode) {
    if (joint != JointId::spine) return false;
    servo = kSpineServo;
  } else if (model::is_valid_leg(node)) {
    if (joint == JointId::spine) return false;
    const int j = joint == JointId::lift ? 0 : (joint == JointId::swing ? 1 : 2);
    servo = 3 * node + j;
  } else {
    return false;
  }
  Servo& sv = impl_->servos[static_cast<std::size_t>(servo)];
  switch (kind) {
    case JointFaultKind::locked:
      sv.fault = ServoMode::locked;
      sv.locked_at = std::clamp(impl_->body->getJointPos(sv.link), sv.limits->min, sv.limits->max);
      sv.setpoint = sv.locked_at;
      break;
    case JointFaultKind::limp: sv.fault = ServoMode::limp; break;
    case JointFaultKind::clear:
      if (sv.fault == ServoMode::limp) sv.setpoint = std::clamp(impl_->body->getJointPos(sv.link), sv.limits->min, sv.limits->max);
      sv.fault = ServoMode::normal;
      break;
  }
  return true;
}

bool World::apply_fault(const scenario::Fault& fault) {
  const auto node = node_from_target(fault.target);
  if (!node) return false;
  if (fault.action == scenario::FaultAction::sensor) {
    const auto ch = sensor_channel_from_string(fault.channel);
    if (!ch) return false;
    return set_sensor_fault(*node, *ch, fault.sensor_kind, fault.value);
  }
  if (fault.action == scenario::FaultAction::joint) {
    return set_joint_fault(*node, fault.joint, fault.joint_kind);
  }
  return false;
}

void World::set_node_absent(int node, bool absent) {
  if (node < 0 || node >= kNumNodes) return;
  if (impl_->absent[static_cast<std::size_t>(node)] == absent) return;
  impl_->absent[static_cast<std::size_t>(node)] = absent;
  if (!absent) {
    // Coming back from limp: continue from where the joints are.
    for (Servo& sv : impl_->servos) {
      if (sv.node == node && sv.fault == ServoMode::normal) {
        sv.setpoint = std::clamp(impl_->body->getJointPos(sv.link), sv.limits->min, sv.limits->max);
      }
    }
  }
}

bool World::node_absent(int node) const noexcept {
  return node >= 0 && node < kNumNodes && impl_->absent[static_cast<std::size_t>(node)];
}

LegJoints World::joint_positions(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  LegJoints q;
  for (int j = 0; j < 3; ++j) q[static_cast<std::size_t>(j)] = impl_->body->getJointPos(link_of(leg, j));
  return q;
}

LegJoints World::joint_velocities(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  LegJoints q;
  for (int j = 0; j < 3; ++j) q[static_cast<std::size_t>(j)] = impl_->body->getJointVel(link_of(leg, j));
  return q;
}

double World::spine_angle() const { return impl_->body->getJointPos(0); }

Vec3 World::foot_position(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  const double s = model::side_sign(leg);
  return vec(impl_->body->localPosToWorld(link_of(leg, 2), btVector3(0, s * impl_->model.shank_com_from_foot, 0)));
}

Vec3 World::body_position() const { return vec(impl_->body->getBasePos()); }

double World::body_clearance() const {
  const btTransform tr = impl_->body->getBaseWorldTransform();
  const btVector3 bottom = tr * btVector3(0, 0, -impl_->model.body_height / 2.0);
  return bottom.z() - impl_->terrain.height(bottom.x(), bottom.y());
}

double World::terrain_height(double x, double y) const noexcept { return impl_->terrain.height(x, y); }

std::optional<double> World::raycast_height(double x, double y) const {
  const btVector3 from(x, y, 100.0);
  const btVector3 to(x, y, -100.0);
  btCollisionWorld::ClosestRayResultCallback cb(from, to);
  cb.m_collisionFilterGroup = kRobotGroup;  // what the terrain accepts...
  cb.m_collisionFilterMask = kTerrainGroup;  // ...and only the terrain
  impl_->world->rayTest(from, to, cb);
  if (!cb.hasHit()) return std::nullopt;
  return cb.m_hitPointWorld.z();
}

const Terrain& World::terrain() const noexcept { return impl_->terrain; }
const model::RobotModel& World::model() const noexcept { return impl_->model; }
const scenario::PhysicsConfig& World::config() const noexcept { return impl_->config; }

}  // namespace hannibal::physics
