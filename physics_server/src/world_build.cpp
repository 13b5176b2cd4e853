// Building the World: Bullet's dynamics world, the terrain boxes, and Hannibal as a
// btMultiBody (links, colliders, standing pose, one servo motor and range limit per joint).
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>

#include "hannibal/model/kinematics.hpp"
#include "world_impl.hpp"

namespace hannibal::physics {

namespace {

constexpr double kMinInertia = 1e-6;          // kg·m², keeps tiny links well conditioned
constexpr double kLimitMarginAngular = 0.05;  // rad: range constraint active this close to an end
constexpr double kLimitMarginLinear = 0.005;  // m
constexpr int kCollisionPoolSize = 512;       // contact manifolds, collision algorithms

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

}  // namespace

World::Impl::Impl(const model::RobotModel& m, const scenario::PhysicsConfig& c,
                  const std::vector<scenario::TerrainFeature>& features, std::uint64_t seed,
                  const WorldOptions& o)
    : model(m),
      config(c),
      options(o),
      terrain(features, seed),
      dt(c.step_ms / 1000.0),
      // A servo's bandwidth is the motor's, not the integrator's: the same gain per second
      // at every step (exactly position_gain at 1 ms), at most the whole error in one step.
      servo_gain(std::min(1.0, o.position_gain * (dt / kServoGainStep))),
      sensors(m, c.sensor_noise, o.noise, seed) {
  // Bullet's default pools hold 4096 contact manifolds and 4096 collision algorithms (some
  // megabytes, all touched at start-up); the robot and its terrain use far fewer, and past a
  // pool Bullet allocates from the heap, so this only makes the start cheaper.
  btDefaultCollisionConstructionInfo pools;
  pools.m_defaultMaxPersistentManifoldPoolSize = kCollisionPoolSize;
  pools.m_defaultMaxCollisionAlgorithmPoolSize = kCollisionPoolSize;
  collision_config = std::make_unique<btDefaultCollisionConfiguration>(pools);
  dispatcher = std::make_unique<btCollisionDispatcher>(collision_config.get());
  broadphase = std::make_unique<btDbvtBroadphase>();
  solver = std::make_unique<btMultiBodyConstraintSolver>();
  world = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher.get(), broadphase.get(),
                                                     solver.get(), collision_config.get());
  world->setGravity(btVector3(0, 0, -model.gravity));
  btContactSolverInfo& info = world->getSolverInfo();
  info.m_numIterations = config.solver_iterations;
  info.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS;
  build_terrain();
  build_robot();
  sample_sensors(1);
}

World::Impl::~Impl() {
  for (auto& c : constraints) world->removeMultiBodyConstraint(c.get());
  for (Servo& sv : servos) {
    if (sv.limit_in_world) world->removeMultiBodyConstraint(sv.limit);
  }
  for (auto& c : colliders) world->removeCollisionObject(c.get());
  if (body) world->removeMultiBody(body.get());
  for (auto& o : terrain_objects) world->removeCollisionObject(o.get());
}

void World::Impl::build_terrain() {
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
    add_terrain_object(std::move(obj));
  }
  for (const TerrainHeightfield& hf : terrain.heightfields()) {
    // Bullet reads the samples in place (terrain outlives the world) and centres the grid
    // on its bounding box: the object sits at the middle of the samples' x, y and z range.
    auto* shape = make_shape<btHeightfieldTerrainShape>(hf.nx, hf.ny, hf.z.data(), hf.min_z,
                                                        hf.max_z, 2, false);
    shape->setLocalScaling(btVector3(hf.dx, hf.dy, 1.0));
    auto obj = std::make_unique<btCollisionObject>();
    obj->setCollisionShape(shape);
    obj->setWorldTransform(
        btTransform(btQuaternion::getIdentity(),
                    btVector3(hf.x0 + 0.5 * (hf.nx - 1) * hf.dx, hf.y0 + 0.5 * (hf.ny - 1) * hf.dy,
                              0.5 * (hf.min_z + hf.max_z))));
    add_terrain_object(std::move(obj));
  }
}

void World::Impl::add_terrain_object(std::unique_ptr<btCollisionObject> obj) {
  obj->setFriction(1.0);
  obj->setRestitution(0.0);
  world->addCollisionObject(obj.get(), kTerrainGroup, kRobotGroup);
  terrain_objects.push_back(std::move(obj));
}

btMultiBodyLinkCollider* World::Impl::add_collider(int link, btCollisionShape* shape) {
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

void World::Impl::build_robot() {
  const model::RobotModel& m = model;
  body = std::make_unique<btMultiBody>(
      kNumLinks, m.body_mass, box_inertia(m.body_mass, m.body_length, m.body_width, m.body_height),
      false, false);
  const double z0 = terrain.height(0.0, 0.0) + m.body_center_height(m.clearance);
  body->setBaseWorldTransform(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, z0)));
  const btQuaternion id = btQuaternion::getIdentity();
  const btVector3 zero(0, 0, 0);
  // Spine frame: revolute about +y through the body centre.
  body->setupRevolute(
      0, m.spine_frame_mass,
      box_inertia(m.spine_frame_mass, 0.8 * m.body_length, 0.8 * m.body_width, 0.02), -1, id,
      btVector3(0, 1, 0), zero, zero, true);
  const double com_back = m.shank_com_from_foot;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double s = model::side_sign(leg);
    const int swing = link_of(leg, 1);
    const int lift = link_of(leg, 0);
    const int ext = link_of(leg, 2);
    body->setupRevolute(swing, m.hip_mass, box_inertia(m.hip_mass, 0.02, 0.02, 0.02), 0, id,
                        btVector3(0, 0, -s), bt(m.hip_position(leg)), zero, true);
    body->setupRevolute(lift, m.thigh_mass,
                        rod_inertia_y(m.thigh_mass, m.thigh_length, m.thigh_radius), swing, id,
                        btVector3(s, 0, 0), zero, btVector3(0, s * m.thigh_length / 2.0, 0), true);
    body->setupPrismatic(
        ext, m.shank_mass + m.foot_mass,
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
  add_collider(-1, make_shape<btBoxShape>(
                       btVector3(m.body_length / 2, m.body_width / 2, m.body_height / 2)));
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
        btTransform(id, btVector3(0, s * (com_back - m.foot_radius() - m.shank_length / 2.0), 0)),
        shank);
    add_collider(link_of(leg, 2), compound);
  }

  // Standing pose.
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const LegJoints q = model::standing_joints(m, leg);
    for (int j = 0; j < kJointsPerLeg; ++j)
      body->setJointPos(link_of(leg, j), q[static_cast<std::size_t>(j)]);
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
      sv.node = kBodySlot;
      sv.limits = &model.spine;
    } else {
      sv.link = link_of(i / 3, i % 3);
      sv.node = i / 3;
      sv.limits = &model.limits(static_cast<std::size_t>(i % 3));
    }
    sv.setpoint = body->getJointPos(sv.link);
    auto motor = std::make_unique<ServoMotor>(body.get(), sv.link, sv.limits->max_force * dt);
    motor->set(sv.setpoint, servo_gain, sv.limits->max_velocity, sv.limits->max_force * dt);
    sv.motor = motor.get();
    world->addMultiBodyConstraint(motor.get());
    constraints.push_back(std::move(motor));
    if (options.joint_limits) {
      auto lim = std::make_unique<btMultiBodyJointLimitConstraint>(body.get(), sv.link,
                                                                   sv.limits->min, sv.limits->max);
      sv.limit = lim.get();
      sv.limit_margin = i % 3 == 2 && i != kSpineServo ? kLimitMarginLinear : kLimitMarginAngular;
      limit_constraints.push_back(std::move(lim));
    }
  }
}

}  // namespace hannibal::physics
