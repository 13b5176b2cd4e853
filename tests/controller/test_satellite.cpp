// The centralised hosting's two ends (controller/satellite.hpp): when the satellites send
// their readings and the master its targets, what the frames carry, and how a satellite
// servos between updates.
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/controller/satellite.hpp"

namespace {

namespace ctl = hannibal::controller;
namespace md = hannibal::model;

const ctl::LegReadings kStanding{0.1, -0.2, 0.15, 4.5, 0.0, 0.0005};

TEST(SatelliteSchedule, TargetsFollowTheReadingsByTheirTimeOnTheBus) {
  const ctl::ControllerParams p;
  // 36 readings x 47 bits: 16.9 ms at 100 kbit/s -> 2 ticks; 33.8 ms at 50 kbit/s -> 4.
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1).period_ticks, 10u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1).target_offset_ticks, 2u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 50000, 1.0, 0.1).target_offset_ticks, 4u);
  // Never later than the last tick of the period.
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 5000, 1.0, 0.1).target_offset_ticks, 9u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.01, 100000, 1.0, 0.1).target_offset_ticks, 0u);
  // A touch-down's three frames go between the periods only when they fit the duty cap with
  // the exchange: (54 + 3 legs x 3) x 47 bits is 29.6 ms at 100 kbit/s, 34.8 ms at 85.
  EXPECT_TRUE(ctl::satellite_schedule(p, 0.1, 100000, 0.30, 0.1).touchdown_frames);
  EXPECT_FALSE(ctl::satellite_schedule(p, 0.1, 85000, 0.30, 0.1).touchdown_frames);
}

TEST(LegSatellite, SendsItsSixReadingsOncePerPeriodAndServosToTheLatestTargets) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1);
  ctl::LegSatellite sat(p, "L2", sched);
  ASSERT_EQ(sat.node(), md::node_of(md::Leg::L2));
  // Before any target: the joints hold where they are.
  ctl::LegCommandOut out = sat.step(0, kStanding, {});
  EXPECT_DOUBLE_EQ(out.target[0], kStanding.lift);
  EXPECT_DOUBLE_EQ(out.target[2], kStanding.extension);
  ASSERT_EQ(sat.transmit().size(), 6u);
  const ctl::LegSensorValues v = ctl::sensor_values(kStanding);
  for (std::size_t i = 0; i < 6; ++i) {
    const md::BusFrame& f = sat.transmit()[i];
    EXPECT_EQ(f.src, sat.node());
    EXPECT_EQ(f.dst, md::kBodyNode);
    EXPECT_EQ(f.wire, md::kSensorWire + i);
    EXPECT_EQ(md::message_class(f.wire), md::MessageClass::sensor);
    EXPECT_EQ(static_cast<std::int16_t>(f.value), v[i]);
  }
  for (std::uint32_t k = 1; k < 10; ++k) {
    sat.step(k, kStanding, {});
    EXPECT_TRUE(sat.transmit().empty()) << k;
  }
  sat.step(10, kStanding, {});
  EXPECT_EQ(sat.transmit().size(), 6u);
  // Two targets of the lift joint a period apart (due at ticks 12 and 22, each arriving a
  // tick later): the servo ramps from where it is to where the master's last step leads a
  // period after the master computed it, then carries that step on, up to two periods.
  const auto lift = [&](std::int16_t value) {
    return md::BusFrame{md::kBodyNode, sat.node(), md::kTargetWire,
                        static_cast<std::uint16_t>(value), md::FrameStatus::delivered};
  };
  const auto lift_rad = [](std::int16_t value) { return ctl::joint_targets({value, 0, 0})[0]; };
  const std::vector<md::BusFrame> first{lift(1000)};
  const std::vector<md::BusFrame> second{lift(2000)};
  out = sat.step(13, kStanding, first);
  EXPECT_DOUBLE_EQ(out.target[0], kStanding.lift) << "the ramp starts where the joint is";
  EXPECT_DOUBLE_EQ(out.target[1], kStanding.swing) << "no swing target yet: it holds";
  out = sat.step(22, kStanding, {});
  EXPECT_NEAR(out.target[0], lift_rad(1000), 1e-12) << "at the first target a period on";
  out = sat.step(23, kStanding, second);
  EXPECT_NEAR(out.target[0], lift_rad(1000), 1e-12) << "no jump when the next one comes";
  out = sat.step(32, kStanding, {});
  EXPECT_NEAR(out.target[0], lift_rad(3000), 1e-12) << "the last step, a period on";
  out = sat.step(37, kStanding, {});
  EXPECT_NEAR(out.target[0], lift_rad(3500), 1e-12) << "carried on";
  out = sat.step(50, kStanding, {});
  EXPECT_NEAR(out.target[0], lift_rad(4000), 1e-12) << "at most two periods";
  // A NACK or a frame from another leg is not a target.
  const std::vector<md::BusFrame> noise{
      {md::kBodyNode, sat.node(), md::kTargetWire + 1, 500, md::FrameStatus::nacked},
      {md::node_of(md::Leg::L1), sat.node(), md::kTargetWire + 1, 500, md::FrameStatus::delivered}};
  out = sat.step(41, kStanding, noise);
  EXPECT_DOUBLE_EQ(out.target[1], kStanding.swing);
  EXPECT_EQ(sat.nacks(), 1u);
}

// A target frame the bus lost: the next one is two periods after the last, and the
// master's step per period is half the difference (not all of it, which would send the
// joint twice as far).
TEST(LegSatellite, AfterALostTargetTheStepIsPerPeriod) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1);
  ctl::LegSatellite sat(p, "L2", sched);
  const auto lift = [&](std::int16_t value) {
    return std::vector<md::BusFrame>{{md::kBodyNode, sat.node(), md::kTargetWire,
                                      static_cast<std::uint16_t>(value),
                                      md::FrameStatus::delivered}};
  };
  const auto lift_rad = [](std::int16_t value) { return ctl::joint_targets({value, 0, 0})[0]; };
  for (std::uint32_t k = 0; k < 13; ++k) sat.step(k, kStanding, {});
  sat.step(13, kStanding, lift(1000));                                 // computed at tick 12
  for (std::uint32_t k = 14; k < 33; ++k) sat.step(k, kStanding, {});  // tick 22's lost
  sat.step(33, kStanding, lift(3000));  // computed at tick 32: 1000 a period
  const ctl::LegCommandOut out = sat.step(42, kStanding, {});
  EXPECT_NEAR(out.target[0], lift_rad(4000), 1e-12) << "a period after tick 32, one step on";
}

// A foot that lands between two periods (after a swing) sends its lift and extension pots
// and its ankle at once, and stops where it landed until the next targets; a supporting
// foot whose ankle flickers does not.
TEST(LegSatellite, ATouchDownAfterASwingIsSentAtOnceAndStopsTheFoot) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1);
  ctl::LegSatellite sat(p, "R1", sched);
  ctl::LegReadings air = kStanding;
  air.ankle = 0.0;
  air.load = 0.0;
  const std::vector<md::BusFrame> lowering{
      {md::kBodyNode, sat.node(), md::kTargetWire, 1000, md::FrameStatus::delivered}};
  const std::vector<md::BusFrame> lower{
      {md::kBodyNode, sat.node(), md::kTargetWire, 600, md::FrameStatus::delivered}};
  // Standing, then a flicker of the ankle shorter than a period: no touch-down.
  for (std::uint32_t k = 0; k < 3; ++k) sat.step(k, kStanding, {});
  sat.step(3, air, lowering);
  sat.step(4, kStanding, {});
  EXPECT_TRUE(sat.transmit().empty()) << "off the ground for a tick only";
  // A swing: off the ground from tick 5, targets lowering the foot.
  for (std::uint32_t k = 5; k < 13; ++k) sat.step(k, air, {});
  sat.step(13, air, lower);
  const ctl::LegCommandOut before = sat.step(16, air, {});
  ctl::LegSatellite in_the_air = sat;
  const ctl::LegCommandOut landed = sat.step(17, kStanding, {});
  ASSERT_EQ(sat.transmit().size(), ctl::LegSatellite::kContactChannels.size());
  const ctl::LegSensorValues v = ctl::sensor_values(kStanding);
  for (std::size_t i = 0; i < sat.transmit().size(); ++i) {
    const md::BusFrame& f = sat.transmit()[i];
    const std::size_t ch = ctl::LegSatellite::kContactChannels[i];
    EXPECT_EQ(f.dst, md::kBodyNode);
    EXPECT_EQ(f.wire, md::kSensorWire + ch);
    EXPECT_EQ(static_cast<std::int16_t>(f.value), v[ch]);
  }
  EXPECT_DOUBLE_EQ(landed.target[0], before.target[0]) << "stopped where it landed";
  EXPECT_LT(in_the_air.step(17, air, {}).target[0], before.target[0]) << "else still lowering";
  const ctl::LegCommandOut later = sat.step(18, kStanding, {});
  EXPECT_TRUE(sat.transmit().empty()) << "once";
  EXPECT_DOUBLE_EQ(later.target[0], landed.target[0]) << "stopped where it landed";
  // The next targets move it again.
  const ctl::LegCommandOut next = sat.step(23, kStanding, lower);
  const ctl::LegCommandOut on = sat.step(28, kStanding, {});
  EXPECT_NE(on.target[0], next.target[0]);
}

TEST(CentralMaster, RunsTheWholeNetworkAndSendsEveryLegsTargetsAtItsOffset) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000, 1.0, 0.1);
  ctl::CentralMaster master(p, sched);
  std::vector<md::BusFrame> readings;
  for (int leg = 0; leg < md::kNumLegs; ++leg) {
    ctl::LegSatellite sat(p, md::kLegNames[static_cast<std::size_t>(leg)], sched);
    sat.step(0, kStanding, {});
    for (md::BusFrame f : sat.transmit()) {
      f.status = md::FrameStatus::delivered;
      readings.push_back(f);
    }
  }
  std::size_t targets = 0;
  for (std::uint32_t k = 0; k < 20; ++k) {
    const double t = k * p.tick_s;
    master.step(k, t, {}, {k == 0 ? std::optional<int>(4) : std::nullopt, 1, 0.0},
                k == 1 ? std::span<const md::BusFrame>(readings) : std::span<const md::BusFrame>());
    if (!sched.targets_due(k)) {
      EXPECT_TRUE(master.transmit().empty()) << k;
      continue;
    }
    ASSERT_EQ(master.transmit().size(), 18u) << k;  // 6 legs x 3 joints
    for (const md::BusFrame& f : master.transmit()) {
      EXPECT_EQ(f.src, md::kBodyNode);
      EXPECT_TRUE(md::is_node(f.dst) && f.dst != md::kBodyNode);
      EXPECT_EQ(md::message_class(f.wire), md::MessageClass::command);
    }
    targets += master.transmit().size();
  }
  EXPECT_EQ(targets, 36u);  // ticks 2 and 12
  // The network is the whole robot's: the legs' oscillators run on the master.
  EXPECT_GT(master.network().afsm_count(), 90u);
  EXPECT_GT(master.leg_state(0).clock, 0);
}

}  // namespace
