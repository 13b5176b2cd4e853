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
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 100000).period_ticks, 10u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 100000).target_offset_ticks, 2u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 50000).target_offset_ticks, 4u);
  // Never later than the last tick of the period.
  EXPECT_EQ(ctl::satellite_schedule(p, 0.1, 5000).target_offset_ticks, 9u);
  EXPECT_EQ(ctl::satellite_schedule(p, 0.01, 100000).target_offset_ticks, 0u);
}

TEST(LegSatellite, SendsItsSixReadingsOncePerPeriodAndServosToTheLatestTargets) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000);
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
  // Two targets of the lift joint a period apart: the servo goes to the latest and carries
  // the master's last step on, up to one period.
  const auto lift = [&](std::int16_t value) {
    return md::BusFrame{md::kBodyNode, sat.node(), md::kTargetWire,
                        static_cast<std::uint16_t>(value), md::FrameStatus::delivered};
  };
  const std::vector<md::BusFrame> first{lift(1000)};
  const std::vector<md::BusFrame> second{lift(2000)};
  out = sat.step(12, kStanding, first);
  EXPECT_DOUBLE_EQ(out.target[0], ctl::joint_targets({1000, 0, 0})[0]);
  EXPECT_DOUBLE_EQ(out.target[1], kStanding.swing) << "no swing target yet: it holds";
  out = sat.step(22, kStanding, second);
  EXPECT_DOUBLE_EQ(out.target[0], ctl::joint_targets({2000, 0, 0})[0]);
  out = sat.step(27, kStanding, {});
  EXPECT_NEAR(out.target[0], ctl::joint_targets({2500, 0, 0})[0], 1e-12) << "half a period on";
  out = sat.step(40, kStanding, {});
  EXPECT_NEAR(out.target[0], ctl::joint_targets({3000, 0, 0})[0], 1e-12) << "at most a period";
  // A NACK or a frame from another leg is not a target.
  const std::vector<md::BusFrame> noise{
      {md::kBodyNode, sat.node(), md::kTargetWire + 1, 500, md::FrameStatus::nacked},
      {md::node_of(md::Leg::L1), sat.node(), md::kTargetWire + 1, 500, md::FrameStatus::delivered}};
  out = sat.step(41, kStanding, noise);
  EXPECT_DOUBLE_EQ(out.target[1], kStanding.swing);
  EXPECT_EQ(sat.nacks(), 1u);
}

TEST(CentralMaster, RunsTheWholeNetworkAndSendsEveryLegsTargetsAtItsOffset) {
  const ctl::ControllerParams p;
  const ctl::SatelliteSchedule sched = ctl::satellite_schedule(p, 0.1, 100000);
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
