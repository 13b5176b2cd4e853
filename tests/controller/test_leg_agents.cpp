// The leg agents (paper §6.1, figures 4, 5, 12), each driven through one leg's built
// network: messages from the body and the other legs arrive as bus messages, the leg's
// sensors as sensor inputs.
#include <cmath>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "rig.hpp"

using namespace ctl_test;

namespace {

constexpr std::string_view kM = "body.speed.M";
constexpr std::string_view kDirection = "body.direction.out";
constexpr std::string_view kTurn = "body.turn.out";

// Sets `leg`'s clock through another leg's coupling agent (a re-init message).
void reinit(Rig& r, std::string_view leg, int clock) {
  r.bus(std::string(leg == "L3" ? "L2" : "L3") + ".coupling_agent." + std::string(leg) + "clock",
        static_cast<hb::Value>(clock));
}

std::string reg(std::string_view leg, std::string_view what) {
  return std::string(leg) + "." + std::string(what);
}

// The clock a coupling agent's re-init on `wire` sent this tick carries, if any.
std::optional<int> sent_clock(const Rig& r, const std::string& wire) {
  const auto v = r.sent(wire);
  if (!v) return std::nullopt;
  return hc::decode_reinit(*v).clock;
}

// `leg`'s network walking with M = `m`, its clock set to `clock` on the second tick (a
// re-init), run to `until`.
Rig walking_leg(std::string_view leg, int m, int clock, double until) {
  Rig r = leg_rig(leg);
  r.bus(kM, static_cast<hb::Value>(m));
  r.step();
  reinit(r, leg, clock);
  r.run_to(until);
  return r;
}

// Runs to the tick after boundary `k` (the start of stage k), where `leg`'s clock must have
// advanced to `advanced`; another leg's hold for that boundary, come then, puts it a stage
// back (make_oscillator's late hold).
void undo_by_a_late_hold(Rig& r, std::string_view leg, int k, int advanced) {
  const double boundary = k * r.params().stage_s;
  r.run_to(after_boundary(boundary));
  ASSERT_EQ(r.value(reg(leg, "clock")), advanced);
  r.bus(std::string(leg == "L3" ? "L2" : "L3") + ".step.hold", hc::hold_stamp(k));
  r.step();
  ASSERT_EQ(r.value(reg(leg, "clock")), advanced - 1) << "undone";
}

// Ticks (as times) at which the oscillator's advance input received a message in [0, until].
std::vector<double> advances(Rig& r, std::string_view leg, double until) {
  std::vector<double> at;
  while (r.t() < until - 1e-9 || r.ctx().tick() == 0) {
    r.step();
    if (::testing::Test::HasFatalFailure()) break;
    if (r.received(reg(leg, "oscillator.advance"))) at.push_back(r.t());
  }
  return at;
}

// A readable test name for a leg, a direction and a turn: "L1_forward_turn_m25".
std::string case_name(std::string_view leg, int direction, double turn) {
  const int percent = static_cast<int>(std::lround(std::abs(turn) * 100));
  return std::string(leg) + (direction < 0 ? "_backward" : "_forward") + "_turn_" +
         (turn < 0 ? "m" : "p") + std::to_string(percent);
}

}  // namespace

// ---- stage_clock -----------------------------------------------------------------------

// The loops of a leg's network are closed by one-tick delays, and only those: the timing
// every other test here relies on. Two are the walking network's (the coupling agent's
// own clock, the common clock's advance); four are the rough-terrain layer's (find-foothold
// re-initialises its own oscillator, a step-in-hole restarts the search, step-high's
// recruit raises the body it measures against, and its face signal keeps the step agent,
// which clocks it, from latching a foothold on an obstacle's face); and four are explicit, the
// wires into find-foothold and the hold inhibitor of figure 17's cliff (the step's foothold, the
// cliff sensor's retreat, find-foothold's hold of its own oscillator), and the step's own copy
// of its stamped hold to its oscillator (late only when the wire itself is: a wire fault). The
// fault-tolerance layer adds six: its failure recognition reads the clock and the gait's M (its
// quiet inhibits the step's hold, which holds that clock), the servo's three targets explicitly
// (the lame pose suppresses them), and the peer watch's lift-body recruit (the heartbeats it counts
// come from the recognition, which reads the servo the raise moves). (The five-legged table comes
// with the body's activation, not from the leg's own peer watch: no wire, no loop.)
TEST(Wiring, LegLoopsAreClosedByOneTickDelays) {
  for (std::string_view leg : hc::kLegHosts) {
    const hb::Network net = hc::build_for_host({}, leg);
    const std::string l(leg);
    EXPECT_EQ(net.delayed_connections(),
              (std::vector<std::string>{
                  l + ".cliff.retreat -> " + l + ".find_foothold.retreat",
                  l + ".failure_recognition.lift_pot -> " + l + ".masked_step_high_lift_pos",
                  l + ".failure_recognition.lift_pot -> " + l + ".masked_step_in_hole_lift_pos",
                  l + ".failure_recognition.lift_pot -> " + l + ".masked_step_lift_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_cliff_swing_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_step_high_swing_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_step_in_hole_swing_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_step_swing_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_support_swing_pos",
                  l + ".failure_recognition.swing_pot -> " + l + ".masked_swing_swing_pos",
                  l + ".failure_recognition.ext_pot -> " + l + ".masked_step_ext_pos",
                  l + ".failure_recognition.ext_pot -> " + l + ".masked_step_high_ext_pos",
                  l + ".failure_recognition.ext_pot -> " + l + ".masked_step_in_hole_ext_pos",
                  l + ".find_foothold.hold_own -> " + l + ".hold",
                  l + ".find_foothold.active -> " + l + ".failure_recognition.searching",
                  l + ".oscillator.clock -> " + l + ".coupling_agent.own_clock",
                  l + ".oscillator.clock -> " + l + ".failure_recognition.clock",
                  l + ".oscillator.clock -> " + l + ".find_foothold.clock",
                  l + ".oscillator.stages -> " + l + ".failure_recognition.stages",
                  l + ".peer_watch.raise_body -> " + l + ".lift_body.request",
                  l + ".servo.lift -> " + l + ".failure_recognition.lift_cmd",
                  l + ".servo.swing -> " + l + ".failure_recognition.swing_cmd",
                  l + ".servo.ext -> " + l + ".failure_recognition.ext_cmd",
                  l + ".stage_clock.advance -> " + l + ".oscillator.advance",
                  l + ".step.hold -> " + l + ".oscillator.late_hold",
                  l + ".step.foothold -> " + l + ".find_foothold.foothold",
                  l + ".step_high.recruit -> " + l + ".lift_body.request",
                  l + ".step_high.active -> " + l + ".failure_recognition.stepping_high",
                  l + ".step_high.face -> " + l + ".step.face",
                  l + ".step_in_hole.hole -> " + l + ".find_foothold.hole"}))
        << leg;
  }
}

TEST(StageClock, AdvancesAtEveryMultipleOfTheStage) {
  for (double stage : {0.6, 0.3}) {
    hc::ControllerParams p = rig_params();
    p.stage_s = stage;
    Rig r = leg_rig("L2", p);
    const std::vector<double> at = advances(r, "L2", 4 * stage + 0.05);
    ASSERT_EQ(at.size(), 4u) << "stage " << stage;
    for (std::size_t k = 0; k < at.size(); ++k) {
      EXPECT_NEAR(at[k], after_boundary(static_cast<double>(k + 1) * stage, p), 1e-9)
          << "stage " << stage;
    }
  }
}

TEST(StageClock, HoldInhibitsOneBoundary) {
  Rig r = leg_rig("L1");
  r.run_to(0.57);
  r.bus("R3.step.hold", 1);  // another leg's step agent, at t = 0.58
  std::vector<double> at = advances(r, "L1", 1.85);
  ASSERT_EQ(at.size(), 2u);
  EXPECT_NEAR(at[0], after_boundary(1.2), 1e-9) << "the boundary at 0.6 is held";
  EXPECT_NEAR(at[1], after_boundary(1.8), 1e-9);
}

TEST(StageClock, HoldLastsHoldPeriod) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("L1", p);
  // A hold at 0.6 - hold_period_s no longer covers the boundary; one a tick later does.
  r.run_to(0.6 - p.hold_period_s - p.tick_s);
  r.bus("L2.step.hold", 1);
  std::vector<double> at = advances(r, "L1", 0.65);
  ASSERT_EQ(at.size(), 1u);
  EXPECT_NEAR(at[0], after_boundary(0.6, p), 1e-9);

  Rig held = leg_rig("L1", p);
  held.run_to(0.6 - p.hold_period_s);
  held.bus("L2.step.hold", 1);
  EXPECT_TRUE(advances(held, "L1", 0.65).empty());
}

// A controller that stalls (realtime) steps the newest tick next: a jump in time. The
// oscillator advances by every boundary the jump crossed, as its peers did tick by tick
// (it used to advance by one whatever the gap: a leg back from a 1.2 s stall was a stage
// behind the others).
TEST(StageClock, AJumpInTimeAdvancesByEveryBoundaryItCrossed) {
  for (const double gap : {0.5, 1.25, 2.0, 3.0}) {
    Rig steady = leg_rig("L1");
    Rig stalled = leg_rig("L1");
    for (Rig* r : {&steady, &stalled}) {
      r->bus(kM, 6);
      r->run_to(0.7);
      reinit(*r, "L1", 2);
      r->step();
    }
    const double until = stalled.t() + gap;
    steady.run_to(until);
    stalled.step_after(gap);
    ASSERT_NEAR(stalled.t(), steady.t(), 1e-9);
    // The advance reaches the oscillator a tick later (the loop's one-tick delay).
    steady.step();
    stalled.step();
    EXPECT_EQ(stalled.value("L1.clock"), steady.value("L1.clock")) << "gap " << gap << " s";
    EXPECT_NE(stalled.value("L1.clock"), 2) << "gap " << gap << " s";
  }
}

// ---- oscillator ------------------------------------------------------------------------

TEST(Oscillator, AnnouncesItselfOnStart) {
  Rig r = leg_rig("R2");
  r.step();
  EXPECT_EQ(r.sent("R2.oscillator.hello"), hb::Value{1});
  r.step();
  EXPECT_FALSE(r.sent("R2.oscillator.hello"));
}

TEST(Oscillator, CountsOneToMOnTheCommonClock) {
  Rig r = leg_rig("L1");
  r.bus(kM, 6);
  r.run_to(0.6);
  EXPECT_EQ(r.value("L1.clock"), 0) << "no clock before a re-init: the leg stands";
  r.run_to(0.7);
  reinit(r, "L1", 5);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 5);
  const std::vector<int> expected = {6, 1, 2, 3, 4, 5, 6, 1};
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const double boundary = 1.2 + 0.6 * static_cast<double>(k);
    r.run_to(boundary);
    EXPECT_EQ(r.value("L1.clock"), k == 0 ? 5 : expected[k - 1]);
    r.step();
    EXPECT_EQ(r.value("L1.clock"), expected[k]) << "t=" << r.t();
    // Entering stage 1 is reported to the activate-phasing agent, once a period.
    EXPECT_EQ(r.sent("L1.oscillator.stage1").has_value(), expected[k] == 1) << "t=" << r.t();
  }
}

TEST(Oscillator, ReinitIsClampedAndNewMReTimes) {
  Rig r = leg_rig("L1");
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 9);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 4) << "a re-init beyond M is clamped to M";
  reinit(r, "L1", 1);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 1);
  EXPECT_TRUE(r.sent("L1.oscillator.stage1"));
  r.bus(kM, 0);  // stand
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 0);
  r.run_to(1.3);
  EXPECT_EQ(r.value("L1.clock"), 0) << "a standing oscillator does not advance";
  reinit(r, "L1", 2);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 0) << "re-inits are ignored while standing";
}

// At start-up the coupling agent's own re-init (a local wire) can overtake a first M that
// the bus lost and sent again: it is applied when that M comes, or the leg would stand for
// the whole run. Only before the first M: later, standing ignores re-inits (above).
TEST(Oscillator, AReinitBeforeTheFirstMIsAppliedWithIt) {
  Rig r = leg_rig("L1");
  r.step();
  reinit(r, "L1", 3);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 0) << "no M yet";
  r.bus(kM, 6);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 3);
  EXPECT_EQ(r.value("L1.support.M"), 6);
  r.bus(kM, 0);  // stand
  r.step();
  reinit(r, "L1", 2);
  r.step();
  r.bus(kM, 6);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 0) << "after the first M a re-init while standing is none";
}

// While walking, a new M is in force from the coupling agent's re-init: until then the old
// gait runs on, so that some leg still reaches stage 1 for the activate-phasing agent.
TEST(Oscillator, ANewMWhileWalkingTakesEffectWithTheReinit) {
  Rig r = leg_rig("L1");
  r.bus(kM, 4);
  r.step();
  EXPECT_EQ(r.value("L1.support.M"), 4) << "from standing at once";
  reinit(r, "L1", 1);
  r.step();
  r.bus(kM, 12);  // a slower gait: more stages per period
  r.step();
  EXPECT_FALSE(r.received("L1.support.M"));
  r.run_to(after_boundary(3.0));
  EXPECT_EQ(r.value("L1.clock"), 2) << "five boundaries after 1, still counting to 4";
  EXPECT_EQ(r.value("L1.support.M"), 4) << "the support agent strokes S/(M-2) of the M in force";
  reinit(r, "L1", 9);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 9) << "9 is a clock of M=12";
  EXPECT_TRUE(r.received("L1.support.M"));
  EXPECT_EQ(r.value("L1.support.M"), 12);
  const std::vector<int> expected = {10, 11, 12, 1};
  for (std::size_t k = 0; k < expected.size(); ++k) {
    r.run_to(after_boundary(3.6 + 0.6 * static_cast<double>(k)));
    EXPECT_EQ(r.value("L1.clock"), expected[k]) << "t=" << r.t();
  }
  r.bus(kM, 12);  // the same M again (a leg rejoining): nothing pending
  r.step();
  reinit(r, "L1", 3);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 3);
  EXPECT_FALSE(r.received("L1.support.M"));
}

TEST(Oscillator, AReinitOnAnAdvanceTickWins) {
  Rig r = leg_rig("L1");
  r.bus(kM, 6);
  r.step();
  reinit(r, "L1", 3);
  r.run_to(0.6);
  reinit(r, "L1", 5);  // arrives with the boundary's advance
  r.step();
  ASSERT_TRUE(r.received("L1.oscillator.advance"));
  EXPECT_EQ(r.value("L1.clock"), 5) << "re-initialised, not re-initialised and advanced";
}

// Over a bus with latency a hold can come after the boundary it is for (its stamp,
// hold_stamp): an oscillator that advanced there goes back, as those the hold reached in
// time stayed, and the next boundary advances it with them. One that comes with the
// advance holds it; one for a boundary past does nothing. (20 ms of latency split the
// tripod on the rough course for good: latency_budget_rough in the README.)
TEST(Oscillator, AHoldThatComesAfterItsBoundaryUndoesTheAdvance) {
  Rig r = walking_leg("L1", 4, 4, after_boundary(0.6));
  ASSERT_EQ(r.value("L1.clock"), 1);
  r.bus("L3.step.hold", hc::hold_stamp(1));  // for the boundary at 0.6 s, which begins stage 1
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 4) << "undone";
  EXPECT_FALSE(r.sent("L1.oscillator.stage1")) << "stage 1 was reported; undoing it is not one";
  r.run_to(1.2);
  EXPECT_EQ(r.value("L1.clock"), 4);
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 1) << "the next boundary advances it";
  r.step();
  r.bus("L3.step.hold", hc::hold_stamp(1));  // for 0.6 s: a boundary past
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 1);
  r.run_to(1.8);
  r.bus("R2.find_foothold.hold", hc::hold_stamp(3));  // a searching leg's, with 1.8 s's advance
  r.step();
  ASSERT_TRUE(r.received("L1.oscillator.advance"));
  EXPECT_EQ(r.value("L1.clock"), 1) << "held";
  r.run_to(after_boundary(2.4));
  EXPECT_EQ(r.value("L1.clock"), 2);
}

// The leg an undone advance puts back in its stage is as it was: a foot that landed keeps
// its foothold and holds no one, even on a touch that only the ankle felt (its load sensor
// dead: no second touch latches it again); a foot that began to lift is set down again.
TEST(Oscillator, AnUndoneAdvanceLeavesTheLegAsItWas) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L1"), p);
  hold_foot_height(r, "L1", 0.0);
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(0.0));
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 1);
  r.run_to(0.6 + 0.8 * p.stage_s);
  r.hold_sensor(hc::names::leg_sensor("L1", "ankle"), ankle(0.003));  // landed in stage 2
  r.run_to(1.2);
  const hb::Value landed = r.value("L1.servo.height");
  undo_by_a_late_hold(r, "L1", 2, 3);
  if (::testing::Test::HasFatalFailure()) return;
  for (; r.t() < 1.8 - 1e-9; r.step()) {
    EXPECT_EQ(r.value("L1.servo.height"), landed) << "t=" << r.t();
    EXPECT_FALSE(r.sent("L1.step.hold")) << "t=" << r.t();
  }
  r.run_to(after_boundary(3.0));
  ASSERT_EQ(r.value("L1.clock"), 1);
  r.run_to(3.0 + 0.2 * p.stage_s);
  ASSERT_GT(r.value("L1.servo.height"), landed + pos(0.005)) << "lifting";
  r.bus("L3.step.hold", hc::hold_stamp(5));
  r.step();
  ASSERT_EQ(r.value("L1.clock"), 4);
  r.run_to(3.5);
  EXPECT_EQ(r.value("L1.servo.height"), landed) << "set down on its foothold";
}

// A supporting foot whose advance is undone stands where its stroke ended, and strokes on
// from there at the next boundary (it does not jump to the end of the next stage's stroke:
// the ripple's and the slow wave's feet support over several stages).
TEST(Oscillator, AnUndoneSupportStageKeepsTheStroke) {
  Rig r = walking_leg("L1", 6, 2, 1.2);  // 3 from 0.61 s: the first stage of its support
  const hb::Value stroke_end = r.value("L1.servo.x");
  undo_by_a_late_hold(r, "L1", 2, 4);
  if (::testing::Test::HasFatalFailure()) return;
  for (; r.t() < 1.8 - 1e-9; r.step())
    EXPECT_NEAR(r.value("L1.servo.x"), stroke_end, 1) << "t=" << r.t();
  r.run_to(2.4);
  ASSERT_EQ(r.value("L1.clock"), 4);
  const auto& prm = r.params();
  const double increment = prm.stride_m / 4.0;  // S/(M-2), straight ahead
  EXPECT_NEAR(r.value("L1.servo.x"), stroke_end - pos(increment), 2) << "one stroke on";
}

// A re-init names the stage its clock was computed in (encode_reinit): one the bus delivers
// after a boundary is advanced by the boundaries its receiver advanced at since, so the leg
// lands where its sender meant it (150 ms of latency put the tripod's second phasing round
// after the first boundary and split it: latency_budget in the README). A boundary the
// receiver was held at is none.
TEST(Oscillator, AStampedReinitIsAdvancedByTheBoundariesSinceItWasSent) {
  Rig r = walking_leg("L1", 6, 2, after_boundary(1.2));
  ASSERT_EQ(r.value("L1.clock"), 4);
  r.bus("L3.coupling_agent.L1clock", hc::encode_reinit(5, 1));  // 5, in stage 1
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 6) << "5 and the boundary at 1.2 s";
  r.bus("L3.coupling_agent.L1clock", hc::encode_reinit(5, 2));  // in this stage
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 5);
  r.run_to(1.78);
  r.bus("L3.step.hold", hc::hold_stamp(3));  // in time for 1.8 s
  r.run_to(1.85);
  ASSERT_EQ(r.value("L1.clock"), 5) << "held";
  r.bus("L3.coupling_agent.L1clock", hc::encode_reinit(3, 2));  // 3, in stage 2
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 3) << "no boundary advanced it since";
  r.bus("L3.coupling_agent.L1clock", hc::encode_reinit(2, 10));  // 2, in stage 2 (mod 8)
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 2);
}

// A leg not yet phased (M known, no clock: it stands until its first re-init) counts the
// boundaries too: the first re-init of a walk, late by one, still puts it in its sender's
// phase (the sender's own copy, a local wire, was in time and advanced with the boundary).
TEST(Oscillator, AStampedReinitPhasesALegThatStoodSinceItWasSent) {
  Rig r = leg_rig("L1");
  r.bus(kM, 4);
  r.run_to(after_boundary(0.6) + 0.04);
  ASSERT_EQ(r.value("L1.clock"), 0);
  r.bus("L3.coupling_agent.L1clock", hc::encode_reinit(2, 0));  // 2, in stage 0
  r.step();
  EXPECT_EQ(r.value("L1.clock"), 3);
}

// ---- ground_contact --------------------------------------------------------------------

TEST(GroundContact, AnkleOrLoadWithHysteresis) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "R1"), p);
  const std::string ankle_s = hc::names::leg_sensor("R1", "ankle");
  const std::string load_s = hc::names::leg_sensor("R1", "load");
  auto feed = [&](double ankle_m, double load_n) {
    r.hold_sensor(ankle_s, ankle(ankle_m));
    r.hold_sensor(load_s, load(load_n));
    r.step();
  };
  const double on_load = p.contact_load_n, on_ankle = p.contact_ankle_m;
  feed(0.0, 0.0);
  EXPECT_TRUE(r.received("R1.step.contact")) << "the first reading is always reported";
  EXPECT_EQ(r.value("R1.step.contact"), 0);
  feed(0.0, 0.9 * on_load);
  EXPECT_FALSE(r.received("R1.step.contact")) << "only changes are reported";
  feed(0.0, 1.1 * on_load);
  EXPECT_TRUE(r.received("R1.step.contact"));
  EXPECT_EQ(r.value("R1.step.contact"), 1);
  feed(0.0, 0.6 * on_load);  // above half the threshold: still in contact
  EXPECT_FALSE(r.received("R1.step.contact"));
  feed(0.0, 0.4 * on_load);
  EXPECT_EQ(r.value("R1.step.contact"), 0);
  EXPECT_TRUE(r.received("R1.step.contact"));
  feed(1.2 * on_ankle, 0.0);  // the ankle alone is enough
  EXPECT_EQ(r.value("R1.step.contact"), 1);
  feed(0.6 * on_ankle, 0.0);
  EXPECT_EQ(r.value("R1.step.contact"), 1);
  feed(0.4 * on_ankle, 0.4 * on_load);
  EXPECT_EQ(r.value("R1.step.contact"), 0);
  feed(0.9 * on_ankle, 0.9 * on_load);
  EXPECT_EQ(r.value("R1.step.contact"), 0) << "neither above its threshold";
}

// ---- lift ------------------------------------------------------------------------------

TEST(Lift, RaisesTheFootInStageOne) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("L2", p);
  r.bus(kM, 6);
  r.step();
  reinit(r, "L2", 6);
  r.run_to(0.6);
  EXPECT_EQ(r.value("L2.servo.height"), 0);
  r.step();
  ASSERT_EQ(r.value("L2.clock"), 1);
  // The rise is timed from the boundary of the common clock, fast at first so that the foot
  // leaves the ground as the stage starts.
  const double u = p.tick_s / (0.4 * p.stage_s);
  EXPECT_EQ(r.value("L2.servo.height"), pos(p.model.step_height * (1 - (1 - u) * (1 - u))))
      << "quick start";
  const double rise_s = 0.4 * p.stage_s;
  r.run_to(0.6 + rise_s / 2);
  EXPECT_EQ(r.value("L2.servo.height"), pos(p.model.step_height * 0.75));
  hb::Value last = r.value("L2.servo.height");
  while (r.t() < 1.19 - 1e-9) {
    r.step();
    EXPECT_GE(r.value("L2.servo.height"), last) << "t=" << r.t();
    last = r.value("L2.servo.height");
    if (r.t() >= 0.6 + rise_s - 1e-9) {
      EXPECT_EQ(last, pos(p.model.step_height)) << "t=" << r.t();
    }
  }
}

// ---- swing -----------------------------------------------------------------------------

struct SwingCase {
  std::string_view leg;
  int direction;
  double turn;
  double aep_in_half_strides;  // expected AEP / (stride/2)
};

void PrintTo(const SwingCase& c, std::ostream* os) {
  *os << case_name(c.leg, c.direction, c.turn);
}

class Swing : public ::testing::TestWithParam<SwingCase> {};

TEST_P(Swing, CarriesTheFootToTheAepInStagesOneAndTwo) {
  const SwingCase c = GetParam();
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig(c.leg, p);
  const double aep = c.aep_in_half_strides * p.stride_m / 2;
  const double x0 = -0.8 * aep + 0.01;  // where the power stroke left the foot
  r.hold_sensor(hc::names::leg_sensor(c.leg, "swing_pos"),
                angle(hannibal::model::swing_for_offset(p.model, x0)));
  r.bus(kM, 6);
  r.bus(kDirection, static_cast<hb::Value>(c.direction));
  r.bus(kTurn, hc::to_value(c.turn, hc::units::kTurn));
  r.step();
  reinit(r, c.leg, 6);
  r.run_to(after_boundary(0.6));
  ASSERT_EQ(r.value(reg(c.leg, "clock")), 1);
  // The start is the measured position, as the servo sees it.
  const double measured = hannibal::model::offset_for_swing(
      p.model, r.value(reg(c.leg, "swing.swing_pos")) * hc::units::kAngle);
  EXPECT_NEAR(r.value(reg(c.leg, "servo.x")), pos(measured), 1);
  EXPECT_NEAR(measured, x0, 1e-3);
  r.run_to(0.6 + 0.5 * p.swing_stages * p.stage_s);  // half of the swing
  EXPECT_NEAR(r.value(reg(c.leg, "servo.x")), pos((measured + aep) / 2), 1);
  r.run_to(0.6 + p.swing_stages * p.stage_s);
  EXPECT_EQ(r.value(reg(c.leg, "servo.x")), pos(aep));
  r.run_to(1.8);
  ASSERT_EQ(r.value(reg(c.leg, "clock")), 2);
  EXPECT_EQ(r.value(reg(c.leg, "servo.x")), pos(aep)) << "at the AEP at the end of stage 2";
}

// Positive turn shortens the left stride (reversing it at +1), negative the right one;
// backward walking swaps AEP and PEP.
INSTANTIATE_TEST_SUITE_P(
    DirectionAndTurn, Swing,
    ::testing::Values(SwingCase{"L1", 1, 0.0, 1.0}, SwingCase{"R3", 1, 0.0, 1.0},
                      SwingCase{"L2", -1, 0.0, -1.0}, SwingCase{"L1", 1, 0.25, 0.5},
                      SwingCase{"R1", 1, 0.25, 1.0}, SwingCase{"R2", 1, -0.25, 0.5},
                      SwingCase{"L3", 1, -0.25, 1.0}, SwingCase{"L3", 1, 1.0, -1.0},
                      SwingCase{"R3", 1, 1.0, 1.0}, SwingCase{"R1", 1, -1.0, -1.0},
                      SwingCase{"R2", -1, 0.25, -1.0}),
    [](const ::testing::TestParamInfo<SwingCase>& i) {
      return case_name(i.param.leg, i.param.direction, i.param.turn);
    });

// ---- step ------------------------------------------------------------------------------

TEST(Step, LowersTheFootInStageTwoAndSearchesBelow) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L3"), p);  // no ground under this foot
  hold_foot_height(r, "L3", 0.0);
  r.bus(kM, 6);
  r.step();
  reinit(r, "L3", 1);
  r.run_to(after_boundary(0.6));
  ASSERT_EQ(r.value("L3.clock"), 2);
  EXPECT_NEAR(r.value("L3.servo.height"), pos(p.model.step_height), 1)
      << "stage 2 starts where the lift left it";
  // It holds the height while the swing goes on, then lowers, arriving at the nominal ground
  // the touch-down lead before the end of the stage (figure 17's touch-down at the AEP).
  const double lower_from = p.step_lower_from * p.stage_s;
  // (earlier by the actuation delay, so that the foot, not the command, arrives then).
  const double touch_s = p.stage_s - p.touchdown_lead_s - p.actuation_delay_s;
  r.run_to(0.6 + lower_from);
  EXPECT_NEAR(r.value("L3.servo.height"), pos(p.model.step_height), 1) << "held while swinging";
  hb::Value last = r.value("L3.servo.height");
  while (r.t() < 0.6 + touch_s - p.tick_s - 1e-9) {
    r.step();
    EXPECT_LE(r.value("L3.servo.height"), last) << "t=" << r.t();
    last = r.value("L3.servo.height");
  }
  EXPECT_NEAR(last, pos(p.approach_m * p.tick_s / p.approach_s), 1)
      << "a tick above the nominal ground, approaching slowly";
  r.run_to(1.19);
  EXPECT_LT(r.value("L3.servo.height"), 0) << "past the nominal ground: reaching down";
  r.run_to(0.6 + touch_s + 0.5 * p.stage_s + 0.3);
  EXPECT_EQ(r.value("L3.servo.height"), pos(-p.step_search_depth_m))
      << "down to the search depth, no further";
}

TEST(Step, HoldsEveryLegWhileTheFootFindsNoGround) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "R3"), p);
  r.bus(kM, 6);
  r.step();
  reinit(r, "R3", 6);
  // Stage 1 (0.6 .. 1.2) has no ground contact either, but only a stepping leg holds.
  for (r.step(); r.t() < after_boundary(1.2) - 1e-9; r.step())
    EXPECT_FALSE(r.sent("R3.step.hold")) << "t=" << r.t();
  ASSERT_EQ(r.value("R3.clock"), 2);
  for (double boundary : {1.8, 2.4}) {
    while (r.t() < boundary - 0.015) {
      r.step();
      const bool lead = r.t() > boundary - p.hold_lead_s - 0.005;
      // One broadcast hold message on each of the last ticks before the boundary.
      // Stamped with the boundary it is for (hold_stamp: a late copy undoes its advance).
      const auto stamp = hc::hold_stamp(static_cast<std::int32_t>(std::lround(boundary / 0.6)));
      EXPECT_EQ(r.sent("R3.step.hold"), lead ? std::optional<hb::Value>(stamp) : std::nullopt)
          << "t=" << r.t();
      if (lead) {
        EXPECT_EQ(r.sent_to("R3.step.hold"), hb::kBroadcast);
      }
    }
    r.run_to(after_boundary(boundary));
    EXPECT_EQ(r.value("R3.clock"), 2) << "its own oscillator is held at " << boundary;
  }
  // The foot finds the ground: the step agent lets the clock go on.
  r.hold_sensor(hc::names::leg_sensor("R3", "load"), load(5.0));
  for (r.step(); r.t() < 3.0 - 1e-9; r.step())
    EXPECT_FALSE(r.sent("R3.step.hold")) << "t=" << r.t();
  r.run_to(after_boundary(3.0));
  EXPECT_EQ(r.value("R3.clock"), 3);
}

TEST(Step, FirstTouchLatchesTheHeight) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L1"), p);
  hold_foot_height(r, "L1", 0.003);  // within the flat-ground tolerance
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 1);
  r.run_to(0.6 + 0.7 * p.stage_s);  // stage 2, foot still above the nominal ground
  const hb::Value before = r.value("L1.servo.height");
  ASSERT_GT(before, 0);
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));  // a high step: ground now
  r.step();
  const hb::Value latched = r.value("L1.servo.height");
  EXPECT_EQ(latched, 0) << "a touch near the nominal ground latches the foot at the nominal ground";
  // The load flickers off and on again once the nominal stroke would be below the ground.
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(0.0));
  for (r.step(); r.t() < 1.2 - 1e-9; r.step()) {
    if (r.t() > 1.15 - 1e-9) r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
    EXPECT_EQ(r.value("L1.servo.height"), latched) << "t=" << r.t();
    EXPECT_FALSE(r.sent("L1.step.hold")) << "t=" << r.t();
  }
  r.run_to(after_boundary(1.2));
  EXPECT_EQ(r.value("L1.clock"), 3);
}

// Figure 12's complementary sensors: an ankle that reports contact all through the step
// (stuck on, or biased; failure recognition masks it only seconds later), the foot lifted
// clear, is no touch until the F1 load sensor feels the ground too. Latched at once, the
// foot stood in the air for its support and the body tipped onto it (L3's ankle biased by
// 4 mm at 5 s on flat ground walked 0.72 m in 20 s where the fault-free run walks 1.56).
TEST(Step, AContactReportedAllAlongIsATouchOnlyOnceTheLoadSensorFeelsIt) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L1"), p);
  hold_foot_height(r, "L1", p.model.step_height);  // in the air
  r.hold_sensor(hc::names::leg_sensor("L1", "ankle"), ankle(0.004));
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 1);
  r.run_to(after_boundary(0.6));
  ASSERT_EQ(r.value("L1.clock"), 2);
  r.run_to(0.6 + 0.98 * p.stage_s);
  EXPECT_LT(r.value("L1.servo.height"), pos(0.005)) << "lowered to the ground, not latched above";
  hold_foot_height(r, "L1", 0.0);
  r.step();
  r.step();
  EXPECT_LT(r.value("L1.servo.height"), 0) << "reaching down: the ankle alone is no touch";
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));  // the ground, felt
  r.step();
  EXPECT_EQ(r.value("L1.servo.height"), 0) << "latched at the ground";
  for (int i = 0; i < 5; ++i) {
    r.step();
    EXPECT_EQ(r.value("L1.servo.height"), 0) << "and held there, t=" << r.t();
  }
}

// Figure 17's small obstacle: a foot that lands on something higher stands on it through
// the support phase and lifts from it; it is never driven back down to the nominal ground.
TEST(Step, AFootOnAStoneStaysOnTheStone) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L1"), p);
  const double stone = 0.015;
  hold_foot_height(r, "L1", stone + 0.02);  // in the air above the stone
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 1);
  r.run_to(0.6 + 0.7 * p.stage_s);
  hold_foot_height(r, "L1", stone);  // it lands on the stone
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
  r.step();
  const hb::Value on_stone = pos(stone - p.foothold_preload_m);
  EXPECT_NEAR(r.value("L1.servo.height"), on_stone, 2) << "latched where the foot is";
  r.run_to(after_boundary(1.2));
  ASSERT_EQ(r.value("L1.clock"), 3);
  for (; r.t() < 2.4 - 1e-9; r.step()) {
    EXPECT_NEAR(r.value("L1.servo.height"), on_stone, 2) << "support on the stone, t=" << r.t();
  }
  r.run_to(after_boundary(2.4) + 0.4 * p.stage_s);
  ASSERT_EQ(r.value("L1.clock"), 1);
  EXPECT_NEAR(r.value("L1.servo.height"), on_stone + pos(p.model.step_height), 2)
      << "the next lift is a step height above the stone";
}

// A step down (a decline, off a stone; within h/4, deeper is no foothold: figure 17's
// cliff, FindFoothold.*): the foot stands where it found ground, the leg shortens back to
// the nominal stance over the support phase (the body comes down with the ground), and the
// next lift starts from there, never below the ground.
TEST(Step, AFootThatSteppedDownComesBackToTheNominalStance) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, "L1"), p);
  const double down = -0.02;
  hold_foot_height(r, "L1", 0.02);
  r.bus(kM, 4);
  r.step();
  reinit(r, "L1", 1);
  r.run_to(0.6 + 0.98 * p.stage_s);
  hold_foot_height(r, "L1", down);  // it finds ground 2 cm low
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
  r.step();
  EXPECT_NEAR(r.value("L1.servo.height"), pos(down - p.foothold_preload_m), 2);
  r.run_to(after_boundary(1.8) + p.tick_s);
  ASSERT_EQ(r.value("L1.clock"), 3);
  const hb::Value early = r.value("L1.servo.height");
  EXPECT_LT(early, pos(down / 2)) << "still low as the support starts";
  r.run_to(2.4 + 0.6 - 2 * p.tick_s);
  ASSERT_EQ(r.value("L1.clock"), 4);
  EXPECT_NEAR(r.value("L1.servo.height"), 0, pos(0.001)) << "back at the nominal stance";
  r.run_to(after_boundary(3.0) + p.tick_s);
  ASSERT_EQ(r.value("L1.clock"), 1);
  EXPECT_GE(r.value("L1.servo.height"), 0) << "the lift starts at the stance, not below";
}

// After a step down, a touch a little above the lower last foothold (within the
// flat-ground tolerance) is where the foot is, less the preload: a search stepping back up
// a gentle decline finds each foothold a little higher than the last. Taken for the last
// one, the footholds of such a search were level (FindFoothold.FootholdsFalling...). A touch
// a little below it is the last foothold, as it always was: the rule tried first, which
// snapped to the nominal ground only, latched each late-read touch (the foot already
// pressed down, the centralised hosting's 100 ms sensing) a little deeper than the last, and
// the stance sank step by step (85 kbit/s: the body pushed up 2 cm, turned over). And a
// touch back at the nominal ground is the nominal ground (it used to latch one preload
// below it, and every later touch there snapped to that).
TEST(Step, NearALowerLastFootholdATouchAboveItIsWhereTheFootIsOneBelowIsIt) {
  hc::ControllerParams p = rig_params();
  const double down = -0.02;
  const double last = down - p.foothold_preload_m;
  // The second step's touch, `next`; what it latches.
  const auto second_foothold = [&](double next) {
    SCOPED_TRACE("second touch at " + std::to_string(next) + " m");
    Rig r(hc::build_for_host(p, "L1"), p);
    hold_foot_height(r, "L1", 0.02);
    r.bus(kM, 4);
    r.step();
    reinit(r, "L1", 1);
    r.run_to(0.6 + 0.98 * p.stage_s);
    hold_foot_height(r, "L1", down);
    r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
    r.step();
    EXPECT_NEAR(r.value("L1.servo.height"), pos(last), 2);
    r.run_to(after_boundary(3.0) + p.tick_s);
    EXPECT_EQ(r.value("L1.clock"), 1) << "the next step";
    hold_foot_height(r, "L1", 0.02);
    r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(0.0));
    r.run_to(3.6 + 0.98 * p.stage_s);
    EXPECT_EQ(r.value("L1.clock"), 2);
    hold_foot_height(r, "L1", next);
    r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
    r.step();
    return r.value("L1.servo.height");
  };
  const double above = last + 0.7 * p.flat_ground_tolerance_m;
  EXPECT_NEAR(second_foothold(above), pos(above - p.foothold_preload_m), 2)
      << "a touch above the last foothold: where the foot is, not the last one " << pos(last);
  const double below = last - 0.5 * p.flat_ground_tolerance_m;
  EXPECT_NEAR(second_foothold(below), pos(last), 2)
      << "a touch a little below it: the last foothold, not " << pos(below - p.foothold_preload_m);
  EXPECT_EQ(second_foothold(0.0), 0) << "a touch back at the nominal ground: the nominal ground";
}

// Figure 12 on the whole robot: one recovering leg without ground holds all six.
TEST(Step, OneFootWithoutGroundHoldsTheRobot) {
  hc::ControllerParams p = rig_params();
  Rig r = robot_rig(p);
  r.hold_sensor(hc::names::leg_sensor("R3", "load"), load(0.0));
  r.sensor_once(hc::names::kBodyGait, 4);
  r.run_to(0.1);  // the command crosses the delayed speed -> oscillator and coupling wires
  // Tripod from standing: R3 is at 3, so it steps (clock 2) in 1.8 .. 2.4.
  ASSERT_EQ(r.value("R3.clock"), 3);
  r.run_to(2.39);
  ASSERT_EQ(r.value("R3.clock"), 2);
  std::array<int, 6> before{};
  for (std::size_t i = 0; i < 6; ++i) before[i] = r.value(reg(hc::kLegHosts[i], "clock"));
  r.run_to(3.0);
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_EQ(r.value(reg(hc::kLegHosts[i], "clock")), before[i]) << hc::kLegHosts[i];
  r.hold_sensor(hc::names::leg_sensor("R3", "load"), load(5.0));
  r.run_to(after_boundary(3.6));
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(r.value(reg(hc::kLegHosts[i], "clock")), before[i] % 4 + 1)
        << hc::kLegHosts[i] << " released";
  }
}

// ---- support ---------------------------------------------------------------------------

struct SupportCase {
  std::string_view leg;
  int m;
  int direction;
  double turn;
  double aep_in_half_strides;
};

void PrintTo(const SupportCase& c, std::ostream* os) {
  *os << "M=" << c.m << " " << case_name(c.leg, c.direction, c.turn);
}

class Support : public ::testing::TestWithParam<SupportCase> {};

TEST_P(Support, MovesSOverMMinusTwoPerStageToThePep) {
  const SupportCase c = GetParam();
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig(c.leg, p);
  const double aep = c.aep_in_half_strides * p.stride_m / 2;
  const double increment = 2 * aep / (c.m - 2);  // S/(M-2) towards the PEP
  r.bus(kM, static_cast<hb::Value>(c.m));
  r.bus(kDirection, static_cast<hb::Value>(c.direction));
  r.bus(kTurn, hc::to_value(c.turn, hc::units::kTurn));
  r.step();
  reinit(r, c.leg, 2);
  for (int stage = 3; stage <= c.m; ++stage) {
    const double start = 0.6 * (stage - 2);
    const double x0 = aep - (stage - 3) * increment;
    r.run_to(start);  // the boundary: the stroke of the stage before ends here
    EXPECT_NEAR(r.value(reg(c.leg, "servo.x")), pos(x0), 1) << "stage " << stage;
    r.step();
    ASSERT_EQ(r.value(reg(c.leg, "clock")), stage);
    EXPECT_EQ(r.value(reg(c.leg, "servo.height")), 0) << "stage " << stage;
    r.run_to(start + 0.3);
    EXPECT_NEAR(r.value(reg(c.leg, "servo.x")), pos(x0 - increment / 2), 1) << "stage " << stage;
    EXPECT_EQ(r.value(reg(c.leg, "servo.height")), 0) << "stage " << stage;
  }
  r.run_to(0.6 * (c.m - 1));
  EXPECT_NEAR(r.value(reg(c.leg, "servo.x")), pos(-aep), 1) << "at the PEP";
  r.step();
  EXPECT_EQ(r.value(reg(c.leg, "clock")), 1) << "the recovery starts right after the PEP";
}

INSTANTIATE_TEST_SUITE_P(
    GaitsDirectionAndTurn, Support,
    ::testing::Values(SupportCase{"L1", 4, 1, 0.0, 1.0}, SupportCase{"R2", 6, 1, 0.0, 1.0},
                      SupportCase{"L3", 12, 1, 0.0, 1.0}, SupportCase{"R1", 6, -1, 0.0, -1.0},
                      SupportCase{"L2", 6, 1, 0.5, 0.0}, SupportCase{"R2", 6, 1, 0.5, 1.0},
                      SupportCase{"R3", 6, 1, -0.25, 0.5}, SupportCase{"L1", 6, 1, 1.0, -1.0}),
    [](const ::testing::TestParamInfo<SupportCase>& i) {
      return "M" + std::to_string(i.param.m) + "_" +
             case_name(i.param.leg, i.param.direction, i.param.turn);
    });

TEST(Support, StandingLegHoldsWhereItIs) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("L1", p);
  r.hold_sensor(hc::names::leg_sensor("L1", "swing_pos"),
                angle(hannibal::model::swing_for_offset(p.model, 0.02)));
  r.bus(kM, 6);
  r.step();
  reinit(r, "L1", 4);
  r.run_to(0.3);
  r.bus(kM, 0);  // stand
  r.step();
  ASSERT_EQ(r.value("L1.clock"), 0);
  const double measured = hannibal::model::offset_for_swing(
      p.model, r.value("L1.support.swing_pos") * hc::units::kAngle);
  while (r.t() < 2.0) {
    r.step();
    EXPECT_EQ(r.value("L1.servo.x"), pos(measured)) << "t=" << r.t();
    EXPECT_EQ(r.value("L1.servo.height"), 0) << "t=" << r.t();
  }
}

TEST(Support, NeverPastThePep) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("R2", p);
  const double pep = -p.stride_m / 2;
  // A re-init late in the stroke (a gait change) with the foot already near the PEP.
  r.hold_sensor(hc::names::leg_sensor("R2", "swing_pos"),
                angle(hannibal::model::swing_for_offset(p.model, 0.8 * pep)));
  r.bus(kM, 6);
  r.step();
  reinit(r, "R2", 5);
  r.step();
  while (r.t() < 1.2 - 1e-9) {
    r.step();
    EXPECT_GE(r.value("R2.servo.x"), pos(pep)) << "t=" << r.t();
  }
  EXPECT_EQ(r.value("R2.servo.x"), pos(pep));
}

// A reversal (the backup agent, figure 15) mid-stroke: the foot stands where it is until its
// next recovery (its tripod mates stand at the new PEP: stroking alone, it would slide),
// and strokes the new way once placed for it.
TEST(Support, AReversalStandsTheFootUntilItsNextRecovery) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("L1", p);
  const double increment = p.stride_m / 4;  // M = 6
  r.bus(kM, 6);
  r.bus(kDirection, 1);
  r.step();
  reinit(r, "L1", 2);
  r.run_to(0.6 + 0.3);
  ASSERT_EQ(r.value("L1.clock"), 3);
  EXPECT_NEAR(r.value("L1.servo.x"), pos(p.stride_m / 2 - increment / 2), 1) << "forward";
  r.bus(kDirection, -1);
  r.step();
  const hb::Value stood = r.value("L1.servo.x");
  EXPECT_NEAR(stood, pos(p.stride_m / 2 - increment / 2), 5) << "a tick on";
  while (r.t() < 3.0 - 1e-9) {
    r.step();
    EXPECT_EQ(r.value("L1.servo.x"), stood) << "t=" << r.t();
  }
  // Placed for backward walking (at its AEP, behind), it strokes forward, towards the PEP.
  r.run_to(after_boundary(4.2) + 0.3);
  ASSERT_EQ(r.value("L1.clock"), 3);
  EXPECT_NEAR(r.value("L1.servo.x"), pos(-p.stride_m / 2 + increment / 2), 5) << "backward";
}

// ---- servo -----------------------------------------------------------------------------

TEST(Servo, FootTargetsToJointTargets) {
  hc::ControllerParams p = rig_params();
  for (std::string_view leg : {"L1", "R2"}) {
    Rig r = leg_rig(leg, p);
    r.bus(kM, 6);
    r.step();
    reinit(r, leg, 6);
    int checked = 0;
    while (r.t() < 3.0) {
      r.step();
      if (r.ctx().tick() % 7 != 0) continue;
      const double x = r.value(reg(leg, "servo.x")) * hc::units::kPosition;
      const double h = r.value(reg(leg, "servo.height")) * hc::units::kPosition;
      const hannibal::model::LegJoints q = hannibal::model::lifted_joints(
          p.model, static_cast<int>(leg_index(leg)), x, p.model.clearance, h);
      EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "lift_cmd")), angle(q.lift))
          << leg << " t=" << r.t();
      EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "swing_cmd")), angle(q.swing))
          << leg << " t=" << r.t();
      EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "ext_cmd")),
                hc::to_value(q.extension, hc::units::kExtension))
          << leg << " t=" << r.t();
      ++checked;
    }
    EXPECT_GT(checked, 30);
  }
}

// ---- coupling agent --------------------------------------------------------------------

TEST(Coupling, ReinitialisesEveryLegRelativeToItsOwnClock) {
  Rig r = leg_rig("L1");
  r.bus(kM, 6);
  r.step();
  reinit(r, "L1", 4);
  r.step();
  r.bus("body.activate_phasing.activate_L1", 6);
  r.step();
  // Ripple (figure 9: L1 3, L2 5, L3 1, R1 6, R2 2, R3 4) shifted so that L1 is at 4.
  const std::map<std::string, int> expected = {
      {"L2", 6}, {"L3", 2}, {"R1", 1}, {"R2", 3}, {"R3", 5}};
  for (const auto& [leg, clock] : expected) {
    EXPECT_EQ(sent_clock(r, "L1.coupling_agent." + leg + "clock"), clock) << leg;
    // Stamped with the stage of the own clock it was computed from.
    EXPECT_EQ(hc::decode_reinit(r.sent("L1.coupling_agent." + leg + "clock").value_or(0)).stage, 0);
  }
  EXPECT_EQ(r.value("L1.clock"), 4) << "its own clock is the reference";
  r.step();
  for (const auto& [leg, clock] : expected)
    EXPECT_FALSE(r.sent("L1.coupling_agent." + leg + "clock")) << leg;
}

TEST(Coupling, TripodFromTheRearLeg) {
  Rig r = leg_rig("R3");
  r.bus(kM, 4);
  r.step();
  reinit(r, "R3", 1);
  r.step();
  r.bus("body.activate_phasing.activate_R3", 4);
  r.step();
  // Tripod: R3 at 3 in the table, here at 1, so everyone is two stages back.
  const std::map<std::string, int> expected = {
      {"L1", 3}, {"L2", 1}, {"L3", 3}, {"R1", 1}, {"R2", 3}};
  for (const auto& [leg, clock] : expected) {
    EXPECT_EQ(sent_clock(r, "R3.coupling_agent." + leg + "clock"), clock) << leg;
  }
}

namespace {
// The network with a probe wire into one leg's coupling behaviour, so that a test can send
// it received activation.
Rig coupling_probe_rig(std::string_view leg) {
  hc::ControllerParams p = rig_params();
  hb::NetworkBuilder b = hc::describe_network(p);
  b.sensor("probe.activation", {.host = std::string(leg)});
  b.connect("probe.activation", std::string(leg) + ".coupling");
  Rig r(b.build({.hosts = {std::string(leg)}}), p);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(10.0));
  return r;
}
}  // namespace

TEST(Coupling, ActivationConstantRangeAndThreshold) {
  Rig r = coupling_probe_rig("L3");
  const hb::BehaviorId gate = r.net().behavior("L3.coupling");
  r.step();
  EXPECT_EQ(r.ctx().activation(gate), 10) << "+10 with nothing received";
  EXPECT_TRUE(r.ctx().active(gate));
  const std::vector<std::pair<hb::Value, int>> cases = {{0, 10},    {-1, 9},     {-30, -20},
                                                        {-31, -20}, {-500, -20}, {20, 30},
                                                        {30, 40},   {31, 40},    {500, 40}};
  for (const auto& [received, level] : cases) {
    r.sensor_once("probe.activation", received);
    r.step();
    EXPECT_EQ(r.ctx().activation(gate), level) << "received " << received;
  }
  // Threshold 10: at 9 it goes inactive, at 10 it is active again on that very tick.
  for (int k = 0; k < 10; ++k) {
    r.sensor_once("probe.activation", -1);
    r.step();
  }
  EXPECT_FALSE(r.ctx().active(gate)) << "activation 9";
  r.step();
  EXPECT_EQ(r.ctx().activation(gate), 10);
  EXPECT_TRUE(r.ctx().active(gate)) << "activation 10";
}

TEST(Coupling, ContinuanceAndAnInactiveAgentDoesNothing) {
  Rig r = coupling_probe_rig("L3");
  const hb::BehaviorId gate = r.net().behavior("L3.coupling");
  r.bus(kM, 6);
  r.run_to(0.5);
  ASSERT_TRUE(r.ctx().active(gate));
  // Just below the threshold from 0.51 on: active for less than 0.05 s more.
  std::vector<bool> active;
  for (int k = 0; k < 8; ++k) {
    r.sensor_once("probe.activation", -1);
    r.step();
    active.push_back(r.ctx().active(gate));
  }
  EXPECT_EQ(active, (std::vector<bool>{true, true, true, true, false, false, false, false}));
  r.sensor_once("probe.activation", -1);
  r.bus("body.activate_phasing.activate_L3", 6);
  r.step();
  EXPECT_FALSE(r.sent("L3.coupling_agent.L1clock")) << "an inactive coupling agent sends nothing";
  r.step();  // released
  EXPECT_TRUE(r.ctx().active(gate));
  r.bus("body.activate_phasing.activate_L3", 6);
  r.step();
  EXPECT_EQ(sent_clock(r, "L3.coupling_agent.L1clock"), 3);  // L3 standing counts as 1
}
