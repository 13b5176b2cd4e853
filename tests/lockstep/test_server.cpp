// The one tick loop (lockstep/server.hpp) against a recording stage and a scripted port:
// the order of a tick, faults at their exact tick, attendance (absence windows, rejoin,
// deadline), resends, STOP, and realtime pacing.
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/lockstep/server.hpp"
#include "hannibal/scenario/parse.hpp"

namespace {

namespace ls = hannibal::lockstep;
namespace sc = hannibal::scenario;

sc::Scenario scenario(const std::string& extra, const std::string& duration = "0.05") {
  return sc::parse_scenario("name: t\nduration_s: " + duration + "\n" + extra, "test.yaml");
}

struct RecordingStage final : ls::Stage {
  std::vector<std::string> log;
  std::vector<ls::NodeSet> expected, present;
  std::vector<std::pair<std::uint32_t, std::string>> applied;  // tick, target
  std::uint32_t tick = 0;
  // The port's sends, to check that the overlapped work starts after the tick's outputs.
  const std::vector<std::pair<std::uint32_t, ls::NodeSet>>* sends = nullptr;
  bool owns(const sc::Fault& f) const noexcept override {
    return f.action == sc::FaultAction::partition || f.action == sc::FaultAction::heal;
  }
  bool apply(const sc::Fault& f) noexcept override {
    applied.emplace_back(tick, f.target);
    return true;
  }
  void begin_tick(std::uint32_t k, double /*t*/, const ls::NodeSet& e) noexcept override {
    log.push_back("begin " + std::to_string(k));
    expected.push_back(e);
  }
  void overlap_tick(std::uint32_t k, double /*t*/, bool last) noexcept override {
    const bool after_send = sends == nullptr || (!sends->empty() && sends->back().first == k);
    log.push_back("overlap " + std::to_string(k) + (last ? " last" : "") +
                  (after_send ? "" : " before send"));
  }
  void end_tick(std::uint32_t k, double /*t*/, const ls::NodeSet& p, bool last) noexcept override {
    log.push_back("end " + std::to_string(k) + (last ? " last" : ""));
    tick = k + 1;  // faults due at t(k+1) are applied before the next begin_tick
    present.push_back(p);
  }
  std::uint32_t progress_every() const noexcept override { return 2; }
};

// Every expected node answers at once, except those in `silent` (from tick `silent_from`;
// from tick `back_at` on again if also in `back`) and `late` (after the first resend). A node
// welcome back answers as an expected one does. `exits` are announced once tick `exit_at` is sent.
struct ScriptedPort final : ls::ServerPort {
  ls::NodeSet silent, late, back;
  std::uint32_t back_at = UINT32_MAX;
  std::uint32_t silent_from = 0;
  std::vector<ls::NodeExit> exits;
  std::uint32_t exit_at = UINT32_MAX;
  std::vector<std::pair<std::uint32_t, ls::NodeSet>> sends;
  std::vector<std::uint32_t> progress_ticks;
  std::vector<sc::Fault> inject;
  std::uint32_t stop_at_tick = UINT32_MAX;
  std::uint32_t current = 0;
  int sends_this_tick = 0;
  int waits_until = 0;
  void send(std::uint32_t k, const ls::NodeSet& to) noexcept override {
    sends_this_tick = (k == current && !sends.empty()) ? sends_this_tick + 1 : 1;
    current = k;
    sends.emplace_back(k, to);
  }
  void receive(std::uint32_t k, ls::TickBarrier& b, bool /*realtime*/) noexcept override {
    for (std::size_t n = 0; n < 7; ++n) {
      const bool quiet = silent[n] && k >= silent_from && !(back[n] && k >= back_at);
      if (!b.accepts(n) || quiet || (late[n] && sends_this_tick < 2)) continue;
      b.arrive(n, k);
    }
  }
  void take_exits(std::vector<ls::NodeExit>& out) override {
    if (sends.empty() || current < exit_at) return;
    out.insert(out.end(), exits.begin(), exits.end());
    exits.clear();
  }
  void wait(std::chrono::microseconds t) noexcept override {
    std::this_thread::sleep_for(
        std::min<std::chrono::microseconds>(t, std::chrono::milliseconds(5)));
  }
  void wait_until(ls::RealtimeClock::time_point deadline) noexcept override {
    ++waits_until;
    std::this_thread::sleep_until(
        std::min(deadline, ls::RealtimeClock::now() + std::chrono::milliseconds(5)));
  }
  bool poll_control(std::vector<sc::Fault>& faults) override {
    for (const auto& f : inject) faults.push_back(f);
    inject.clear();
    return current >= stop_at_tick;
  }
  void progress(std::uint32_t k) noexcept override { progress_ticks.push_back(k); }
  ls::RealtimeClock::time_point realtime_origin() const noexcept override {
    return ls::RealtimeClock::now() + origin_ahead;
  }
  std::chrono::milliseconds origin_ahead{0};
};

TEST(LockstepServer, TickOrderAndLastTick) {
  const sc::Scenario s = scenario("");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  stage.sends = &port.sends;
  ASSERT_EQ(server.total_ticks(), 5U);
  EXPECT_TRUE(server.run(port));
  ASSERT_EQ(stage.log.size(), 18U);  // ticks 0..5
  EXPECT_EQ(stage.log[0], "begin 0");
  EXPECT_EQ(stage.log[1], "overlap 0");  // after the outputs of tick 0 went out
  EXPECT_EQ(stage.log[2], "end 0");
  EXPECT_EQ(stage.log[16], "overlap 5 last");
  EXPECT_EQ(stage.log[17], "end 5 last");
  for (const auto& p : stage.present) EXPECT_EQ(p.count(), 7U);
  EXPECT_EQ(port.progress_ticks, (std::vector<std::uint32_t>{0, 2, 4}));
  EXPECT_EQ(server.deadline_misses(), 0U);
}

TEST(LockstepServer, FaultsAtTheirExactTickAndOnlyTheStagesOwn) {
  const sc::Scenario s = scenario(
      "faults:\n  - {t: 0.02, partition: leg_L2}\n  - {t: 0.03, bus: {loss: 0.5}}\n  - {t: 0.04, "
      "heal: leg_L2}\n");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  ASSERT_TRUE(server.run(port));
  ASSERT_EQ(stage.applied.size(), 2U);  // the bus fault is not this stage's
  EXPECT_EQ(stage.applied[0], std::make_pair(2U, std::string("leg_L2")));
  EXPECT_EQ(stage.applied[1], std::make_pair(4U, std::string("leg_L2")));
}

TEST(LockstepServer, RunTimeFaultAppliedAtItsTime) {
  const sc::Scenario s = scenario("");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  sc::Fault f;
  f.t = 0.03;
  f.action = sc::FaultAction::partition;
  f.target = "body";
  port.inject.push_back(f);
  ASSERT_TRUE(server.run(port));
  ASSERT_EQ(stage.applied.size(), 1U);
  EXPECT_EQ(stage.applied[0].first, 3U);
}

TEST(LockstepServer, AbsenceWindowsAreExactAndNotWaitedFor) {
  const sc::Scenario s =
      scenario("faults:\n  - {t: 0.02, kill: leg_R1}\n  - {t: 0.04, restart: leg_R1}\n");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  ASSERT_TRUE(server.run(port));
  const std::size_t r1 = 4;  // node id of R1
  for (std::uint32_t k = 0; k <= 5; ++k) {
    const bool away = k == 2 || k == 3;
    EXPECT_EQ(stage.expected[k][r1], !away) << "tick " << k;
    EXPECT_EQ(stage.present[k][r1], !away) << "tick " << k;
  }
  // A node taken away is sent nothing (it would act on it after its return).
  for (const auto& [k, to] : port.sends) EXPECT_EQ(to[r1], k != 2 && k != 3) << "tick " << k;
  // The launcher is told the tick when a node rejoins (it restarts the process then).
  EXPECT_NE(std::find(port.progress_ticks.begin(), port.progress_ticks.end(), 4U),
            port.progress_ticks.end());
  EXPECT_EQ(server.deadline_misses(), 0U);
}

TEST(LockstepServer, SilentNodeMissesTheDeadlineAndIsAbsentUntilItAnswers) {
  const sc::Scenario s = scenario("lockstep: {deadline_ms: 50}\n");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.silent.set(3);
  ASSERT_TRUE(server.run(port));
  EXPECT_EQ(server.deadline_misses(), 1U);  // waited for once, then declared absent
  EXPECT_TRUE(stage.expected[0][3]);
  EXPECT_FALSE(stage.present[0][3]);
  for (std::size_t k = 1; k < stage.expected.size(); ++k) EXPECT_FALSE(stage.expected[k][3]) << k;
}

TEST(LockstepServer, NodeDeclaredAbsentIsPresentAgainWhenItAnswers) {
  const sc::Scenario s = scenario("lockstep: {deadline_ms: 50}\n", "0.1");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.silent.set(2);  // L2 stops answering (a SIGSTOP), then answers again from tick 4
  port.back.set(2);
  port.back_at = 4;
  ASSERT_TRUE(server.run(port));
  EXPECT_EQ(server.deadline_misses(), 1U);
  ASSERT_EQ(server.departures().size(), 1U);
  EXPECT_EQ(server.departures()[0].how, "deadline");
  EXPECT_EQ(server.departures()[0].tick, 0U);
  EXPECT_GE(server.departures()[0].waited_ms, 50.0);
  for (std::size_t k = 1; k < 4; ++k) {
    EXPECT_FALSE(stage.expected[k][2]) << k;  // not waited for while away
    EXPECT_FALSE(stage.present[k][2]) << k;
  }
  EXPECT_TRUE(stage.present[4][2]) << "present again at the tick it answered";
  for (std::size_t k = 5; k < stage.expected.size(); ++k) {
    EXPECT_TRUE(stage.expected[k][2]) << k;  // and waited for again
    EXPECT_TRUE(stage.present[k][2]) << k;
  }
}

TEST(LockstepServer, AnnouncedExitStopsTheWaitAtOnce) {
  const sc::Scenario s = scenario("", "0.1");  // the default 2 s deadline
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  const std::size_t r2 = 5;
  port.silent.set(r2);  // answers ticks 0..2, then dead; announced while tick 3 is waited for
  port.silent_from = 3;
  port.exit_at = 3;
  port.exits.push_back(
      {.node = static_cast<std::uint8_t>(r2), .detail = "killed by signal 9", .wall_time = 1.0});
  const auto started = std::chrono::steady_clock::now();
  ASSERT_TRUE(server.run(port));
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::milliseconds(1500))
      << "the barrier waited for the deadline instead";
  EXPECT_EQ(server.deadline_misses(), 0U);
  ASSERT_EQ(server.departures().size(), 1U);
  const ls::Departure& d = server.departures()[0];
  EXPECT_EQ(d.node, r2);
  EXPECT_EQ(d.tick, 3U);
  EXPECT_NEAR(d.t, 0.03, 1e-12);
  EXPECT_EQ(d.how, "process exited: killed by signal 9");
  EXPECT_DOUBLE_EQ(d.exit_wall_time, 1.0);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_TRUE(stage.present[k][r2]) << k;
  for (std::size_t k = 3; k < stage.present.size(); ++k) {
    EXPECT_FALSE(stage.present[k][r2]) << k;
    if (k > 3) {
      EXPECT_FALSE(stage.expected[k][r2]) << k;
    }
  }
}

TEST(LockstepServer, ExitAnnouncedAfterTheNodeAnsweredCountsFromTheNextTick) {
  const sc::Scenario s = scenario("");  // 6 ticks, the default 2 s deadline
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  const std::size_t l1 = 1;
  port.late.set(4);     // R1 keeps every barrier waiting until a resend, so polls happen
  port.silent.set(l1);  // L1 answers ticks 0..2, then is dead
  port.silent_from = 3;
  port.exit_at = 2;  // announced while tick 2 is still waited for, after L1 answered it
  port.exits.push_back({.node = static_cast<std::uint8_t>(l1), .detail = "killed by signal 9"});
  ASSERT_TRUE(server.run(port));
  EXPECT_EQ(server.deadline_misses(), 0U) << "waited for after its exit";
  ASSERT_EQ(server.departures().size(), 1U);
  EXPECT_EQ(server.departures()[0].tick, 3U);
  EXPECT_TRUE(stage.present[2][l1]);
  for (std::size_t k = 3; k < stage.present.size(); ++k) {
    EXPECT_FALSE(stage.expected[k][l1]) << k;
    EXPECT_FALSE(stage.present[k][l1]) << k;
  }
}

TEST(LockstepServer, LateNodeGetsTheTicksOutputsAgain) {
  const sc::Scenario s = scenario("", "0.01");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.late.set(5);
  ASSERT_TRUE(server.run(port));
  // A resend goes to the missing node only, and it then arrives.
  bool resent_to_5 = false;
  for (const auto& [k, to] : port.sends) resent_to_5 = resent_to_5 || (to.count() == 1 && to[5]);
  EXPECT_TRUE(resent_to_5);
  EXPECT_TRUE(stage.present[0][5]);
  EXPECT_EQ(server.deadline_misses(), 0U);
}

TEST(LockstepServer, StopEndsTheRunIncomplete) {
  const sc::Scenario s = scenario("");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.stop_at_tick = 2;
  EXPECT_FALSE(server.run(port));
  EXPECT_LT(stage.log.size(), 18U);  // fewer than the full run's
}

TEST(LockstepServer, RealtimeIsPacedByTheWallClockAndCountsLateNodes) {
  const sc::Scenario s = scenario("mode: realtime\nlockstep: {realtime_factor: 1}\n");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.silent.set(2);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(server.run(port));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.059);  // six ticks of 10 ms, never ahead of the wall clock
  EXPECT_EQ(server.deadline_misses(), 6U);
  // Late is not absent: its last command holds and it stays on the bus (60 ms of silence
  // are well inside the 2 s deadline).
  for (const auto& e : stage.expected) EXPECT_TRUE(e[2]);
  for (const auto& p : stage.present) EXPECT_TRUE(p[2]);
  EXPECT_TRUE(server.departures().empty());
  EXPECT_GE(port.waits_until, 6);                // paced by absolute deadlines
  EXPECT_EQ(server.lateness().start.ticks, 6U);  // ticks 0..5
  EXPECT_EQ(server.lateness().wake.ticks, 6U);
  // Each late tick is logged: which tick, and who missed it.
  const ls::TickLateness l = server.lateness();
  ASSERT_EQ(l.late_ticks.size(), 6U);
  EXPECT_EQ(l.late_ticks_total, 6U);
  for (std::uint32_t k = 0; k < 6; ++k) {
    EXPECT_EQ(l.late_ticks[k].tick, k);
    EXPECT_EQ(l.late_ticks[k].late_nodes, 1U << 2) << k;
  }
  EXPECT_GT(l.origin_epoch_s, 1.7e9);               // a wall time, not a duration
  ASSERT_TRUE(l.interference.steal_s.has_value());  // Linux's /proc/stat has the column
  EXPECT_GE(*l.interference.steal_s, 0.0);
}

TEST(LockstepServer, RealtimeNodeSilentForTheDeadlineIsAbsentUntilItAnswers) {
  const sc::Scenario s =
      scenario("mode: realtime\nlockstep: {realtime_factor: 1, deadline_ms: 30}\n", "0.2");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.silent.set(2);  // L2 never answers until tick 15 (a SIGSTOP from outside)
  port.back.set(2);
  port.back_at = 15;
  ASSERT_TRUE(server.run(port));
  ASSERT_EQ(server.departures().size(), 1U);
  const ls::Departure& d = server.departures()[0];
  EXPECT_EQ(d.node, 2U);
  EXPECT_EQ(d.how, "deadline");
  EXPECT_GE(d.waited_ms, 30.0);
  ASSERT_LT(d.tick, 15U) << "30 ms of silence take three ticks of 10 ms, not fifteen";
  for (std::uint32_t k = 0; k < d.tick; ++k) EXPECT_TRUE(stage.present[k][2]) << "late, " << k;
  for (std::uint32_t k = d.tick; k < 15; ++k) EXPECT_FALSE(stage.present[k][2]) << "absent, " << k;
  for (std::uint32_t k = d.tick + 1; k < 15; ++k) {
    EXPECT_FALSE(stage.expected[k][2]) << k;
    // Still sent the tick's outputs, so that it can answer again.
    EXPECT_TRUE(port.sends[k].second[2]) << k;
  }
  EXPECT_TRUE(stage.present[15][2]) << "present again at the tick it answered";
  for (std::size_t k = 16; k < stage.expected.size(); ++k) EXPECT_TRUE(stage.expected[k][2]) << k;
}

TEST(LateTickLog, KeepsTheFirstTicksAndCountsThemAll) {
  ls::LateTickLog log;
  for (std::uint32_t k = 0; k < ls::LateTickLog::kCapacity + 5; ++k)
    log.record({.tick = k, .late_nodes = 1});
  EXPECT_EQ(log.total(), ls::LateTickLog::kCapacity + 5);
  const std::vector<ls::LateTick> kept = log.kept();
  ASSERT_EQ(kept.size(), ls::LateTickLog::kCapacity);
  EXPECT_EQ(kept.front().tick, 0U);
  EXPECT_EQ(kept.back().tick, ls::LateTickLog::kCapacity - 1);
}

TEST(LockstepServer, RealtimeStartsAtThePortsOrigin) {
  const sc::Scenario s = scenario("mode: realtime\nlockstep: {realtime_factor: 1}\n");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  port.origin_ahead = std::chrono::milliseconds(40);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(server.run(port));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.099);  // 40 ms until tick 0, then six ticks of 10 ms
  EXPECT_EQ(server.deadline_misses(), 0U);
}

TEST(LockstepServer, LockstepRecordsNoLateness) {
  const sc::Scenario s = scenario("");
  RecordingStage stage;
  ls::LockstepServer server(s, stage);
  ScriptedPort port;
  ASSERT_TRUE(server.run(port));
  EXPECT_EQ(server.lateness().start.ticks, 0U);
  EXPECT_EQ(server.lateness().wake.ticks, 0U);
  EXPECT_EQ(port.waits_until, 0);
}

TEST(Attendance, RejoiningNodeIsReported) {
  const sc::Scenario s =
      scenario("faults:\n  - {t: 0.01, pause: body}\n  - {t: 0.03, resume: body}\n");
  ls::Attendance a(sc::absence_windows(s));
  EXPECT_TRUE(a.begin(0.0).expected[0]);
  EXPECT_FALSE(a.begin(0.01).expected[0]);
  EXPECT_FALSE(a.begin(0.02).expected[0]);
  const ls::Attendance::Roll back = a.begin(0.03);
  EXPECT_TRUE(back.expected[0]);
  EXPECT_TRUE(back.rejoining[0]);
}

// Its process died while paused (announced before the resume tick, as it reaches the bus
// when the bus is behind physics): the resume brings nothing back, so it is not waited for.
TEST(Attendance, ProcessLostWhilePausedIsNotWaitedForAtTheResume) {
  const sc::Scenario s =
      scenario("faults:\n  - {t: 0.01, pause: body}\n  - {t: 0.03, resume: body}\n");
  ls::Attendance a(sc::absence_windows(s));
  EXPECT_TRUE(a.begin(0.0).expected[0]);
  EXPECT_FALSE(a.begin(0.01).expected[0]);
  a.lose(0);
  EXPECT_FALSE(a.begin(0.02).expected[0]);
  a.lose(0);  // the launcher announces it again at the resume
  const ls::Attendance::Roll back = a.begin(0.03);
  EXPECT_FALSE(back.expected[0]);
  EXPECT_FALSE(back.rejoining[0]);
  EXPECT_TRUE(back.welcome[0]);
  // If it answers after all, it is present again.
  ls::NodeSet arrived;
  arrived.set(0);
  EXPECT_EQ(a.settle(arrived, {}, 3, 0.03), 0U);
  EXPECT_TRUE(a.begin(0.04).expected[0]);
}

// Killed and restarted by the scenario: the restart is a new process, waited for.
TEST(Attendance, ProcessLostBeforeARestartIsWaitedForAtTheRestart) {
  const sc::Scenario s =
      scenario("faults:\n  - {t: 0.01, kill: body}\n  - {t: 0.03, restart: body}\n");
  ls::Attendance a(sc::absence_windows(s));
  EXPECT_TRUE(a.begin(0.0).expected[0]);
  EXPECT_FALSE(a.begin(0.01).expected[0]);
  a.lose(0);
  EXPECT_FALSE(a.begin(0.02).expected[0]);
  const ls::Attendance::Roll back = a.begin(0.03);
  EXPECT_TRUE(back.expected[0]);
  EXPECT_TRUE(back.rejoining[0]);
}

}  // namespace
