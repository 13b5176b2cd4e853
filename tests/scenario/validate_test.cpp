// The pure validators: what the parser accepts they accept, and values that no parse can
// produce (wire integers cast to enums, NaN, out-of-range knobs) they reject by name.
#include "hannibal/scenario/validate.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hannibal/scenario/parse.hpp"

using namespace hannibal::scenario;

namespace {

TEST(Validate, AcceptsWhatTheParserProduces) {
  for (const char* text : {"{t: 1, kill: leg_L1}", "{t: 2, pause: physics}", "{t: 3, heal: body}",
                           "{t: 0, sensor: {leg: L1, kind: stuck, channel: ankle, value: -3}}",
                           "{t: 4, sensor: {leg: body, kind: clear, channel: spine}}",
                           "{t: 5, joint: {leg: body, joint: spine, kind: limp}}",
                           "{t: 3600, bus: {loss: 1, duty_cap: 1, bitrate_bps: 1000}}",
                           "{t: 1, wire: {name: L2.step.hold, kind: cut}}",
                           "{t: 1, wire: {name: body.speed.M, kind: stuck, value: -32768}}",
                           "{t: 1, wire: {name: R3.step.hold, kind: delay, value: 100}}"}) {
    EXPECT_EQ(check_fault(parse_fault_text(text, "<fault>")), "") << text;
  }
}

TEST(Validate, RejectsValuesNoParseProduces) {
  Fault f = parse_fault_text("{t: 1, sensor: {leg: L2, kind: noise, value: 0.1}}", "<fault>");
  f.sensor_kind = static_cast<SensorFaultKind>(7);
  EXPECT_NE(check_fault(f).find("sensor fault kind 7"), std::string::npos) << check_fault(f);
  f.sensor_kind = SensorFaultKind::bias;
  f.value = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(check_fault(f).find("value"), std::string::npos);
  f.value = 0.0;
  f.channel = "spine";
  EXPECT_NE(check_fault(f).find("legs have no 'spine' channel"), std::string::npos)
      << check_fault(f);
  f.channel = "all";
  f.t = -1.0;
  EXPECT_NE(check_fault(f).find("t: expected"), std::string::npos);
  f.t = 1.0;
  f.target = "?";
  EXPECT_NE(check_fault(f).find("target"), std::string::npos);

  Fault j = parse_fault_text("{t: 1, joint: {leg: R1, joint: swing, kind: locked}}", "<fault>");
  j.joint = static_cast<JointId>(-1);
  EXPECT_NE(check_fault(j).find("no joint -1"), std::string::npos) << check_fault(j);
  j.joint = JointId::spine;
  EXPECT_NE(check_fault(j).find("spine joint belongs to body"), std::string::npos);

  Fault b = parse_fault_text("{t: 1, bus: {loss: 0.5}}", "<fault>");
  b.bus_duty_cap = 0.0;
  EXPECT_NE(check_fault(b).find("duty_cap: expected a number in (0, 1]"), std::string::npos)
      << check_fault(b);
  b.bus_duty_cap.reset();
  b.bus_loss = std::numeric_limits<double>::infinity();
  EXPECT_NE(check_fault(b).find("loss"), std::string::npos);
  b.bus_loss.reset();
  EXPECT_EQ(check_fault(b), "expected at least one bus knob");

  Fault a = parse_fault_text("{t: 1, kill: body}", "<fault>");
  a.action = static_cast<FaultAction>(42);
  EXPECT_NE(check_fault(a).find("no fault action 42"), std::string::npos);
}

TEST(Validate, WireFaultsFromElsewhere) {
  Fault w = parse_fault_text("{t: 1, wire: {name: L2.step.hold, kind: noise, value: 9}}", "<f>");
  EXPECT_EQ(check_fault(w), "");
  w.value = 0.5;
  EXPECT_NE(check_fault(w).find("value: expected an integer in [1, 32767]"), std::string::npos)
      << check_fault(w);
  w.value = 9;
  w.wire_kind = static_cast<WireFaultKind>(9);
  EXPECT_NE(check_fault(w).find("no wire fault kind 9"), std::string::npos);
  w.wire_kind = WireFaultKind::cut;
  EXPECT_NE(check_fault(w).find("takes no value"), std::string::npos);
  w.value = 0;
  EXPECT_EQ(check_fault(w), "");
  for (const char* bad :
       {"L2.step", "L2.step.hold.x", "L2..hold", "Q1.step.hold", "L2.st ep.hold", ""}) {
    w.target = bad;
    EXPECT_NE(check_fault(w).find("name: "), std::string::npos) << bad;
  }
  EXPECT_EQ(wire_host("L2.step.hold"), "L2");
  EXPECT_EQ(wire_fault_kind_from(4), WireFaultKind::clear);
  EXPECT_FALSE(wire_fault_kind_from(5));
}

TEST(Validate, EnumsFromWireIntegers) {
  EXPECT_EQ(sensor_fault_kind_from(4), SensorFaultKind::clear);
  EXPECT_FALSE(sensor_fault_kind_from(5));
  EXPECT_FALSE(sensor_fault_kind_from(-1));
  EXPECT_EQ(joint_fault_kind_from(1), JointFaultKind::limp);
  EXPECT_FALSE(joint_fault_kind_from(3));
  EXPECT_EQ(joint_from(3), JointId::spine);
  EXPECT_FALSE(joint_from(4));
}

TEST(Validate, BusKnobRangesAreTheParsersRanges) {
  for (const BusKnob& k : kBusKnobs) {
    EXPECT_EQ(bus_knob(k.name), &k);
    EXPECT_TRUE(in_range(k, k.hi)) << k.name;
    EXPECT_EQ(in_range(k, k.lo), !k.lo_open) << k.name;
    EXPECT_FALSE(in_range(k, std::nan(""))) << k.name;
    const std::string text =
        "{t: 1, bus: {" + std::string(k.name) + ": " + std::to_string(k.hi * 1.5 + 1) + "}}";
    EXPECT_THROW(parse_fault_text(text, "<fault>"), ScenarioError) << text;
  }
  EXPECT_EQ(bus_knob("queue_limit"), nullptr);
  EXPECT_EQ(range_text(*bus_knob("duty_cap")), "(0, 1]");
}

}  // namespace
