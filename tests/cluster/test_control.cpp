// Fault <-> RunControl conversion (cluster/control.hpp): what `hannibal inject` sends is
// what physics and the bus apply, and a sample with values outside their range is
// rejected, never cast and used.
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <gtest/gtest.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/types.hpp"

namespace {

namespace cl = hannibal::cluster;
namespace sc = hannibal::scenario;

sc::Fault fault(sc::FaultAction a, const char* target, double t = 1.5) {
  sc::Fault f;
  f.action = a;
  f.target = target;
  f.t = t;
  return f;
}

TEST(Control, SensorFaultRoundTrip) {
  sc::Fault f = fault(sc::FaultAction::sensor, "L2");
  f.sensor_kind = sc::SensorFaultKind::bias;
  f.channel = "ankle";
  f.value = 0.25;
  const auto samples = cl::to_control(f);
  ASSERT_EQ(samples.size(), 1U);
  EXPECT_EQ(samples[0].target, 2);
  const auto back = cl::physics_fault(samples[0]);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->action, sc::FaultAction::sensor);
  EXPECT_EQ(back->target, "L2");
  EXPECT_EQ(back->sensor_kind, sc::SensorFaultKind::bias);
  EXPECT_EQ(back->channel, "ankle");
  EXPECT_DOUBLE_EQ(back->value, 0.25);
  EXPECT_DOUBLE_EQ(back->t, 1.5);
  EXPECT_FALSE(cl::bus_fault(samples[0]));
}

TEST(Control, OnePotSensorFaultRoundTrip) {
  sc::Fault f = fault(sc::FaultAction::sensor, "R1");
  f.sensor_kind = sc::SensorFaultKind::stuck;
  f.channel = "joint_angle";
  f.sensor_joint = sc::JointId::swing;
  const auto back = cl::physics_fault(cl::to_control(f).at(0));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->sensor_joint, sc::JointId::swing);
  f.sensor_joint.reset();
  const auto all = cl::physics_fault(cl::to_control(f).at(0));
  ASSERT_TRUE(all);
  EXPECT_FALSE(all->sensor_joint.has_value()) << "every pot";
  auto bad = cl::to_control(f).at(0);
  bad.ivalue2 = 9;
  EXPECT_FALSE(cl::physics_fault(bad)) << "no joint 8";
  bad.ivalue2 = 4;
  EXPECT_FALSE(cl::physics_fault(bad)) << "a leg's pot, never the spine";
  bad.ivalue2 = std::numeric_limits<std::int32_t>::min();
  EXPECT_FALSE(cl::physics_fault(bad)) << "negative, and not decremented past its range";
}

TEST(Control, JointFaultRoundTrip) {
  sc::Fault f = fault(sc::FaultAction::joint, "body");
  f.joint_kind = sc::JointFaultKind::limp;
  f.joint = sc::JointId::spine;
  const auto back = cl::physics_fault(cl::to_control(f).at(0));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->target, "body");
  EXPECT_EQ(back->joint_kind, sc::JointFaultKind::limp);
  EXPECT_EQ(back->joint, sc::JointId::spine);
}

TEST(Control, WireFaultRoundTripGoesToTheWiresHost) {
  sc::Fault f = fault(sc::FaultAction::wire, "R2.step.hold");
  f.wire_kind = sc::WireFaultKind::delay;
  f.value = 7;
  const auto samples = cl::to_control(f);
  ASSERT_EQ(samples.size(), 1U);
  EXPECT_EQ(samples[0].kind, hannibal_msg_CONTROL_WIRE_FAULT);
  EXPECT_EQ(samples[0].target, 5) << "R2's node";
  const auto back = cl::wire_fault(samples[0]);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->action, sc::FaultAction::wire);
  EXPECT_EQ(back->target, "R2.step.hold");
  EXPECT_EQ(back->wire_kind, sc::WireFaultKind::delay);
  EXPECT_DOUBLE_EQ(back->value, 7);
  EXPECT_DOUBLE_EQ(back->t, 1.5);
  EXPECT_FALSE(cl::physics_fault(samples[0]));
  EXPECT_FALSE(cl::bus_fault(samples[0]));
  // values no scenario holds, and a sample addressed to another node, are refused
  auto bad = samples[0];
  bad.fvalue = 101;
  EXPECT_FALSE(cl::wire_fault(bad));
  bad = samples[0];
  bad.ivalue = 9;
  EXPECT_FALSE(cl::wire_fault(bad));
  bad = samples[0];
  bad.target = 1;
  EXPECT_FALSE(cl::wire_fault(bad));
  bad = samples[0];
  std::memcpy(bad.text, "R2.step", 8);
  EXPECT_FALSE(cl::wire_fault(bad));
}

TEST(Control, BusFaultOneSamplePerKnob) {
  sc::Fault f = fault(sc::FaultAction::bus, "");
  f.bus_loss = 0.3;
  f.bus_latency_ms = 20.0;
  const auto samples = cl::to_control(f);
  ASSERT_EQ(samples.size(), 2U);
  const auto a = cl::bus_fault(samples[0]);
  const auto b = cl::bus_fault(samples[1]);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->bus_loss.value_or(-1), 0.3);
  EXPECT_EQ(b->bus_latency_ms.value_or(-1), 20.0);
  EXPECT_FALSE(cl::physics_fault(samples[0]));
}

TEST(Control, PartitionAndHealUseProcessNames) {
  const auto p = cl::bus_fault(cl::to_control(fault(sc::FaultAction::partition, "leg_R3")).at(0));
  const auto h = cl::bus_fault(cl::to_control(fault(sc::FaultAction::heal, "leg_R3")).at(0));
  ASSERT_TRUE(p && h);
  EXPECT_EQ(p->action, sc::FaultAction::partition);
  EXPECT_EQ(p->target, "leg_R3");
  EXPECT_EQ(h->action, sc::FaultAction::heal);
}

TEST(Control, ProcessFaultsAreTheLaunchers) {
  EXPECT_THROW(cl::to_control(fault(sc::FaultAction::kill, "leg_L1")), std::invalid_argument);
}

TEST(Control, OutOfRangeSamplesAreRejected) {
  sc::Fault f = fault(sc::FaultAction::joint, "L1");
  hannibal_msg_RunControl c = cl::to_control(f).at(0);
  c.ivalue = 7;  // no such joint fault kind
  EXPECT_FALSE(cl::physics_fault(c));
  c = cl::to_control(f).at(0);
  c.ivalue2 = -1;  // no such joint
  EXPECT_FALSE(cl::physics_fault(c));
  c = cl::to_control(f).at(0);
  c.target = 42;  // no such node
  EXPECT_FALSE(cl::physics_fault(c));
  c = cl::to_control(f).at(0);
  c.t = std::nan("");
  EXPECT_FALSE(cl::physics_fault(c));

  sc::Fault s = fault(sc::FaultAction::sensor, "L1");
  c = cl::to_control(s).at(0);
  std::memset(c.text, 'x', sizeof c.text);  // no terminator
  EXPECT_FALSE(cl::physics_fault(c));
  c = cl::to_control(s).at(0);
  c.ivalue = 99;
  EXPECT_FALSE(cl::physics_fault(c));

  c = cl::to_control(fault(sc::FaultAction::partition, "body")).at(0);
  c.ivalue = 2;
  EXPECT_FALSE(cl::bus_fault(c));
  sc::Fault b = fault(sc::FaultAction::bus, "");
  b.bus_loss = 0.1;
  c = cl::to_control(b).at(0);
  c.fvalue = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(cl::bus_fault(c));
  std::strcpy(c.text, "no_such_knob");
  c.fvalue = 1.0;
  EXPECT_FALSE(cl::bus_fault(c));
}

TEST(Control, NodeExitedRoundTripAndOnlyForAControllerNode) {
  const hannibal_msg_RunControl c = cl::node_exited_control(5, "killed by signal 9", 1.25e9);
  const auto e = cl::node_exit(c);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->node, 5);
  EXPECT_EQ(e->detail, "killed by signal 9");
  EXPECT_DOUBLE_EQ(e->wall_time, 1.25e9);
  // Not a fault of physics or the bus.
  EXPECT_FALSE(cl::physics_fault(c));
  EXPECT_FALSE(cl::bus_fault(c));

  hannibal_msg_RunControl bad = c;
  bad.target = 7;  // physics' status key, not a controller
  EXPECT_FALSE(cl::node_exit(bad));
  bad = c;
  bad.fvalue = std::nan("");
  EXPECT_FALSE(cl::node_exit(bad));
  bad = c;
  std::memset(bad.text, 'x', sizeof bad.text);  // not terminated
  EXPECT_FALSE(cl::node_exit(bad));
  bad = c;
  bad.kind = hannibal_msg_CONTROL_PARTITION;
  EXPECT_FALSE(cl::node_exit(bad));
}

TEST(Topics, OnePerNodeAndStream) {
  EXPECT_EQ(cl::topics::leg_sensors(1), "hannibal_sensors_L1");
  EXPECT_EQ(cl::topics::body_sensors(), "hannibal_sensors_body");
  EXPECT_EQ(cl::topics::leg_command(6), "hannibal_command_R3");
  EXPECT_EQ(cl::topics::bus_transmit(0), "hannibal_bus_tx_body");
  EXPECT_EQ(cl::topics::bus_delivery(4), "hannibal_bus_rx_R1");
}

}  // namespace
