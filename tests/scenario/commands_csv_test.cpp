// commands.csv (scenario/commands_csv.hpp): the rows the body writes read back, and a
// recorded command folded into scenario.yaml lands on the tick it was applied at, through
// the file's number formatting and the timeline's comparison.
#include "hannibal/scenario/commands_csv.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/scenario/parse.hpp"
#include "hannibal/scenario/validate.hpp"

namespace {

namespace sc = hannibal::scenario;
namespace fs = std::filesystem;

fs::path temp_file(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("hannibal_commands_csv_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir / name;
}

std::string row(std::uint32_t tick, double t, const sc::Command& c, const char* source) {
  std::array<char, 256> buf{};
  const std::size_t n = sc::format_commands_row(buf.data(), buf.size(), tick, t, c, source);
  return std::string(buf.data(), n);
}

TEST(CommandsCsv, RowsReadBackAsWritten) {
  sc::Command a;
  a.gait = sc::Gait::ripple;
  sc::Command b;
  b.turn = -0.3;
  b.direction = sc::Direction::backward;
  EXPECT_EQ(row(312, 3.12, a, "drive"), "3.12,312,ripple,,,drive\n");
  EXPECT_EQ(row(1000, 10.0, b, "viewer"), "10,1000,,-0.3,backward,viewer\n");
  const fs::path f = temp_file("rows.csv");
  std::ofstream(f) << sc::kCommandsCsvHeader << row(312, 3.12, a, "drive")
                   << row(1000, 10.0, b, "viewer");
  std::size_t skipped = 99;
  const auto rows = sc::read_commands_csv(f, &skipped);
  EXPECT_EQ(skipped, 0u);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].tick, 312u);
  EXPECT_EQ(rows[0].change.gait, sc::Gait::ripple);
  EXPECT_FALSE(rows[0].change.turn);
  EXPECT_EQ(rows[0].source, "drive");
  EXPECT_EQ(rows[1].tick, 1000u);
  ASSERT_TRUE(rows[1].change.turn);
  EXPECT_EQ(*rows[1].change.turn, -0.3);
  EXPECT_EQ(rows[1].change.direction, sc::Direction::backward);
}

TEST(CommandsCsv, TornAndForeignRowsAreSkipped) {
  const fs::path f = temp_file("torn.csv");
  // a gait that is none, a turn out of range, a row with nothing set, a torn last line
  std::ofstream(f) << sc::kCommandsCsvHeader << "1,100,gallop,,,drive\n1,100,,1.5,,drive\n"
                   << "1,100,,,,drive\n2,200,tripod,,,drive\n3,300,rip";
  std::size_t skipped = 0;
  const auto rows = sc::read_commands_csv(f, &skipped);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].tick, 200u);
  EXPECT_EQ(skipped, 4u);
  EXPECT_TRUE(sc::read_commands_csv(temp_file("missing.csv")).empty());
}

TEST(CommandsCsv, RecordedCommandsFollowTheScenarioOnesOfTheSameTime) {
  sc::Scenario s = sc::parse_scenario("commands: [{t: 2, gait: ripple}, {t: 5, turn: 0.2}]", "x");
  sc::RecordedCommand r;
  r.tick = 200;  // t = 2: after the scenario's own command of t = 2
  r.change.gait = sc::Gait::slow_wave;
  sc::RecordedCommand late;
  late.tick = 999999;  // after the run: left out
  late.change.gait = sc::Gait::stand;
  const sc::Scenario d = sc::with_recorded_commands(s, {r, late});
  ASSERT_EQ(d.commands.size(), 3u);
  EXPECT_EQ(d.commands[0].gait, sc::Gait::ripple);
  EXPECT_EQ(d.commands[1].gait, sc::Gait::slow_wave);
  EXPECT_EQ(d.commands[1].t, 2.0);
  EXPECT_EQ(d.commands[2].turn, 0.2);
  // and what the timeline makes of them: the later one wins at t = 2
  sc::CommandTimeline timeline(d);
  timeline.advance_to(0.0);
  EXPECT_EQ(timeline.advance_to(2.0).stages, 12);
}

// The replay's promise: a command recorded at tick k, written to scenario.yaml and read
// back, is applied by the timeline at tick k (t(k) = k * tick_s, as the tick loop has it),
// not one early or late, for every tick of runs with a range of tick lengths.
TEST(CommandsCsv, ARecordedCommandReplaysAtItsTick) {
  for (const double tick_ms : {10.0, 1.0, 2.5, 4.0, 7.0, 20.0}) {
    sc::Scenario s;
    s.name = "replay";
    s.controller.tick_ms = tick_ms;
    s.controller.stage_s = tick_ms * 60 / 1000.0;
    s.physics.step_ms = 0.5;  // divides every tick length here
    s.satellite_period_ms = tick_ms * 10;
    s.duration_s = 3600.0;
    const double tick_s = tick_ms / 1000.0;
    const std::uint32_t last = sc::last_tick(s);
    std::vector<sc::RecordedCommand> rows;
    // every tick near the start, then a spread up to the last one
    for (std::uint32_t k = 0; k <= last; k += (k < 2000 ? 1 : 7919)) {
      sc::RecordedCommand r;
      r.tick = k;
      r.change.turn = (k % 2 == 0) ? 0.5 : -0.5;
      rows.push_back(r);
    }
    const sc::Scenario back =
        sc::parse_scenario(sc::to_yaml(sc::with_recorded_commands(s, rows)), "replay");
    ASSERT_EQ(back.commands.size(), rows.size()) << tick_ms;
    sc::CommandTimeline timeline(back);
    std::size_t next = 0;
    for (std::uint32_t k = 0; k <= last; ++k) {
      const sc::TimelineStep step = timeline.advance_to(static_cast<double>(k) * tick_s);
      const bool due = next < rows.size() && rows[next].tick == k;
      ASSERT_EQ(step.turn.has_value(), due || k == 0) << "tick_ms " << tick_ms << " tick " << k;
      if (due) {
        EXPECT_EQ(*step.turn, *rows[next].change.turn) << "tick_ms " << tick_ms << " tick " << k;
        ++next;
      }
    }
    EXPECT_EQ(next, rows.size());
  }
}

TEST(CommandsCsv, TurnsRoundToWhatScenarioYamlKeeps) {
  for (const double v : {0.30000000000000004, 0.1234567890123, -0.987654321987, 1.0, 0.5}) {
    const double r = sc::round_to_yaml_precision(v);
    sc::Scenario s;
    s.name = "x";
    sc::Command c;
    c.turn = r;
    s.commands.push_back(c);
    EXPECT_EQ(*sc::parse_scenario(sc::to_yaml(s), "x").commands[0].turn, r) << v;
    EXPECT_NEAR(r, v, 1e-9);
  }
}

}  // namespace

// An injected fault recorded at tick k goes into scenario.yaml where a stage applies it at
// tick k again (its first tick with t(k) >= t - 1e-9), after the scenario's own faults of
// that time; one after the run is left out. Its entry text reads back as the same fault.
TEST(InjectedFaults, ARecordedFaultReplaysAtItsTickAfterTheScenariosOwn) {
  sc::Scenario s = sc::parse_scenario(
      "controller: {tick_ms: 7, stage_s: 0.42}\nsatellite_period_ms: 70\n"
      "faults: [{t: 2.1, bus: {loss: 0.1}}]\n",
      "x");
  const sc::Fault injected =
      sc::parse_fault_text("{t: 0, joint: {leg: R2, joint: lift, kind: limp}}", "<fault>");
  const sc::Fault back = sc::parse_fault_text(sc::to_yaml(injected), "<again>");
  EXPECT_EQ(back.action, sc::FaultAction::joint);
  EXPECT_EQ(back.target, "R2");
  EXPECT_EQ(back.joint_kind, sc::JointFaultKind::limp);
  const sc::Fault bus = sc::parse_fault_text("{t: 0, bus: {loss: 0.4, latency_ms: 20}}", "<b>");
  EXPECT_EQ(sc::to_yaml(bus), "{t: 0, bus: {loss: 0.4, latency_ms: 20}}");

  const double tick_s = 0.007;
  const std::vector<sc::RecordedFault> recorded = {{injected, 300}, {injected, 12345678}};
  const sc::Scenario replay =
      sc::parse_scenario(sc::to_yaml(sc::with_injected_faults(s, recorded)), "replay");
  ASSERT_EQ(replay.faults.size(), 2U);
  EXPECT_EQ(replay.faults[0].action, sc::FaultAction::bus);  // t = 2.1 = t(300): first
  EXPECT_EQ(replay.faults[1].action, sc::FaultAction::joint);
  const double t = replay.faults[1].t;
  std::uint32_t first = 0;
  while (static_cast<double>(first) * tick_s < t - 1e-9) ++first;
  EXPECT_EQ(first, 300U) << "t " << t;
}
