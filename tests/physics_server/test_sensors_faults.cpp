// Sensor frames: 16-bit quantisation, seeded noise; fault hooks: sensor stuck/noise/
// bias/dead/clear, joint locked/limp/clear, absent nodes.
#include <cmath>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;
namespace hs = hannibal::scenario;

namespace {

constexpr double kTick = 0.01;
const hm::RobotModel& robot() {
  return hm::kHannibal;
}

void run(hp::World& w, double seconds) {
  const auto n = static_cast<int>(std::lround(seconds / kTick));
  for (int i = 0; i < n; ++i) w.step_tick(kTick);
}

bool on_grid(double v, double lsb) {
  const double c = v / lsb;
  return std::abs(c - std::round(c)) < 1e-6 && std::abs(c) <= 32768.0;
}

}  // namespace

TEST(Sensors, QuantisationHelpers) {
  EXPECT_EQ(hp::to_counts(0.0, 0.01), 0);
  EXPECT_EQ(hp::to_counts(1.234, 0.01), 123);
  EXPECT_EQ(hp::to_counts(-1.236, 0.01), -124);
  EXPECT_EQ(hp::to_counts(1e9, 0.01), 32767);
  EXPECT_EQ(hp::to_counts(-1e9, 0.01), -32768);
  EXPECT_EQ(hp::to_counts(std::nan(""), 0.01), 0);
  EXPECT_DOUBLE_EQ(hp::quantize(0.5, hp::scale::kAngle), 5215 * hp::scale::kAngle);
  EXPECT_DOUBLE_EQ(hp::quantize(4.0, hp::scale::kAngle), 32767 * hp::scale::kAngle);  // saturates
  EXPECT_EQ(hp::sensor_channel_from_string("ankle"), hp::SensorChannel::ankle);
  EXPECT_EQ(hp::sensor_channel_from_string("horizontal_force"),
            hp::SensorChannel::horizontal_force);
  EXPECT_FALSE(hp::sensor_channel_from_string("nose").has_value());
  EXPECT_FALSE(hp::sensor_channel_from_string("strain").has_value());  // one name per channel
  EXPECT_EQ(hp::slot_of(hm::kBodyNode), hp::kBodySlot);
  EXPECT_EQ(hp::slot_of(hm::leg_node(2)), 2);
  EXPECT_EQ(hp::slot_of(7), -1);
}

TEST(Sensors, EveryReadingIsOnItsSixteenBitGrid) {
  hp::World w(robot(), hs::PhysicsConfig{}, {}, 1);
  run(w, 0.5);
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    const hp::LegSensors s = w.leg_sensors(leg);
    const hm::LegJoints q = w.joint_positions(leg);
    for (std::size_t j = 0; j < 3; ++j) {
      EXPECT_TRUE(on_grid(s.angle[j], hp::joint_angle_lsb(j)));
      EXPECT_TRUE(on_grid(s.velocity[j], hp::joint_velocity_lsb(j)));
      EXPECT_NEAR(s.angle[j], q[j], hp::joint_angle_lsb(j) / 2 + 1e-15);
    }
    EXPECT_TRUE(on_grid(s.load, hp::scale::kForce));
    EXPECT_TRUE(on_grid(s.horizontal_force, hp::scale::kForce));
    EXPECT_TRUE(on_grid(s.ankle, hp::scale::kAnkle));
  }
  const hp::BodySensors b = w.body_sensors();
  EXPECT_TRUE(on_grid(b.pitch, hp::scale::kAngle));
  EXPECT_TRUE(on_grid(b.roll, hp::scale::kAngle));
  EXPECT_TRUE(on_grid(b.spine, hp::scale::kAngle));
}

TEST(Sensors, NoiseIsOffByDefaultAndSeededWhenOn) {
  hs::PhysicsConfig noisy;
  noisy.sensor_noise = true;
  hp::World quiet(robot(), hs::PhysicsConfig{}, {}, 1);
  hp::World a(robot(), noisy, {}, 1);
  hp::World b(robot(), noisy, {}, 2);
  double diff_quiet = 0.0, diff_noisy = 0.0, diff_seed = 0.0;
  for (int i = 0; i < 50; ++i) {
    quiet.step_tick(kTick);
    a.step_tick(kTick);
    b.step_tick(kTick);
    diff_quiet += std::abs(quiet.leg_sensors(0).angle.lift - quiet.joint_positions(0).lift);
    diff_noisy += std::abs(a.leg_sensors(0).angle.lift - a.joint_positions(0).lift);
    diff_seed += std::abs(a.leg_sensors(3).load - b.leg_sensors(3).load);
  }
  EXPECT_LT(diff_quiet / 50, hp::scale::kAngle);  // exact but for the quantisation
  EXPECT_GT(diff_noisy / 50, 0.0005);             // sigma 0.002 rad + bias
  EXPECT_LT(diff_noisy / 50, 0.01);
  EXPECT_GT(diff_seed, 0.0);
}

TEST(Faults, SensorStuckBiasNoiseDeadAndClear) {
  hp::World w(robot(), hs::PhysicsConfig{}, {}, 1);
  run(w, 0.5);
  const double load = w.leg_sensors(2).load;
  ASSERT_GT(load, 1.0);

  ASSERT_TRUE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::load,
                                 hs::SensorFaultKind::stuck, 12.5));
  run(w, 0.1);
  EXPECT_DOUBLE_EQ(w.leg_sensors(2).load, 12.5);
  // Stuck at its last reading (value NaN), while the leg is lifted.
  ASSERT_TRUE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::joint_angle,
                                 hs::SensorFaultKind::stuck));
  const hm::LegJoints frozen = w.leg_sensors(2).angle;
  ASSERT_EQ(w.set_leg_command(
                2, hp::full_power_command(
                       robot(), hm::lifted_joints(robot(), 2, 0.0, robot().clearance, 0.05))),
            hp::CommandStatus::accepted);
  run(w, 0.5);
  EXPECT_EQ(w.leg_sensors(2).angle, frozen);
  EXPECT_GT(w.joint_positions(2).lift, frozen.lift + 0.1);  // the joint itself moved

  ASSERT_TRUE(
      w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::all, hs::SensorFaultKind::clear));
  run(w, 0.1);
  EXPECT_NEAR(w.leg_sensors(2).angle.lift, w.joint_positions(2).lift, hp::scale::kAngle);

  ASSERT_TRUE(
      w.set_sensor_fault(hm::leg_node(4), hp::SensorChannel::ankle, hs::SensorFaultKind::dead));
  ASSERT_TRUE(
      w.set_sensor_fault(hm::leg_node(4), hp::SensorChannel::load, hs::SensorFaultKind::bias, 3.0));
  const double load4 = w.leg_sensors(4).load;
  run(w, 0.1);
  EXPECT_EQ(w.leg_sensors(4).ankle, 0.0);
  EXPECT_NEAR(w.leg_sensors(4).load, load4 + 3.0, 0.5);

  ASSERT_TRUE(w.set_sensor_fault(hm::kBodyNode, hp::SensorChannel::inclinometer,
                                 hs::SensorFaultKind::noise, 0.1));
  double spread = 0.0;
  for (int i = 0; i < 20; ++i) {
    w.step_tick(kTick);
    spread += std::abs(w.body_sensors().pitch - w.telemetry().pitch);
  }
  EXPECT_GT(spread / 20, 0.02);

  // Channels a node lacks, and bad nodes, are refused.
  EXPECT_FALSE(w.set_sensor_fault(hm::leg_node(0), hp::SensorChannel::inclinometer,
                                  hs::SensorFaultKind::dead));
  EXPECT_FALSE(
      w.set_sensor_fault(hm::kBodyNode, hp::SensorChannel::ankle, hs::SensorFaultKind::dead));
  EXPECT_FALSE(w.set_sensor_fault(9, hp::SensorChannel::all, hs::SensorFaultKind::dead));
  EXPECT_FALSE(w.set_sensor_fault(hm::leg_node(0), hp::SensorChannel::load,
                                  hs::SensorFaultKind::bias, std::nan("")));
}

// One pot of a leg's joint channel: the swing pot stuck, the lift and extension pots read
// on; clearing it clears that pot only; a joint on a channel without one reading per joint
// is refused.
TEST(Faults, OnePotStuckAloneTheOthersReadOn) {
  hp::World w(robot(), hs::PhysicsConfig{}, {}, 1);
  run(w, 0.5);
  ASSERT_TRUE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::joint_angle,
                                 hs::SensorFaultKind::stuck, std::nan(""), hs::JointId::swing));
  ASSERT_TRUE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::joint_angle,
                                 hs::SensorFaultKind::bias, 0.2, hs::JointId::extension));
  const hm::LegJoints frozen = w.leg_sensors(2).angle;
  hm::LegJoints target = hm::lifted_joints(robot(), 2, 0.03, robot().clearance, 0.05);
  ASSERT_EQ(w.set_leg_command(2, hp::full_power_command(robot(), target)),
            hp::CommandStatus::accepted);
  run(w, 0.5);
  const hm::LegJoints now = w.joint_positions(2);
  ASSERT_GT(std::abs(now.swing - frozen.swing), 0.05) << "the swing joint itself moved";
  EXPECT_EQ(w.leg_sensors(2).angle.swing, frozen.swing);
  EXPECT_NEAR(w.leg_sensors(2).angle.lift, now.lift, 2 * hp::scale::kAngle);
  EXPECT_NEAR(w.leg_sensors(2).angle.extension, now.extension + 0.2, 2 * hp::scale::kExtension);
  ASSERT_TRUE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::joint_angle,
                                 hs::SensorFaultKind::clear, 0.0, hs::JointId::swing));
  run(w, 0.1);
  EXPECT_NEAR(w.leg_sensors(2).angle.swing, w.joint_positions(2).swing, 2 * hp::scale::kAngle);
  EXPECT_NEAR(w.leg_sensors(2).angle.extension, w.joint_positions(2).extension + 0.2,
              2 * hp::scale::kExtension)
      << "the extension pot's own fault stays";
  EXPECT_FALSE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::load,
                                  hs::SensorFaultKind::dead, 0.0, hs::JointId::lift));
  EXPECT_FALSE(w.set_sensor_fault(hm::leg_node(2), hp::SensorChannel::all,
                                  hs::SensorFaultKind::dead, 0.0, hs::JointId::lift));
}

TEST(Faults, ScenarioFaultsApply) {
  hp::World w(robot(), hs::PhysicsConfig{}, {}, 1);
  hs::Fault f;
  f.action = hs::FaultAction::sensor;
  f.target = "R1";
  f.channel = "ankle";
  f.sensor_kind = hs::SensorFaultKind::stuck;
  f.value = 0.004;
  ASSERT_TRUE(w.apply_fault(f));
  w.step_tick(kTick);
  EXPECT_NEAR(w.leg_sensors(3).ankle, 0.004, hp::scale::kAnkle);
  f.action = hs::FaultAction::joint;
  f.target = "body";
  f.joint = hs::JointId::spine;
  f.joint_kind = hs::JointFaultKind::locked;
  EXPECT_TRUE(w.apply_fault(f));
  f.target = "L1";  // a leg has no spine
  EXPECT_FALSE(w.apply_fault(f));
  f.action = hs::FaultAction::kill;
  EXPECT_FALSE(w.apply_fault(f));
}

TEST(Faults, LimpLegDropsLockedJointHoldsClearRecovers) {
  hp::World w(robot(), hs::PhysicsConfig{}, {}, 1);
  run(w, 0.3);
  // Lift L1, then its lift joint goes limp: the leg falls back down.
  ASSERT_EQ(w.set_leg_command(
                0, hp::full_power_command(
                       robot(), hm::lifted_joints(robot(), 0, 0.0, robot().clearance, 0.05))),
            hp::CommandStatus::accepted);
  run(w, 0.6);
  const double lifted = w.joint_positions(0).lift;
  ASSERT_FALSE(w.telemetry().contact[0]);
  ASSERT_TRUE(w.set_joint_fault(hm::leg_node(0), hs::JointId::lift, hs::JointFaultKind::limp));
  run(w, 0.6);
  EXPECT_LT(w.joint_positions(0).lift, lifted - 0.1);
  EXPECT_GE(w.joint_positions(0).lift, robot().lift.min - 0.02);  // the range still holds
  // Clear: the servo takes the leg back up.
  ASSERT_TRUE(w.set_joint_fault(hm::leg_node(0), hs::JointId::lift, hs::JointFaultKind::clear));
  run(w, 1.0);
  EXPECT_NEAR(w.joint_positions(0).lift, lifted, 0.01);

  // Locked swing ignores commands.
  ASSERT_TRUE(w.set_joint_fault(hm::leg_node(0), hs::JointId::swing, hs::JointFaultKind::locked));
  const double swing = w.joint_positions(0).swing;
  ASSERT_EQ(w.set_leg_command(0, hp::full_power_command(
                                     robot(), hm::lifted_joints(robot(), 0, robot().aep_offset()))),
            hp::CommandStatus::accepted);
  run(w, 0.5);
  EXPECT_NEAR(w.joint_positions(0).swing, swing, 0.005);
  ASSERT_TRUE(w.set_joint_fault(hm::leg_node(0), hs::JointId::swing, hs::JointFaultKind::clear));
  run(w, 0.8);
  EXPECT_NEAR(w.joint_positions(0).swing, hm::lifted_joints(robot(), 0, robot().aep_offset()).swing,
              0.01);

  EXPECT_FALSE(w.set_joint_fault(hm::kBodyNode, hs::JointId::lift, hs::JointFaultKind::limp));
  EXPECT_FALSE(w.set_joint_fault(7, hs::JointId::lift, hs::JointFaultKind::limp));
}

TEST(Faults, AbsentNodeHoldsOrGoesLimp) {
  for (auto policy :
       {hs::PhysicsConfig::AbsentPolicy::hold, hs::PhysicsConfig::AbsentPolicy::limp}) {
    hs::PhysicsConfig cfg;
    cfg.absent_policy = policy;
    hp::World w(robot(), cfg, {}, 1);
    run(w, 0.3);
    ASSERT_EQ(
        w.set_leg_command(5, hp::full_power_command(robot(), hm::lifted_joints(robot(), 5, 0.0))),
        hp::CommandStatus::accepted);
    run(w, 0.6);
    const double lifted = w.joint_positions(5).lift;
    w.set_node_absent(hm::leg_node(5), true);
    EXPECT_TRUE(w.node_absent(hm::leg_node(5)));
    run(w, 0.6);
    if (policy == hs::PhysicsConfig::AbsentPolicy::hold) {
      EXPECT_NEAR(w.joint_positions(5).lift, lifted, 0.005);
    } else {
      EXPECT_LT(w.joint_positions(5).lift, lifted - 0.1);
    }
    w.set_node_absent(hm::leg_node(5), false);
    run(w, 1.0);
    EXPECT_NEAR(w.joint_positions(5).lift, lifted, 0.01);
  }
}
