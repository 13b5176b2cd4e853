// Samples crossing a process boundary (cluster/sample_checks.hpp): what physics really
// sends passes; a wrong key, a tick after the run, a sim time that is not the tick's, a
// NaN, a reading off its 16-bit grid, an unknown frame status or a frame for someone else
// is refused with its reason.
#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "hannibal/cluster/sample_checks.hpp"

namespace cl = hannibal::cluster;
namespace md = hannibal::model;
using cl::SampleFault;

namespace {

constexpr cl::TickRange kTicks{.last_tick = 2000, .tick_s = 0.01};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

hannibal_msg_LegSensorFrame leg_frame() {
  hannibal_msg_LegSensorFrame f{};
  f.node = 1;
  f.tick = 100;
  f.sim_time = 1.0;
  f.joint_angle[0] = 0.2;
  f.joint_angle[1] = -0.3;
  f.joint_angle[2] = 0.05;
  f.load_vertical = 40.0;
  f.force_horizontal = -2.0;
  f.ankle = 0.001;
  return f;
}

hannibal_msg_BusFrame frame(std::uint8_t src, std::uint8_t dst, hannibal_msg_FrameStatus st) {
  return hannibal_msg_BusFrame{src, dst, 7, 0x1234, st};
}

TEST(SampleChecks, AGenuineLegSensorFramePasses) {
  EXPECT_EQ(cl::check_sensor_frame(leg_frame(), 1, kTicks), SampleFault::none);
}

TEST(SampleChecks, LegSensorFrameFaultsAreNamed) {
  auto f = leg_frame();
  EXPECT_EQ(cl::check_sensor_frame(f, 2, kTicks), SampleFault::wrong_node);
  f.node = 9;
  EXPECT_EQ(cl::check_sensor_frame(f, 9, kTicks), SampleFault::wrong_node);  // not a leg
  f = leg_frame();
  f.tick = 2001;
  f.sim_time = 20.01;
  EXPECT_EQ(cl::check_sensor_frame(f, 1, kTicks), SampleFault::bad_tick);  // after the run
  f = leg_frame();
  f.sim_time = 1.5;
  EXPECT_EQ(cl::check_sensor_frame(f, 1, kTicks), SampleFault::bad_tick);  // not tick 100's
  f = leg_frame();
  f.load_vertical = kNaN;
  EXPECT_EQ(cl::check_sensor_frame(f, 1, kTicks), SampleFault::not_finite);
  f = leg_frame();
  f.ankle = 0.04;  // beyond the ankle channel's ±32.8 mm
  EXPECT_EQ(cl::check_sensor_frame(f, 1, kTicks), SampleFault::out_of_range);
  f = leg_frame();
  f.joint_angle[0] = 4.0;  // beyond ±π
  EXPECT_EQ(cl::check_sensor_frame(f, 1, kTicks), SampleFault::out_of_range);
}

TEST(SampleChecks, BodySensorFrame) {
  hannibal_msg_BodySensorFrame b{};
  b.tick = 3;
  b.sim_time = 0.03;
  b.pitch = 0.01;
  EXPECT_EQ(cl::check_sensor_frame(b, md::kBodyNode, kTicks), SampleFault::none);
  EXPECT_EQ(cl::check_sensor_frame(b, 1, kTicks), SampleFault::wrong_node);
  b.spine = 4.0;  // beyond ±π
  EXPECT_EQ(cl::check_sensor_frame(b, md::kBodyNode, kTicks), SampleFault::out_of_range);
  b.spine = 0.2;
  b.roll = std::numeric_limits<double>::infinity();
  EXPECT_EQ(cl::check_sensor_frame(b, md::kBodyNode, kTicks), SampleFault::not_finite);
}

TEST(SampleChecks, DeliveredFramesComeFromANodeToTheReceiver) {
  SampleFault why = SampleFault::none;
  const auto ok = cl::delivered_frame(frame(2, 1, hannibal_msg_FRAME_DELIVERED), 1, why);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->src, 2);
  EXPECT_EQ(ok->status, md::FrameStatus::delivered);
  EXPECT_TRUE(
      cl::delivered_frame(frame(2, md::kBroadcastNode, hannibal_msg_FRAME_DUPLICATE), 1, why));
  // A NACK goes back to its sender.
  EXPECT_TRUE(cl::delivered_frame(frame(1, 3, hannibal_msg_FRAME_NACKED), 1, why));
  EXPECT_FALSE(cl::delivered_frame(frame(3, 1, hannibal_msg_FRAME_NACKED), 1, why));
  EXPECT_EQ(why, SampleFault::bad_address);
  EXPECT_FALSE(cl::delivered_frame(frame(2, 3, hannibal_msg_FRAME_DELIVERED), 1, why));
  EXPECT_EQ(why, SampleFault::bad_address);  // for someone else
  EXPECT_FALSE(cl::delivered_frame(frame(9, 1, hannibal_msg_FRAME_DELIVERED), 1, why));
  EXPECT_EQ(why, SampleFault::bad_address);  // from a non-node
  EXPECT_FALSE(cl::delivered_frame(frame(2, 1, hannibal_msg_FRAME_QUEUED), 1, why));
  EXPECT_EQ(why, SampleFault::bad_status);  // a receiver never gets a queued frame
  auto bad = frame(2, 1, hannibal_msg_FRAME_DELIVERED);
  const int out_of_enum = 17;
  std::memcpy(&bad.status, &out_of_enum, sizeof bad.status);
  EXPECT_FALSE(cl::delivered_frame(bad, 1, why));
  EXPECT_EQ(why, SampleFault::bad_status);
}

TEST(SampleChecks, CommandsNameAReportNoLaterThanThemselves) {
  hannibal_msg_LegCommand c{};
  c.node = 4;
  c.tick = 10;
  c.report_tick = 7;
  EXPECT_EQ(cl::check_command(c, 4, kTicks), SampleFault::none);
  EXPECT_EQ(cl::check_command(c, 5, kTicks), SampleFault::wrong_node);
  c.max_force[2] = kNaN;
  EXPECT_EQ(cl::check_command(c, 4, kTicks), SampleFault::not_finite);
  c.max_force[2] = 1.0;
  c.report_tick = 11;  // a report from the future
  EXPECT_EQ(cl::check_command(c, 4, kTicks), SampleFault::bad_tick);

  hannibal_msg_BodyCommand b{};
  b.tick = 2000;
  b.report_tick = 2000;
  EXPECT_EQ(cl::check_command(b, kTicks), SampleFault::none);
  b.report_tick = 2001;
  EXPECT_EQ(cl::check_command(b, kTicks), SampleFault::bad_tick);
  b.tick = 2001;
  EXPECT_EQ(cl::check_command(b, kTicks), SampleFault::bad_tick);
}

TEST(SampleChecks, ReportKeyTickAndRanges) {
  hannibal_msg_ControllerReport r{};
  r.node = 4;
  r.tick = 10;
  r.clock = 3;
  EXPECT_EQ(cl::check_report(r, 4, kTicks), SampleFault::none);
  EXPECT_EQ(cl::check_report(r, 5, kTicks), SampleFault::wrong_node);
  r.tick = 2001;
  EXPECT_EQ(cl::check_report(r, 4, kTicks), SampleFault::bad_tick);
  r.tick = 10;
  r.clock = -1;
  EXPECT_EQ(cl::check_report(r, 4, kTicks), SampleFault::out_of_range);
  r.clock = 1;
  const unsigned char two = 2;  // a wire boolean that is neither 0 nor 1
  std::memcpy(&r.recovery, &two, 1);
  EXPECT_EQ(cl::check_report(r, 4, kTicks), SampleFault::out_of_range);
  r.recovery = false;
  r.node = 0;
  r.stages_per_period = cl::kMaxClock + 1;
  EXPECT_EQ(cl::check_report(r, 0, kTicks), SampleFault::out_of_range);
  r.stages_per_period = 4;
  EXPECT_EQ(cl::check_report(r, 0, kTicks), SampleFault::none);
}

TEST(SampleChecks, TransmitBatchKeyAndTick) {
  hannibal_msg_BusTransmitBatch b{};
  b.node = 0;
  b.tick = 5;
  b.sim_time = 0.05;
  EXPECT_EQ(cl::check_transmit_batch(b, 0, kTicks), SampleFault::none);
  EXPECT_EQ(cl::check_transmit_batch(b, 3, kTicks), SampleFault::wrong_node);
  b.sim_time = kNaN;
  EXPECT_EQ(cl::check_transmit_batch(b, 0, kTicks), SampleFault::bad_tick);
}

}  // namespace

namespace {

TEST(SampleChecks, StatusHealthIsReadAsItsInteger) {
  hannibal_msg_Status s{};
  s.node = hannibal_msg_NODE_BUS;
  s.health = hannibal_msg_HEALTH_DONE;
  EXPECT_EQ(cl::health_of(s), hannibal_msg_HEALTH_DONE);
  const int out_of_enum = 9;
  std::memcpy(&s.health, &out_of_enum, sizeof s.health);
  EXPECT_FALSE(cl::health_of(s));
  s.health = hannibal_msg_HEALTH_READY;
  s.node = 42;  // neither a controller, physics nor the bus
  EXPECT_FALSE(cl::health_of(s));
}

}  // namespace
