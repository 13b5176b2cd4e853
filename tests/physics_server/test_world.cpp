// The robot in Bullet: its kinematics are the model's, it stands, its strain gauges
// carry its weight, its servos respect their limits, its feet feel boxes, bad commands
// are refused, and two runs are bit-identical.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "hannibal/physics_server/scripted_gait.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;
namespace hs = hannibal::scenario;

namespace {

constexpr double kTick = 0.01;
constexpr double kDeg = 3.14159265358979323846 / 180.0;
const hm::RobotModel& robot() {
  return hm::kHannibal;
}

hp::World make_world(const std::vector<hs::TerrainFeature>& terrain = {}, std::uint64_t seed = 1,
                     hs::PhysicsConfig cfg = {}) {
  return hp::World(robot(), cfg, terrain, seed);
}

void run(hp::World& w, double seconds) {
  const auto n = static_cast<int>(std::lround(seconds / kTick));
  for (int i = 0; i < n; ++i) w.step_tick(kTick);
}

// Foot centre in the world from the model's kinematics and the body pose.
hm::Vec3 model_foot_world(const hp::World& w, int leg) {
  const hp::Telemetry t = w.telemetry();
  const hm::Vec3 b = hm::forward_kinematics(robot(), leg, w.joint_positions(leg), w.spine_angle());
  // Body rotation from ZYX Euler angles.
  const double cr = std::cos(t.roll), sr = std::sin(t.roll);
  const double cp = std::cos(t.pitch), sp = std::sin(t.pitch);
  const double cy = std::cos(t.yaw), sy = std::sin(t.yaw);
  return {t.x + cy * cp * b.x + (cy * sp * sr - sy * cr) * b.y + (cy * sp * cr + sy * sr) * b.z,
          t.y + sy * cp * b.x + (sy * sp * sr + cy * cr) * b.y + (sy * sp * cr - cy * sr) * b.z,
          t.z - sp * b.x + cp * sr * b.y + cp * cr * b.z};
}

double dist(const hm::Vec3& a, const hm::Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

// Commands one leg's joints with the model's full limits.
void command(hp::World& w, int leg, const hm::LegJoints& q) {
  ASSERT_EQ(w.set_leg_command(leg, hp::full_power_command(robot(), q)),
            hp::CommandStatus::accepted);
}

}  // namespace

TEST(World, StartsStandingAtTheNominalClearance) {
  const hp::World w = make_world();
  EXPECT_NEAR(w.body_clearance(), robot().clearance, 1e-9);
  EXPECT_DOUBLE_EQ(w.sim_time(), 0.0);
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    EXPECT_NEAR(w.foot_position(leg).z, robot().foot_radius(), 1e-9);  // feet on the ground
    const hm::LegJoints q = w.joint_positions(leg);
    const hm::LegJoints s = hm::standing_joints(robot(), leg);
    EXPECT_NEAR(q.lift, s.lift, 1e-12);
    EXPECT_NEAR(q.extension, s.extension, 1e-12);
  }
}

TEST(World, MultibodyKinematicsAreTheModels) {
  hp::World w = make_world();
  EXPECT_EQ(w.substeps_per_tick(kTick), std::lround(1e3 * kTick / hs::PhysicsConfig{}.step_ms));
  hs::PhysicsConfig one_ms;
  one_ms.step_ms = 1.0;
  EXPECT_EQ(make_world({}, 1, one_ms).substeps_per_tick(kTick), 10);
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    EXPECT_LT(dist(w.foot_position(leg), model_foot_world(w, leg)), 1e-9);
  }
  // Move every joint of two legs (and the spine) somewhere else and compare again.
  command(w, 0, {-0.5, 0.3, 0.14});
  command(w, 4, {-0.6, -0.25, 0.12});
  ASSERT_EQ(w.set_body_command(hp::full_power_body_command(robot(), 0.1)),
            hp::CommandStatus::accepted);
  run(w, 1.0);
  EXPECT_NEAR(w.spine_angle(), 0.1, 0.01);
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    EXPECT_LT(dist(w.foot_position(leg), model_foot_world(w, leg)), 1e-6) << "leg " << leg;
  }
  EXPECT_NEAR(w.joint_positions(0).swing, 0.3, 0.01);
  EXPECT_NEAR(w.joint_positions(4).swing, -0.25, 0.01);
}

TEST(World, StandsStillForTenSeconds) {
  hp::World w = make_world();
  const hp::Telemetry t0 = w.telemetry();
  double max_roll = 0.0, max_pitch = 0.0, min_clear = 1.0, max_clear = 0.0;
  for (int i = 0; i < 1000; ++i) {
    w.step_tick(kTick);
    const hp::Telemetry t = w.telemetry();
    max_roll = std::max(max_roll, std::abs(t.roll));
    max_pitch = std::max(max_pitch, std::abs(t.pitch));
    min_clear = std::min(min_clear, w.body_clearance());
    max_clear = std::max(max_clear, w.body_clearance());
  }
  const hp::Telemetry t = w.telemetry();
  EXPECT_NEAR(t.t, 10.0, 1e-9);
  EXPECT_GT(min_clear, robot().clearance - 0.01);
  EXPECT_LT(max_clear, robot().clearance + 0.01);
  EXPECT_LT(max_roll, 1.0 * kDeg);
  EXPECT_LT(max_pitch, 1.0 * kDeg);
  EXPECT_LT(std::hypot(t.x - t0.x, t.y - t0.y), 0.005);
  for (int leg = 0; leg < hm::kNumLegs; ++leg)
    EXPECT_TRUE(t.contact[static_cast<std::size_t>(leg)]);
  // The body sensors agree with the telemetry (to the quantisation step).
  EXPECT_NEAR(w.body_sensors().pitch, t.pitch, hp::scale::kAngle);
  EXPECT_NEAR(w.body_sensors().roll, t.roll, hp::scale::kAngle);
}

TEST(World, FootLoadsCarryTheRobotsWeight) {
  hp::World w = make_world();
  run(w, 1.0);
  double sum = 0.0;
  int n = 0;
  for (int i = 0; i < 100; ++i) {
    w.step_tick(kTick);
    double tick_sum = 0.0;
    for (int leg = 0; leg < hm::kNumLegs; ++leg) {
      const hp::LegSensors s = w.leg_sensors(leg);
      EXPECT_GT(s.load, 0.1 * robot().weight() / 6);  // every foot carries some of it
      EXPECT_GT(s.ankle, 0.0);
      tick_sum += s.load;
    }
    EXPECT_NEAR(tick_sum, robot().weight(), 0.05 * robot().weight());
    sum += tick_sum;
    ++n;
  }
  EXPECT_NEAR(sum / n, robot().weight(), 0.01 * robot().weight());
}

TEST(World, JointMovesAtItsCommandedVelocityLimit) {
  hp::World w = make_world();
  run(w, 0.3);
  // Lift L2 off the ground first, then swing it through 0.5 rad at 1 rad/s.
  const int leg = 1;
  command(w, leg, hm::lifted_joints(robot(), leg, 0.0));
  run(w, 0.5);
  ASSERT_FALSE(w.telemetry().contact[1]);
  hp::LegCommand c = hp::full_power_command(robot(), hm::lifted_joints(robot(), leg, 0.0));
  const double start = w.joint_positions(leg).swing;
  c.target.swing = start + 0.5;
  c.max_velocity.swing = 1.0;
  ASSERT_EQ(w.set_leg_command(leg, c), hp::CommandStatus::accepted);
  const double t0 = w.sim_time();
  double reached = -1.0;
  double max_speed = 0.0;
  for (int i = 0; i < 150 && reached < 0.0; ++i) {
    w.step_tick(kTick);
    max_speed = std::max(max_speed, std::abs(w.joint_velocities(leg).swing));
    if (std::abs(w.joint_positions(leg).swing - c.target.swing) < 0.01) reached = w.sim_time() - t0;
  }
  // 0.5 rad at 1 rad/s takes 0.5 s: not much faster (the limit holds), not much slower.
  ASSERT_GT(reached, 0.0) << "never reached the target";
  EXPECT_GT(reached, 0.47);
  EXPECT_LT(reached, 0.60);
  EXPECT_LT(max_speed, 1.05);
  // And it stays there.
  run(w, 0.3);
  EXPECT_NEAR(w.joint_positions(leg).swing, c.target.swing, 0.005);

  // A prismatic joint likewise: extension by 3 cm at 0.1 m/s takes 0.3 s.
  hp::LegCommand e = c;
  const double e0 = w.joint_positions(leg).extension;
  e.target.extension = e0 - 0.03;
  e.max_velocity.extension = 0.1;
  ASSERT_EQ(w.set_leg_command(leg, e), hp::CommandStatus::accepted);
  const double t1 = w.sim_time();
  reached = -1.0;
  for (int i = 0; i < 100 && reached < 0.0; ++i) {
    w.step_tick(kTick);
    if (std::abs(w.joint_positions(leg).extension - e.target.extension) < 0.001)
      reached = w.sim_time() - t1;
  }
  ASSERT_GT(reached, 0.0);
  EXPECT_GT(reached, 0.26);
  EXPECT_LT(reached, 0.36);
}

// The servo's gain is per second, not per physics step: a lifted leg swinging at full speed
// follows the same track at 1, 2 and 5 ms steps (within 0.002 / 0.008 rad here). With a gain
// per step its lag would grow with the step (0.008 / 0.03 rad off the 1 ms track).
TEST(World, ServoTracksAlikeAtEveryStepSize) {
  const int leg = 1;
  auto swing_track = [&](double step_ms) {
    hs::PhysicsConfig cfg;
    cfg.step_ms = step_ms;
    hp::World w = make_world({}, 1, cfg);
    command(w, leg, hm::lifted_joints(robot(), leg, 0.0));
    run(w, 0.5);
    hp::LegCommand c = hp::full_power_command(robot(), hm::lifted_joints(robot(), leg, 0.0));
    c.target.swing = w.joint_positions(leg).swing + 0.4;
    EXPECT_EQ(w.set_leg_command(leg, c), hp::CommandStatus::accepted);
    std::vector<double> track;
    for (int i = 0; i < 30; ++i) {
      w.step_tick(kTick);
      track.push_back(w.joint_positions(leg).swing);
    }
    return track;
  };
  const std::vector<double> ref = swing_track(1.0);
  ASSERT_GT(ref.back() - ref.front(), 0.3) << "the swing did not move";
  for (const auto& [step_ms, tolerance] : {std::pair{2.0, 0.004}, std::pair{5.0, 0.015}}) {
    const std::vector<double> track = swing_track(step_ms);
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i)
      worst = std::max(worst, std::abs(track[i] - ref[i]));
    EXPECT_LT(worst, tolerance) << "step " << step_ms << " ms";
  }
}

TEST(World, FootLoweredOntoABoxFeelsIt) {
  // A 3 cm box under L1's AEP, clear of the foot at the start.
  const hm::Vec3 aep = hm::stance_foot_position(robot(), 0, robot().aep_offset());
  hs::TerrainFeature box;
  box.type = hs::TerrainType::box;
  box.x = aep.x - 0.025;
  box.y = aep.y;
  box.length = 0.05;
  box.width = 0.06;
  box.height = 0.03;
  hp::World w = make_world({box});
  run(w, 0.3);
  // Lift L1 well above the box and swing it over the box.
  command(w, 0, hm::lifted_joints(robot(), 0, robot().aep_offset(), robot().clearance, 0.06));
  run(w, 0.8);
  EXPECT_FALSE(w.telemetry().contact[0]);
  EXPECT_LT(w.leg_sensors(0).load, 0.05);
  EXPECT_EQ(w.leg_sensors(0).ankle, 0.0);
  // Lower it as if onto flat ground: the box stops it 3 cm higher.
  command(w, 0, hm::stance_joints(robot(), 0, robot().aep_offset()));
  run(w, 1.0);
  EXPECT_TRUE(w.telemetry().contact[0]);
  const hp::LegSensors s = w.leg_sensors(0);
  EXPECT_TRUE(s.contact);
  EXPECT_GT(s.load, 1.0);
  EXPECT_GT(s.ankle, 0.0);
  EXPECT_NEAR(w.foot_position(0).z, box.height + robot().foot_radius(), 0.003);
}

TEST(World, SwingingIntoABoxRaisesTheHorizontalStrain) {
  // A tall box just ahead of L1's foot.
  const hm::Vec3 foot = hm::stance_foot_position(robot(), 0, 0.0);
  hs::TerrainFeature box;
  box.type = hs::TerrainType::box;
  box.x = foot.x + 0.03;
  box.y = foot.y;
  box.length = 0.05;
  box.width = 0.06;
  box.height = 0.08;
  hp::World w = make_world({box});
  run(w, 0.3);
  command(w, 0, hm::lifted_joints(robot(), 0, 0.0));  // 4 cm up: lower than the box
  run(w, 0.5);
  double before = 0.0;
  for (int i = 0; i < 10; ++i) {
    w.step_tick(kTick);
    before = std::max(before, std::abs(w.leg_sensors(0).horizontal_force));
  }
  EXPECT_LT(before, 0.05);
  // Swing forward to the AEP, through the box.
  hp::LegCommand c =
      hp::full_power_command(robot(), hm::lifted_joints(robot(), 0, robot().aep_offset()));
  c.max_velocity.swing = 0.5;
  c.max_force.swing = 2.0;
  ASSERT_EQ(w.set_leg_command(0, c), hp::CommandStatus::accepted);
  double most_negative = 0.0;
  for (int i = 0; i < 100; ++i) {
    w.step_tick(kTick);
    most_negative = std::min(most_negative, w.leg_sensors(0).horizontal_force);
  }
  // The box pushes the leg back (-x) and the leg never gets to its target.
  EXPECT_LT(most_negative, -1.0);
  EXPECT_LT(w.joint_positions(0).swing, c.target.swing - 0.1);
  EXPECT_LT(w.foot_position(0).x, box.x);
}

TEST(World, BadCommandsAreRejectedCountedAndNeverApplied) {
  hp::World w = make_world();
  run(w, 0.2);
  const hm::LegJoints before = w.joint_positions(2);
  const hp::LegCommand held = w.leg_command(2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  hp::LegCommand c = held;
  c.target.lift = nan;
  EXPECT_EQ(w.set_leg_command(2, c), hp::CommandStatus::not_finite);
  c = held;
  c.max_force.extension = inf;
  EXPECT_EQ(w.set_leg_command(2, c), hp::CommandStatus::not_finite);
  c = held;
  c.target.swing = robot().swing.max + 0.01;
  EXPECT_EQ(w.set_leg_command(2, c), hp::CommandStatus::out_of_range);
  c = held;
  c.max_velocity.lift = 0.0;
  EXPECT_EQ(w.set_leg_command(2, c), hp::CommandStatus::out_of_range);
  c = held;
  c.max_force.swing = robot().swing.max_force * 2;
  EXPECT_EQ(w.set_leg_command(2, c), hp::CommandStatus::out_of_range);
  EXPECT_EQ(w.set_leg_command(6, held), hp::CommandStatus::bad_node);
  EXPECT_EQ(w.set_leg_command(-1, held), hp::CommandStatus::bad_node);
  EXPECT_EQ(w.set_body_command({nan, 1.0, 1.0}), hp::CommandStatus::not_finite);
  EXPECT_EQ(w.set_body_command({1.0, 1.0, 1.0}), hp::CommandStatus::out_of_range);

  const hp::CommandCounters& k = w.command_counters();
  EXPECT_EQ(k.not_finite, 3u);
  EXPECT_EQ(k.out_of_range, 4u);
  EXPECT_EQ(k.bad_node, 2u);
  EXPECT_EQ(w.rejected_commands(), 9u);
  EXPECT_EQ(k.accepted, 0u);
  // The command in force is unchanged and the leg did not move.
  EXPECT_EQ(w.leg_command(2).target, held.target);
  run(w, 0.5);
  const hm::LegJoints after = w.joint_positions(2);
  EXPECT_NEAR(after.lift, before.lift, 1e-3);
  EXPECT_NEAR(after.swing, before.swing, 1e-3);
  EXPECT_NEAR(after.extension, before.extension, 1e-4);
  EXPECT_TRUE(std::isfinite(w.telemetry().z));
  // A good one still goes through.
  EXPECT_EQ(w.set_leg_command(2, held), hp::CommandStatus::accepted);
  EXPECT_EQ(w.command_counters().accepted, 1u);
  // A bad tick length is refused, and steps nothing.
  const std::uint64_t ticks = w.ticks();
  const double time = w.sim_time();
  EXPECT_EQ(w.step_tick(nan), hp::TickStatus::invalid_tick);
  EXPECT_EQ(w.step_tick(-0.01), hp::TickStatus::invalid_tick);
  EXPECT_EQ(w.ticks(), ticks);
  EXPECT_EQ(w.sim_time(), time);
  EXPECT_EQ(w.step_tick(0.01), hp::TickStatus::stepped);
  EXPECT_EQ(w.ticks(), ticks + 1);
}

namespace {

// Telemetry and sensor frames of a run, as raw bytes.
std::vector<unsigned char> record(std::uint64_t seed, bool noise) {
  hs::PhysicsConfig cfg;
  cfg.sensor_noise = noise;
  hs::TerrainFeature rocks;
  rocks.type = hs::TerrainType::rocks;
  rocks.x = 0.25;
  rocks.length = 0.5;
  rocks.width = 0.6;
  rocks.density = 40;
  rocks.max_height = 0.015;
  hp::World w(robot(), cfg, {rocks}, seed);
  hp::ScriptedTripod gait(robot());
  std::vector<unsigned char> out;
  auto append = [&out](const auto& v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    out.insert(out.end(), p, p + sizeof(v));
  };
  for (int i = 0; i < 300; ++i) {
    const auto cmds = gait.commands(w.sim_time());
    for (int leg = 0; leg < hm::kNumLegs; ++leg)
      w.set_leg_command(leg, cmds[static_cast<std::size_t>(leg)]);
    w.step_tick(kTick);
    const hp::Telemetry t = w.telemetry();
    for (double v : {t.t, t.x, t.y, t.z, t.roll, t.pitch, t.yaw}) append(v);
    for (bool c : t.contact) append(c);
    for (int leg = 0; leg < hm::kNumLegs; ++leg) {
      const hp::LegSensors s = w.leg_sensors(leg);
      for (std::size_t j = 0; j < 3; ++j) {
        append(s.angle[j]);
        append(s.velocity[j]);
      }
      for (double v : {s.load, s.horizontal_force, s.ankle}) append(v);
    }
    const hp::BodySensors b = w.body_sensors();
    for (double v : {b.pitch, b.roll, b.spine, b.spine_velocity}) append(v);
  }
  return out;
}

}  // namespace

TEST(World, SameInputsGiveBitIdenticalTelemetry) {
  const auto a = record(3, false);
  const auto b = record(3, false);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size()), 0);
  const auto na = record(3, true);
  const auto nb = record(3, true);
  EXPECT_EQ(std::memcmp(na.data(), nb.data(), na.size()), 0);
  // And the seed matters (rocks and noise).
  const auto c = record(4, true);
  EXPECT_NE(std::memcmp(na.data(), c.data(), na.size()), 0);
}

TEST(World, SpineTurnsTheLegsAndTheInclinometerSeesTheBody) {
  hp::World w = make_world();
  run(w, 0.2);
  hp::BodyCommand b = hp::full_power_body_command(robot(), 0.15);
  b.max_velocity = 0.5;
  ASSERT_EQ(w.set_body_command(b), hp::CommandStatus::accepted);
  run(w, 0.2);
  // Moving at its velocity limit.
  EXPECT_NEAR(w.body_sensors().spine_velocity, 0.5, 0.05);
  run(w, 1.0);
  EXPECT_NEAR(w.spine_angle(), 0.15, 0.005);
  EXPECT_NEAR(w.body_sensors().spine, w.spine_angle(), hp::scale::kAngle);
  // Feet stay put, so the body pitches nose-up against the legs (negative pitch).
  EXPECT_LT(w.telemetry().pitch, -0.1);
  EXPECT_NEAR(w.body_sensors().pitch, w.telemetry().pitch, hp::scale::kAngle);
}
