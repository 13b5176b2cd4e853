#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hannibal/scenario/parse.hpp"

using namespace hannibal::scenario;

namespace {

// Parses `text` expecting a ScenarioError; returns it for the caller to inspect.
ScenarioError error_of(const std::string& text) {
  try {
    parse_scenario(text, "bad.yaml");
  } catch (const ScenarioError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return ScenarioError("", 0, 0, "", "");
}

void expect_error(const std::string& text, int line, const std::string& key,
                  const std::string& fragment) {
  const ScenarioError e = error_of(text);
  EXPECT_EQ(e.file(), "bad.yaml");
  EXPECT_EQ(e.line(), line) << e.what();
  EXPECT_EQ(e.key(), key) << e.what();
  EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.what()).rfind("bad.yaml:" + std::to_string(line) + ":", 0), 0u)
      << e.what();
}

constexpr const char* kFull = R"(name: flat_tripod
duration_s: 20          # sim seconds
seed: 1
mode: lockstep          # or realtime
gait: tripod            # stand | slow_wave | ripple | tripod at t=0
direction: forward      # or backward
commands:               # timeline in sim seconds
  - {t: 8, gait: ripple}
  - {t: 12, turn: 0.3}  # signed turn command, -1..1 (0 = straight)
  - {t: 16, direction: backward}
terrain:                # flat ground if empty; x is metres ahead of the start
  - {type: box, x: 0.6, y: 0.0, length: 0.05, width: 0.40, height: 0.03}
  - {type: gap, x: 0.8, width: 0.05}
  - {type: cliff, x: 1.0, depth: 0.10}
  - {type: slope, x: 0.3, length: 0.6, angle_deg: 10}
bus: {bitrate_bps: 100000, duty_cap: 0.30, latency_ms: 0, jitter_ms: 0, loss: 0.0}
faults:
  - {t: 5, kill: leg_R2}
  - {t: 8, restart: leg_R2}
expect: {min_distance_m: 0.5, no_fall: true}
)";

}  // namespace

TEST(Scenario, DesignExampleParsesWithEveryField) {
  const Scenario s = parse_scenario(kFull, "flat_tripod.yaml");
  EXPECT_EQ(s.name, "flat_tripod");
  EXPECT_DOUBLE_EQ(s.duration_s, 20.0);
  EXPECT_EQ(s.seed, 1u);
  EXPECT_EQ(s.mode, Mode::lockstep);
  EXPECT_EQ(s.gait, Gait::tripod);
  ASSERT_EQ(s.commands.size(), 3u);
  EXPECT_EQ(s.commands[0].gait, Gait::ripple);
  EXPECT_DOUBLE_EQ(*s.commands[1].turn, 0.3);
  EXPECT_EQ(s.commands[2].direction, Direction::backward);
  ASSERT_EQ(s.terrain.size(), 4u);
  EXPECT_EQ(s.terrain[0].type, TerrainType::box);
  EXPECT_DOUBLE_EQ(s.terrain[0].height, 0.03);
  EXPECT_DOUBLE_EQ(s.terrain[1].depth, 0.2) << "gap depth default";
  EXPECT_DOUBLE_EQ(s.terrain[3].angle_deg, 10.0);
  ASSERT_EQ(s.faults.size(), 2u);
  EXPECT_EQ(s.faults[0].action, FaultAction::kill);
  EXPECT_EQ(s.faults[0].target, "leg_R2");
  EXPECT_EQ(s.faults[1].action, FaultAction::restart);
  EXPECT_DOUBLE_EQ(*s.expect.min_distance_m, 0.5);
  EXPECT_TRUE(s.expect.no_fall);
}

TEST(Scenario, DefaultsAreFilledIn) {
  const Scenario s = parse_scenario("name: x\n", "x.yaml");
  EXPECT_DOUBLE_EQ(s.duration_s, 20.0);
  EXPECT_EQ(s.gait, Gait::tripod);
  EXPECT_DOUBLE_EQ(s.bus.bitrate_bps, 100000.0);
  EXPECT_DOUBLE_EQ(s.bus.duty_cap, 0.30);
  EXPECT_DOUBLE_EQ(s.controller.tick_ms, 10.0);
  EXPECT_DOUBLE_EQ(s.controller.stage_s, 0.6);
  EXPECT_DOUBLE_EQ(s.physics.step_ms, 2.0);
  EXPECT_DOUBLE_EQ(parse_scenario("controller: {tick_ms: 5}\n", "x.yaml").physics.step_ms, 1.0)
      << "a tick 2 ms does not divide falls back to 1 ms steps";
  EXPECT_DOUBLE_EQ(parse_scenario("controller: {tick_ms: 6}\n", "x.yaml").physics.step_ms, 2.0);
  const Scenario unnamed = parse_scenario("{}", "dir/my_run.yaml");
  EXPECT_EQ(unnamed.name, "my_run") << "name defaults to the file stem";
}

TEST(Scenario, ResolvedYamlRoundTrips) {
  const Scenario s = parse_scenario(kFull, "flat_tripod.yaml");
  const std::string yaml = to_yaml(s);
  const Scenario again = parse_scenario(yaml, "resolved.yaml");
  EXPECT_EQ(to_yaml(again), yaml);
  EXPECT_NE(yaml.find("queue_limit: 64"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("stage_s: 0.6"), std::string::npos) << yaml;
}

TEST(Scenario, HostingSatellitePeriodAndGuardianShare) {
  const Scenario d = parse_scenario("name: x\n", "x.yaml");
  EXPECT_EQ(d.hosting, Hosting::distributed);
  EXPECT_DOUBLE_EQ(d.satellite_period_ms, 100.0);
  EXPECT_EQ(satellite_period_ticks(d), 10u);
  EXPECT_DOUBLE_EQ(d.bus.node_duty_share, 0.0) << "the guardian is off by default";
  EXPECT_DOUBLE_EQ(parse_scenario("controller: {tick_ms: 6}\n", "x.yaml").satellite_period_ms,
                   102.0)
      << "without the key, the default period is rounded to whole ticks";
  const Scenario c = parse_scenario(
      "hosting: centralised\nsatellite_period_ms: 50\nbus: {node_duty_share: 0.5}\n", "x.yaml");
  EXPECT_EQ(c.hosting, Hosting::centralised);
  EXPECT_EQ(satellite_period_ticks(c), 5u);
  EXPECT_DOUBLE_EQ(c.bus.node_duty_share, 0.5);
  const Scenario again = parse_scenario(to_yaml(c), "resolved.yaml");
  EXPECT_EQ(again.hosting, Hosting::centralised);
  EXPECT_DOUBLE_EQ(again.satellite_period_ms, 50.0);
  EXPECT_DOUBLE_EQ(again.bus.node_duty_share, 0.5);
  expect_error("hosting: central\n", 1, "hosting", "distributed, centralised");
  expect_error("satellite_period_ms: 105\n", 1, "satellite_period_ms",
               "expected a whole number of control ticks (10 ms), got 105");
  expect_error("bus: {node_duty_share: 1.5}\n", 1, "bus.node_duty_share", "got '1.5'");
}

TEST(Scenario, RealtimePriorityIsOffByDefaultAndRoundTrips) {
  EXPECT_EQ(parse_scenario("name: x\n", "x.yaml").lockstep.realtime_priority, 0);
  const Scenario s =
      parse_scenario("name: x\nmode: realtime\nlockstep: {realtime_priority: 40}\n", "x.yaml");
  EXPECT_EQ(s.lockstep.realtime_priority, 40);
  EXPECT_EQ(parse_scenario(to_yaml(s), "resolved.yaml").lockstep.realtime_priority, 40);
}

TEST(Scenario, RealtimePriorityOutOfRangeOrNotAnInteger) {
  expect_error("name: x\nlockstep:\n  realtime_priority: 100\n", 3, "lockstep.realtime_priority",
               "expected an integer in [0, 99], got '100'");
  expect_error("lockstep: {realtime_priority: -1}\n", 1, "lockstep.realtime_priority", "got '-1'");
  expect_error("lockstep: {realtime_priority: high}\n", 1, "lockstep.realtime_priority",
               "expected an integer");
}

TEST(Scenario, YamlSyntaxErrorNamesLine) {
  expect_error("name: x\nbus: {loss: 0.1\n", 3, "", "YAML syntax");
}

TEST(Scenario, UnknownTopLevelKey) {
  expect_error("name: x\ndurration_s: 5\n", 2, "durration_s", "unknown key");
}

TEST(Scenario, UnknownNestedKey) {
  expect_error("bus:\n  bitrate: 5\n", 2, "bus.bitrate", "bitrate_bps");
}

TEST(Scenario, DuplicateKey) {
  expect_error("seed: 1\nseed: 2\n", 2, "seed", "duplicate");
}

TEST(Scenario, WrongTypeNumber) {
  expect_error("duration_s: long\n", 1, "duration_s", "expected a number");
}

TEST(Scenario, WrongTypeInteger) {
  expect_error("seed: 1.5\n", 1, "seed", "expected an integer");
}

TEST(Scenario, WrongTypeBool) {
  expect_error("expect: {no_fall: maybe}\n", 1, "expect.no_fall", "true or false");
}

TEST(Scenario, WrongTypeMapping) {
  expect_error("bus: 5\n", 1, "bus", "expected a mapping");
}

TEST(Scenario, WrongTypeList) {
  expect_error("commands: {t: 1}\n", 1, "commands", "expected a list");
}

TEST(Scenario, OutOfRangeValue) {
  expect_error("bus: {loss: 1.5}\n", 1, "bus.loss", "[0, 1]");
}

TEST(Scenario, OutOfRangeTurn) {
  expect_error("turn: -2\n", 1, "turn", "[-1, 1]");
}

TEST(Scenario, NonPositiveDuration) {
  expect_error("duration_s: 0\n", 1, "duration_s", "(0, 3600]");
}

TEST(Scenario, BadEnum) {
  expect_error("gait: gallop\n", 1, "gait", "stand, slow_wave, ripple, tripod");
}

TEST(Scenario, CommandAfterEnd) {
  expect_error("duration_s: 5\ncommands:\n  - {t: 6, gait: ripple}\n", 3, "commands[0].t",
               "[0, 5]");
}

TEST(Scenario, CommandWithoutAction) {
  expect_error("commands:\n  - {t: 1}\n", 2, "commands[0]", "at least one");
}

TEST(Scenario, MissingRequiredTerrainField) {
  expect_error("terrain:\n  - {type: box, x: 0.5, length: 0.1, width: 0.2}\n", 2,
               "terrain[0].height", "missing");
}

TEST(Scenario, TerrainKeyOfAnotherType) {
  expect_error("terrain:\n  - {type: cliff, x: 1, depth: 0.1, height: 3}\n", 2, "terrain[0].height",
               "unknown key");
}

TEST(Scenario, HillsParseWithTheirDefaultsAndRoundTrip) {
  const Scenario s = parse_scenario(
      "terrain:\n  - {type: hills, x: 0.3, length: 2, amplitude: 0.01, wavelength: 0.5}\n"
      "  - {type: hills, x: 3, y: -0.2, length: 1, width: 0.6, amplitude: 0.02, "
      "wavelength: 0.3, seed: 9}\n",
      "h.yaml");
  ASSERT_EQ(s.terrain.size(), 2u);
  const TerrainFeature& h = s.terrain[0];
  EXPECT_EQ(h.type, TerrainType::hills);
  EXPECT_EQ(to_string(h.type), "hills");
  EXPECT_DOUBLE_EQ(h.x, 0.3);
  EXPECT_DOUBLE_EQ(h.y, 0.0);
  EXPECT_DOUBLE_EQ(h.length, 2.0);
  EXPECT_DOUBLE_EQ(h.width, kHillsDefaultWidth) << "width default filled in";
  EXPECT_DOUBLE_EQ(h.amplitude, 0.01);
  EXPECT_DOUBLE_EQ(h.wavelength, 0.5);
  EXPECT_EQ(h.seed, 0u);
  EXPECT_DOUBLE_EQ(s.terrain[1].y, -0.2);
  EXPECT_DOUBLE_EQ(s.terrain[1].width, 0.6);
  EXPECT_EQ(s.terrain[1].seed, 9u);
  const std::string yaml = to_yaml(s);
  const Scenario again = parse_scenario(yaml, "resolved.yaml");
  EXPECT_EQ(to_yaml(again), yaml);
  ASSERT_EQ(again.terrain.size(), 2u);
  EXPECT_DOUBLE_EQ(again.terrain[1].amplitude, 0.02);
  EXPECT_DOUBLE_EQ(again.terrain[1].wavelength, 0.3);
  EXPECT_EQ(again.terrain[1].seed, 9u);
}

TEST(Scenario, BadHills) {
  const std::string head = "terrain:\n  - {type: hills, x: 0.3, length: 2, ";
  expect_error(head + "wavelength: 0.5}\n", 2, "terrain[0].amplitude", "missing");
  expect_error(head + "amplitude: 0.01}\n", 2, "terrain[0].wavelength", "missing");
  expect_error(head + "amplitude: -0.01, wavelength: 0.5}\n", 2, "terrain[0].amplitude",
               "got '-0.01'");
  expect_error(head + "amplitude: 0, wavelength: 0.5}\n", 2, "terrain[0].amplitude", "(0, 0.5]");
  expect_error(head + "amplitude: .nan, wavelength: 0.5}\n", 2, "terrain[0].amplitude", "finite");
  expect_error(head + "amplitude: 0.01, wavelength: .inf}\n", 2, "terrain[0].wavelength", "finite");
  expect_error(head + "amplitude: 0.01, wavelength: 0.01}\n", 2, "terrain[0].wavelength",
               "[0.05, 50]");
  expect_error(head + "amplitude: 0.01, wavelength: 0.5, width: -1}\n", 2, "terrain[0].width",
               "got '-1'");
  expect_error(head + "amplitude: 0.01, wavelength: 0.5, height: 1}\n", 2, "terrain[0].height",
               "unknown key");
  expect_error("terrain:\n  - {type: hills, length: 2, amplitude: 0.01, wavelength: 0.5}\n", 2,
               "terrain[0].x", "missing");
  expect_error("terrain:\n  - {type: hill, x: 1}\n", 2, "terrain[0].type", "hills");
}

TEST(Scenario, UnknownProcessInFault) {
  expect_error("faults:\n  - {t: 1, kill: leg_X9}\n", 2, "faults[0].kill", "process name");
}

TEST(Scenario, FaultWithTwoActions) {
  expect_error("faults:\n  - {t: 1, kill: leg_R2, restart: leg_R2}\n", 2, "faults[0]",
               "exactly one action");
}

TEST(Scenario, SensorAndJointFaults) {
  const Scenario s = parse_scenario(
      "faults:\n  - {t: 1, sensor: {leg: L2, kind: stuck, channel: ankle, value: 0.01}}\n"
      "  - {t: 2, joint: {leg: R3, joint: lift, kind: limp}}\n  - {t: 3, bus: {loss: 0.2}}\n",
      "f.yaml");
  ASSERT_EQ(s.faults.size(), 3u);
  EXPECT_EQ(s.faults[0].sensor_kind, SensorFaultKind::stuck);
  EXPECT_EQ(s.faults[0].channel, "ankle");
  EXPECT_EQ(s.faults[1].joint_kind, JointFaultKind::limp);
  EXPECT_EQ(s.faults[1].target, "R3");
  EXPECT_DOUBLE_EQ(*s.faults[2].bus_loss, 0.2);
  expect_error("faults:\n  - {t: 2, joint: {leg: R3, joint: spine, kind: limp}}\n", 2,
               "faults[0].joint.joint", "spine");
}

// One pot (or tachometer) of a leg: `joint` on the joint_angle and joint_velocity channels
// only, and one of the leg's three joints; it survives the run directory's scenario.yaml.
TEST(Scenario, ASensorFaultOnOneJointsReading) {
  const Scenario s = parse_scenario(
      "faults:\n  - {t: 1, sensor: {leg: R1, kind: stuck, channel: joint_angle, joint: swing}}\n",
      "f.yaml");
  ASSERT_EQ(s.faults.size(), 1u);
  ASSERT_TRUE(s.faults[0].sensor_joint.has_value());
  EXPECT_EQ(*s.faults[0].sensor_joint, JointId::swing);
  const Scenario again = parse_scenario(to_yaml(s), "again.yaml");
  ASSERT_EQ(again.faults.size(), 1u);
  EXPECT_EQ(again.faults[0].sensor_joint, s.faults[0].sensor_joint);
  expect_error("faults:\n  - {t: 1, sensor: {leg: R1, kind: dead, channel: load, joint: lift}}\n",
               2, "faults[0].sensor.joint", "only the joint_angle and joint_velocity");
  expect_error(
      "faults:\n  - {t: 1, sensor: {leg: R1, kind: dead, channel: joint_angle, joint: knee}}\n", 2,
      "faults[0].sensor.joint", "lift, swing, extension");
  expect_error(
      "faults:\n  - {t: 1, sensor: {leg: R1, kind: dead, channel: joint_angle, joint: spine}}\n", 2,
      "faults[0].sensor.joint", "a leg's joints");
}

TEST(Scenario, SensorChannelMustBelongToTheNode) {
  expect_error("faults:\n  - {t: 1, sensor: {leg: L2, kind: dead, channel: inclinometer}}\n", 2,
               "faults[0].sensor.channel", "body's");
  expect_error("faults:\n  - {t: 1, sensor: {leg: body, kind: dead, channel: ankle}}\n", 2,
               "faults[0].sensor.channel", "inclinometer and spine");
}

TEST(Scenario, SensorChannelNamesRoundTrip) {
  for (SensorChannel c : kSensorChannels)
    EXPECT_EQ(sensor_channel_from_string(to_string(c)), c) << to_string(c);
  EXPECT_FALSE(sensor_channel_from_string("strain").has_value());
  EXPECT_FALSE(sensor_channel_from_string("").has_value());
  EXPECT_TRUE(sensor_channel_on(SensorChannel::ankle, false));
  EXPECT_FALSE(sensor_channel_on(SensorChannel::ankle, true));
  EXPECT_TRUE(sensor_channel_on(SensorChannel::spine, true));
  EXPECT_FALSE(sensor_channel_on(SensorChannel::inclinometer, false));
  EXPECT_TRUE(sensor_channel_on(SensorChannel::all, true));
  EXPECT_TRUE(sensor_channel_on(SensorChannel::all, false));
  expect_error("faults:\n  - {t: 1, sensor: {leg: L2, kind: dead, channel: nose}}\n", 2,
               "faults[0].sensor.channel", "got 'nose'");
}

TEST(Scenario, InconsistentStepAndTick) {
  expect_error("physics:\n  step_ms: 3\n", 2, "physics.step_ms", "divisor");
}

TEST(Scenario, BadName) {
  expect_error("name: 'a b/c'\n", 1, "name", "letters");
}

TEST(Scenario, UnreadableFile) {
  try {
    load_scenario("/nonexistent/nope.yaml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/nope.yaml"), std::string::npos);
  }
}

TEST(Scenario, ShippedScenariosAllParse) {
  int count = 0;
  bool hills = false;
  for (const auto& entry : std::filesystem::directory_iterator(HANNIBAL_SCENARIO_DIR)) {
    if (entry.path().extension() != ".yaml") continue;
    ++count;
    EXPECT_NO_THROW(load_scenario(entry.path())) << entry.path();
    if (entry.path().filename() == "hills.yaml") {
      const Scenario s = load_scenario(entry.path());
      hills = !s.terrain.empty() && s.terrain[0].type == TerrainType::hills;
    }
  }
  EXPECT_GE(count, 1);
  EXPECT_TRUE(hills) << "scenarios/hills.yaml walks over a hills feature";
}

TEST(Scenario, WireFaultsParseAndRoundTrip) {
  const Scenario s = parse_scenario(
      "faults:\n  - {t: 1, wire: {name: L2.step.hold, kind: cut}}\n"
      "  - {t: 2, wire: {name: body.speed.M, kind: stuck, value: -3}}\n"
      "  - {t: 3, wire: {name: R1.lift.foothold, kind: noise, value: 40}}\n"
      "  - {t: 4, wire: {name: L3.step.hold, kind: delay, value: 5}}\n"
      "  - {t: 5, wire: {name: L2.step.hold, kind: clear}}\n",
      "w.yaml");
  ASSERT_EQ(s.faults.size(), 5u);
  EXPECT_EQ(s.faults[0].action, FaultAction::wire);
  EXPECT_EQ(s.faults[0].target, "L2.step.hold");
  EXPECT_EQ(s.faults[0].wire_kind, WireFaultKind::cut);
  EXPECT_DOUBLE_EQ(s.faults[1].value, -3);
  EXPECT_EQ(s.faults[2].wire_kind, WireFaultKind::noise);
  EXPECT_DOUBLE_EQ(s.faults[3].value, 5);
  EXPECT_EQ(s.faults[4].wire_kind, WireFaultKind::clear);
  const Scenario back = parse_scenario(to_yaml(s), "w.yaml");
  EXPECT_EQ(to_yaml(back), to_yaml(s));
  ASSERT_EQ(back.faults.size(), 5u);
  EXPECT_EQ(back.faults[3].wire_kind, WireFaultKind::delay);
  EXPECT_DOUBLE_EQ(back.faults[3].value, 5);
}

TEST(Scenario, BadWireFaultsNameTheirKey) {
  const std::string head = "faults:\n  - {t: 1, wire: ";
  expect_error(head + "{name: L2.step, kind: cut}}\n", 2, "faults[0].wire.name",
               "<host>.<afsm>.<port>");
  expect_error(head + "{name: X9.step.hold, kind: cut}}\n", 2, "faults[0].wire.name", "'X9'");
  expect_error(head + "{kind: cut}}\n", 2, "faults[0].wire.name", "missing");
  expect_error(head + "{name: L2.step.hold, kind: bent}}\n", 2, "faults[0].wire.kind",
               "cut, stuck, noise, delay, clear");
  expect_error(head + "{name: L2.step.hold, kind: cut, value: 3}}\n", 2, "faults[0].wire.value",
               "takes no value");
  expect_error(head + "{name: L2.step.hold, kind: stuck}}\n", 2, "faults[0].wire.value", "missing");
  expect_error(head + "{name: L2.step.hold, kind: stuck, value: 40000}}\n", 2,
               "faults[0].wire.value", "[-32768, 32767]");
  expect_error(head + "{name: L2.step.hold, kind: noise, value: 0}}\n", 2, "faults[0].wire.value",
               "[1, 32767]");
  expect_error(head + "{name: L2.step.hold, kind: delay, value: 101}}\n", 2, "faults[0].wire.value",
               "[1, 100]");
  expect_error(head + "{name: L2.step.hold, kind: delay, value: 1.5}}\n", 2, "faults[0].wire.value",
               "integer");
  expect_error(head + "{name: L2.step.hold, kind: cut, what: 1}}\n", 2, "faults[0].wire.what",
               "unknown key");
}

TEST(Scenario, WireNamesAreCheckedAgainstTheGivenNetwork) {
  const WireNameCheck only_hold = [](std::string_view n) { return n == "L2.step.hold"; };
  const std::string text = "faults:\n  - {t: 1, wire: {name: L2.step.hodl, kind: cut}}\n";
  EXPECT_NO_THROW(parse_scenario(text, "bad.yaml")) << "without a check only the form counts";
  try {
    parse_scenario(text, "bad.yaml", only_hold);
    ADD_FAILURE() << "accepted a wire the network does not have";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.column(), 25) << e.what();  // the name
    EXPECT_EQ(e.key(), "faults[0].wire.name");
    EXPECT_NE(std::string(e.what()).find("no wire 'L2.step.hodl'"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(parse_scenario("faults:\n  - {t: 1, wire: {name: L2.step.hold, kind: cut}}\n",
                                 "ok.yaml", only_hold));
  EXPECT_THROW(
      parse_fault_text("{t: 1, wire: {name: L1.step.hold, kind: cut}}", "<fault>", only_hold),
      ScenarioError);
}
