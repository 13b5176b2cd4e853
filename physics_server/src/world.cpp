// The World: stepping (servos, contacts, sensor sampling), commands, joint faults, absent
// nodes, telemetry and ground-truth queries. Building it is in world_build.cpp, sensor
// synthesis in sensors.cpp (sensor_model.hpp), the state in world_impl.hpp.
#include "hannibal/physics_server/world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hannibal/model/kinematics.hpp"
#include "world_impl.hpp"

namespace hannibal::physics {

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

namespace {

bool finite(const LegJoints& j) {
  return std::isfinite(j.lift) && std::isfinite(j.swing) && std::isfinite(j.extension);
}

}  // namespace

// --- stepping ------------------------------------------------------------------------

void World::Impl::update_servos() noexcept {
  const bool limp_absent = config.absent_policy == scenario::PhysicsConfig::AbsentPolicy::limp;
  for (int i = 0; i < kNumDof; ++i) {
    Servo& sv = servos[static_cast<std::size_t>(i)];
    const model::JointLimits& lim = *sv.limits;
    const bool limp =
        sv.fault == ServoMode::limp || (limp_absent && absent[static_cast<std::size_t>(sv.node)]);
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
      sv.motor->set(sv.setpoint, servo_gain, lim.max_velocity, 0.0);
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
    sv.motor->set(sv.setpoint, servo_gain, vmax, fmax * dt);
  }
}

void World::Impl::accumulate_contacts(bool last_step) noexcept {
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

// What the sensors measure, exact, handed to the sensor model.
void World::Impl::sample_sensors(int substeps) noexcept {
  const btMatrix3x3 to_body = body->getBaseWorldTransform().getBasis().transpose();
  const double inv_n = 1.0 / substeps;
  std::array<LegReading, kNumLegs> legs;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const auto li = static_cast<std::size_t>(leg);
    LegReading& r = legs[li];
    const LegContact& lc = contact[li];
    for (std::size_t j = 0; j < 3; ++j) {
      const int link = link_of(leg, static_cast<int>(j));
      r.angle[j] = body->getJointPos(link);
      r.velocity[j] = body->getJointVel(link);
    }
    const btVector3 f = to_body * (lc.force * inv_n);
    r.load = f.z();
    r.horizontal_force = f.x();
    r.foot_normal = lc.foot_normal * inv_n;
    r.touching = lc.touching;
  }
  const Rpy rot = rpy(body->getBaseWorldTransform().getRotation());
  sensors.sample(legs,
                 BodyReading{rot.pitch, rot.roll, body->getJointPos(0), body->getJointVel(0)});
}

void World::Impl::step_tick(int substep_count) noexcept {
  for (auto& c : contact) c = LegContact{};
  for (int k = 0; k < substep_count; ++k) {
    update_servos();
    world->stepSimulation(dt, 0, dt);
    ++steps;
    accumulate_contacts(k == substep_count - 1);
  }
  ++ticks;
  sample_sensors(substep_count);
}

int World::Impl::substeps(double tick_s) const noexcept {
  const double r = std::round(tick_s / dt);
  return r < 1.0 ? 1 : (r > 1e6 ? 1000000 : static_cast<int>(r));
}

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
  if (!(std::isfinite(options.position_gain) && options.position_gain > 0.0 &&
        options.position_gain <= 1.0)) {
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
    if (!l.contains(cmd.target[j]) || !(cmd.max_velocity[j] > 0.0) ||
        cmd.max_velocity[j] > l.max_velocity || cmd.max_force[j] < 0.0 ||
        cmd.max_force[j] > l.max_force) {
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
  if (!std::isfinite(cmd.spine_target) || !std::isfinite(cmd.max_velocity) ||
      !std::isfinite(cmd.max_force)) {
    ++c.not_finite;
    return CommandStatus::not_finite;
  }
  const model::JointLimits& l = impl_->model.spine;
  if (!l.contains(cmd.spine_target) || !(cmd.max_velocity > 0.0) ||
      cmd.max_velocity > l.max_velocity || cmd.max_force < 0.0 || cmd.max_force > l.max_force) {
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
const BodyCommand& World::body_command() const noexcept {
  return impl_->body_cmd;
}
const CommandCounters& World::command_counters() const noexcept {
  return impl_->counters;
}

TickStatus World::step_tick(double tick_s) noexcept {
  if (!(std::isfinite(tick_s) && tick_s > 0.0)) return TickStatus::invalid_tick;
  impl_->step_tick(impl_->substeps(tick_s));
  return TickStatus::stepped;
}
double World::sim_time() const noexcept {
  return static_cast<double>(impl_->steps) * impl_->dt;
}
std::uint64_t World::ticks() const noexcept {
  return impl_->ticks;
}
std::uint64_t World::physics_steps() const noexcept {
  return impl_->steps;
}
double World::step_s() const noexcept {
  return impl_->dt;
}
int World::substeps_per_tick(double tick_s) const noexcept {
  return impl_->substeps(tick_s);
}

LegSensors World::leg_sensors(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  return impl_->sensors.leg(leg);
}
const std::array<LegSensors, kNumLegs>& World::leg_sensor_frames() const noexcept {
  return impl_->sensors.legs();
}
BodySensors World::body_sensors() const noexcept {
  return impl_->sensors.body();
}

Telemetry World::telemetry() const noexcept {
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
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const auto i = static_cast<std::size_t>(leg);
    t.contact[i] = impl_->contact[i].touching;
    t.foot[i] = impl_->foot_position(leg);
    t.joints[i] = impl_->joint_positions(leg);
  }
  t.spine = impl_->body->getJointPos(0);
  return t;
}

bool World::set_sensor_fault(model::NodeId node_id, SensorChannel channel, SensorFaultKind kind,
                             double value, std::optional<JointId> joint) noexcept {
  const int node = slot_of(node_id);
  const int element = joint ? static_cast<int>(*joint) : -1;
  return node >= 0 && impl_->sensors.set_fault(node, channel, kind, value, element);
}

bool World::set_joint_fault(model::NodeId node_id, JointId joint, JointFaultKind kind) noexcept {
  const int node = slot_of(node_id);
  int servo = -1;
  if (node == kBodySlot) {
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
      if (sv.fault == ServoMode::limp)
        sv.setpoint = std::clamp(impl_->body->getJointPos(sv.link), sv.limits->min, sv.limits->max);
      sv.fault = ServoMode::normal;
      break;
  }
  return true;
}

bool World::apply_fault(const scenario::Fault& fault) noexcept {
  const auto node = model::node_from_name(fault.target);
  if (!node || !model::is_node(*node)) return false;
  if (fault.action == scenario::FaultAction::sensor) {
    const auto ch = sensor_channel_from_string(fault.channel);
    if (!ch) return false;
    return set_sensor_fault(*node, *ch, fault.sensor_kind, fault.value, fault.sensor_joint);
  }
  if (fault.action == scenario::FaultAction::joint) {
    return set_joint_fault(*node, fault.joint, fault.joint_kind);
  }
  return false;
}

void World::set_node_absent(model::NodeId node_id, bool absent) noexcept {
  const int node = slot_of(node_id);
  if (node < 0) return;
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

bool World::node_absent(model::NodeId node_id) const noexcept {
  const int node = slot_of(node_id);
  return node >= 0 && impl_->absent[static_cast<std::size_t>(node)];
}

LegJoints World::Impl::joint_positions(int leg) const noexcept {
  LegJoints q;
  for (int j = 0; j < 3; ++j) q[static_cast<std::size_t>(j)] = body->getJointPos(link_of(leg, j));
  return q;
}

Vec3 World::Impl::foot_position(int leg) const noexcept {
  const double s = model::side_sign(leg);
  return vec(
      body->localPosToWorld(link_of(leg, 2), btVector3(0, s * model.shank_com_from_foot, 0)));
}

LegJoints World::joint_positions(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  return impl_->joint_positions(leg);
}

LegJoints World::joint_velocities(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  LegJoints q;
  for (int j = 0; j < 3; ++j)
    q[static_cast<std::size_t>(j)] = impl_->body->getJointVel(link_of(leg, j));
  return q;
}

double World::spine_angle() const {
  return impl_->body->getJointPos(0);
}

Vec3 World::foot_position(int leg) const {
  if (!model::is_valid_leg(leg)) throw std::out_of_range("leg index");
  return impl_->foot_position(leg);
}

Vec3 World::body_position() const {
  return vec(impl_->body->getBasePos());
}

double World::body_clearance() const {
  const btTransform tr = impl_->body->getBaseWorldTransform();
  const btVector3 bottom = tr * btVector3(0, 0, -impl_->model.body_height / 2.0);
  return bottom.z() - impl_->terrain.height(bottom.x(), bottom.y());
}

double World::terrain_height(double x, double y) const noexcept {
  return impl_->terrain.height(x, y);
}

std::optional<double> World::raycast_height(double x, double y) const {
  const btVector3 from(x, y, 100.0);
  const btVector3 to(x, y, -100.0);
  btCollisionWorld::ClosestRayResultCallback cb(from, to);
  cb.m_collisionFilterGroup = kRobotGroup;   // what the terrain accepts...
  cb.m_collisionFilterMask = kTerrainGroup;  // ...and only the terrain
  impl_->world->rayTest(from, to, cb);
  if (!cb.hasHit()) return std::nullopt;
  return cb.m_hitPointWorld.z();
}

const Terrain& World::terrain() const noexcept {
  return impl_->terrain;
}
const model::RobotModel& World::model() const noexcept {
  return impl_->model;
}
const scenario::PhysicsConfig& World::config() const noexcept {
  return impl_->config;
}

}  // namespace hannibal::physics
