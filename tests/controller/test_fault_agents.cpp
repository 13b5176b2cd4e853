// Fault tolerance (controller/src/fault_agents.cpp), driven through built networks with it
// on: the peer watch and the five-legged gait on the body's host, and one leg's failure
// recognition (joints that do not follow, a contact sensor outvoted).
#include <array>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <tuple>

#include <gtest/gtest.h>

#include "rig.hpp"

namespace {

using namespace ctl_test;

// The body's network, walking the tripod, hearing the legs' heartbeats.
struct BodyWithPeers {
  hc::ControllerParams p;
  Rig r{hc::build_for_host(p, "body"), p};
  std::set<std::string> silent;  // legs whose heartbeats stop
  hb::Value beat_value = 1;      // 2: lame
  std::string lame_leg;

  BodyWithPeers() {
    r.sensor_once(hc::names::kBodyGait, 4);
    r.step();
  }
  // Every leg not silent beats on each boundary of the common clock (the tick after it, as
  // a broadcast crosses the bus), until `until_s`.
  void run_to(double until_s) {
    const double stage = p.stage_s;
    while (r.t() < until_s - 1e-9) {
      const double next = r.t() + p.tick_s;
      const double k = std::round(next / stage);
      if (std::abs(next - k * stage - p.tick_s) < 1e-6) {
        for (std::string_view leg : hc::kLegHosts) {
          if (silent.count(std::string(leg)) != 0) continue;
          r.bus(std::string(leg) + ".failure_recognition.heartbeat",
                leg == lame_leg ? beat_value : 1);
        }
      }
      r.step();
      if (::testing::Test::HasFatalFailure()) return;
    }
  }
  int stages() const { return r.value("body.stages"); }
  bool five_legged() const { return r.value("body.five_legged_active") != 0; }
  bool peer_lost() const { return r.value("body.peer_lost_active") != 0; }
};

}  // namespace

TEST(PeerWatch, ALegSilentForFourStagesIsLostAndTheBodyWalksTheSlowWave) {
  BodyWithPeers b;
  b.run_to(3.0);
  EXPECT_EQ(b.stages(), 4);
  EXPECT_FALSE(b.five_legged());
  EXPECT_FALSE(b.peer_lost());
  // R2's last heartbeat was for the boundary at 2.4 (counted once with the others' of that
  // boundary); the others' lost_after_messages-th is for the one that many stages less one
  // later, and the verdict lost_grace_s after that.
  b.silent.insert("R2");
  const double overdue = 2.4 + (b.p.lost_after_messages - 1) * b.p.stage_s;
  b.run_to(overdue + b.p.lost_grace_s - 0.05);
  EXPECT_FALSE(b.peer_lost()) << "lost before its heartbeats were overdue and the grace passed";
  b.run_to(overdue + b.p.lost_grace_s + 0.05);
  EXPECT_TRUE(b.peer_lost());
  EXPECT_TRUE(b.five_legged());
  EXPECT_EQ(b.stages(), 12) << "a lost leg: the slow wave";
  EXPECT_EQ(b.r.var("body.peer_watch.lost"), 1 << 4) << "R2 is bit 4";
}

TEST(PeerWatch, ALostLegIsBackWithItsHelloAndTheCommandedGaitReturns) {
  BodyWithPeers b;
  b.silent.insert("R2");
  b.run_to(5.0);
  ASSERT_EQ(b.stages(), 12);
  b.silent.clear();
  b.r.bus("R2.oscillator.hello", 1);  // a restarted process says hello before it beats
  b.r.step();
  b.r.step();
  EXPECT_FALSE(b.peer_lost());
  EXPECT_FALSE(b.five_legged());
  EXPECT_EQ(b.stages(), 4);
}

TEST(PeerWatch, EveryLegBeatingIsNeverALossEvenAfterAGaitChange) {
  BodyWithPeers b;
  b.run_to(4.0);
  b.r.sensor_once(hc::names::kBodyGait, 12);
  b.run_to(10.0);
  b.r.sensor_once(hc::names::kBodyGait, 4);
  b.run_to(15.0);
  EXPECT_FALSE(b.peer_lost());
  EXPECT_EQ(b.r.var("body.peer_watch.lost"), 0);
  EXPECT_EQ(b.stages(), 4);
}

TEST(PeerWatch, ALameLegSaysSoAndTheBodyWalksTheFiveLeggedGaitLevelInRoll) {
  BodyWithPeers b;
  b.run_to(2.0);
  b.lame_leg = "L2";
  b.beat_value = 2;
  b.r.hold_sensor(hc::names::kBodyRoll, angle(-4.0 * hc::kDegree));  // the L2 corner sags
  b.run_to(2.7);
  EXPECT_TRUE(b.five_legged());
  EXPECT_FALSE(b.peer_lost());
  EXPECT_EQ(b.stages(), hc::kFiveLeggedStages) << "a lame leg lifted clear: five legs, M = 5";
  EXPECT_EQ(b.r.var("body.peer_watch.lame"), 1 << 1) << "L2 is bit 1";
  // The roll-level agent turns the correction the way of the roll (the low side's legs
  // lengthen), up to its limit.
  b.run_to(6.0);
  const std::int32_t correction = b.r.var("body.roll_level.target");
  EXPECT_LT(correction, 0);
  EXPECT_GE(correction, angle(-b.p.roll_level_max) - 1);
  // Recovered: the tripod again, and the correction goes back to zero.
  b.beat_value = 1;
  b.r.hold_sensor(hc::names::kBodyRoll, 0);
  b.run_to(8.0);
  EXPECT_FALSE(b.five_legged());
  EXPECT_EQ(b.stages(), 4);
  EXPECT_EQ(b.r.var("body.roll_level.target"), 0);
}

// A lame corner leg (R3) leaves no foot at the rear right: the body walks the slow wave,
// not the five-legged gait, and its corner-shift agent shifts every foot back (the body
// forward over them), ramped, in steps broadcast to the legs; a front corner (L1) shifts
// them forward, a middle leg out shifts nothing, and with every leg back the shift returns
// to zero.
TEST(PeerWatch, ALameCornerLegIsTheSlowWaveWithTheFeetShiftedTowardsItsEnd) {
  BodyWithPeers b;
  b.run_to(2.0);
  b.lame_leg = "R3";
  b.beat_value = 2;
  b.run_to(2.45);
  EXPECT_TRUE(b.five_legged());
  EXPECT_EQ(b.stages(), 12) << "a corner leg out: the slow wave";
  b.run_to(3.4);
  const auto shift = [&] { return b.r.var("body.corner_shift.shift"); };
  EXPECT_EQ(shift(), hc::to_value(-b.p.corner_shift_rear_m, hc::units::kPosition))
      << "the feet back for a rear leg";
  EXPECT_EQ(b.r.var("body.corner_shift.sent"), shift()) << "the last step broadcast";
  b.beat_value = 1;
  b.run_to(4.6);
  EXPECT_EQ(b.stages(), 4);
  EXPECT_EQ(shift(), 0);
  EXPECT_EQ(b.r.var("body.corner_shift.sent"), 0);
  b.lame_leg = "L1";
  b.beat_value = 2;
  b.run_to(5.8);
  EXPECT_EQ(b.stages(), 12);
  // A front corner: the feet forward (the body back over them), as far as for a rear one.
  EXPECT_EQ(shift(), hc::to_value(b.p.corner_shift_front_m, hc::units::kPosition))
      << "the feet forward for a front leg";
  EXPECT_GT(shift(), 0);
  EXPECT_EQ(b.r.var("body.corner_shift.sent"), shift());
  b.beat_value = 1;
  b.run_to(7.0);
  b.lame_leg = "L2";
  b.beat_value = 2;
  b.run_to(8.2);
  EXPECT_EQ(b.stages(), hc::kFiveLeggedStages) << "a middle leg: the five-legged gait";
  EXPECT_EQ(shift(), 0) << "and no shift";
}

// Walking on five legs the robot turns towards the leg out; the body has no yaw sense, and
// its turn agent trims the commanded turn away from a middle leg out (a lame one by
// lame_turn_trim while it is lame, a lost one by lost_turn_trim for lost_trim_s after the
// verdict), adds nothing for a corner leg, and relays
// the command as it came once every leg is back.
TEST(HeadingTrim, TheTurnIsTrimmedAwayFromAMiddleLegOutWhileItIsOut) {
  BodyWithPeers b;
  const hb::Value turn = hc::to_value(0.2, hc::units::kTurn);
  const auto trim = [](double t) { return hc::to_value(t, hc::units::kTurn); };
  ASSERT_GT(b.p.lame_turn_trim, 0.0);
  ASSERT_GT(b.p.lost_turn_trim, 0.0);
  b.r.hold_sensor(hc::names::kBodyTurn, turn);
  b.run_to(2.0);
  EXPECT_EQ(b.r.var("body.turn.last"), turn) << "no leg out: the command as it came";
  b.lame_leg = "L2";
  b.beat_value = 2;
  b.run_to(2.7);
  ASSERT_TRUE(b.five_legged());
  EXPECT_EQ(b.r.var("body.turn.last"), turn - trim(b.p.lame_turn_trim))
      << "a lame left leg: trimmed to the right";
  b.beat_value = 1;
  b.run_to(3.4);
  EXPECT_EQ(b.r.var("body.turn.last"), turn) << "back: untrimmed";
  b.lame_leg = "L1";
  b.beat_value = 2;
  b.run_to(4.1);
  ASSERT_TRUE(b.five_legged());
  EXPECT_EQ(b.r.var("body.turn.last"), turn) << "a corner leg: no trim";
  b.beat_value = 1;
  b.silent.insert("R2");
  b.run_to(8.0);
  ASSERT_TRUE(b.peer_lost());
  EXPECT_EQ(b.r.var("body.turn.last"), turn + trim(b.p.lost_turn_trim))
      << "a lost right leg: trimmed to the left";
  b.run_to(8.1 + b.p.lost_trim_s);  // the verdict came before 8 s
  ASSERT_TRUE(b.peer_lost());
  EXPECT_EQ(b.r.var("body.turn.last"), turn) << "lost_trim_s after the verdict: untrimmed";
}

// ---- the five-legged table travels with the body's activation ---------------------------

namespace {

constexpr std::size_t kL2 = 1;
constexpr std::size_t kR2 = 4;

// The clocks a coupling agent sent on its last tick, by leg (0: none): over the bus to the
// other legs, to its own oscillator's re-init on its host.
std::array<int, 6> coupled_clocks(const Rig& r, std::string_view leg) {
  std::array<int, 6> c{};
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string other(hc::kLegHosts[i]);
    if (other == leg) {
      const std::string reinit = other + ".oscillator.reinit";
      c[i] = r.received(reinit) ? hc::decode_reinit(r.value(reinit)).clock : 0;
      continue;
    }
    const auto v = r.sent(std::string(leg) + ".coupling_agent." + other + "clock");
    c[i] = v ? hc::decode_reinit(*v).clock : 0;
  }
  return c;
}

// Every leg's clock re-initialised, with the offsets of kFiveLegged[out] from `ref`'s.
void expect_five_legged_table(const std::array<int, 6>& clocks, std::size_t ref, std::size_t out) {
  const int m = hc::kFiveLeggedStages;
  const auto& table = hc::kFiveLegged[out];
  for (std::size_t i = 0; i < 6; ++i) {
    ASSERT_GT(clocks[i], 0) << "no re-init of " << hc::kLegHosts[i];
    EXPECT_EQ(((clocks[i] - clocks[ref]) % m + m) % m, ((table[i] - table[ref]) % m + m) % m)
        << hc::kLegHosts[i] << " with " << hc::kLegHosts[out] << " out";
  }
}

// The body walking the tripod whose activate-phasing agent has heard L3 in stage 1 (so
// that it does not restart the start), until `until_s`.
BodyWithPeers walking_body(double until_s) {
  BodyWithPeers b;
  b.run_to(0.6);
  b.r.bus("L3.oscillator.stage1", 1);
  b.run_to(until_s);
  return b;
}

// Steps the body until its activate-phasing agent activates `leg`'s coupling agent, which
// has just reported stage 1; the activation sent.
hb::Value activation_after_stage1(BodyWithPeers& b, std::string_view leg) {
  b.r.bus(std::string(leg) + ".oscillator.stage1", 1);
  b.r.step();
  const auto v = b.r.sent("body.activate_phasing.activate_" + std::string(leg));
  EXPECT_TRUE(v.has_value()) << leg << " in stage 1 was not activated";
  return v.value_or(0);
}

}  // namespace

// With a corner leg out the slow wave is led by the leg across from it, not by the most
// posterior leg in stage 1: L1 lame in a tripod walk, and R3 and R1 (one tripod) entering
// stage 1 together, R1 is activated; with L3 lame, R3 is, though L3 (the leg out, whose
// oscillator still runs) is the most posterior.
TEST(PeerWatch, ACornerLegOutHasTheSlowWaveLedByTheLegAcross) {
  for (const auto& [lame, across, other] :
       {std::tuple{"L1", "R1", "R3"}, std::tuple{"L3", "R3", "L3"}}) {
    BodyWithPeers b = walking_body(2.0);
    b.lame_leg = lame;
    b.beat_value = 2;
    b.run_to(2.45);
    ASSERT_EQ(b.stages(), 12) << lame;
    b.r.bus(std::string(other) + ".oscillator.stage1", 1);
    b.r.step();
    EXPECT_FALSE(b.r.sent("body.activate_phasing.activate_" + std::string(other)))
        << "led by the leg across, not by " << other;
    const hb::Value v = activation_after_stage1(b, across);
    EXPECT_EQ(hc::decode_gait_activation(v).m, 12) << lame;
  }
}

// The body decides M = 5 because L2 is lame, and the leg out goes with M in the activation:
// R3's host, which never heard L2's lame heartbeat (lost on its way there, say), still
// re-phases every leg with kFiveLegged[L2] in the tick the activation reaches it. (Taken
// from R3's own peer watch, as before, there was no leg out and no re-phasing at all.)
TEST(FiveLeggedGait, ALegThatHasNotHeardTheLameBitStillPicksTheBodysTable) {
  BodyWithPeers b = walking_body(2.0);
  ASSERT_EQ(b.stages(), 4);
  b.lame_leg = "L2";
  b.beat_value = 2;
  b.run_to(2.45);  // L2's lame heartbeat at the boundary at 2.4 s
  ASSERT_EQ(b.stages(), hc::kFiveLeggedStages);
  const hb::Value activation = activation_after_stage1(b, "R3");
  EXPECT_EQ(hc::decode_gait_activation(activation),
            (hc::GaitActivation{hc::kFiveLeggedStages, static_cast<int>(kL2)}));

  Rig leg = leg_rig("R3");
  leg.bus("body.speed.M", 4);
  leg.run_to(b.r.t());
  ASSERT_EQ(leg.var("R3.peer_watch.lame"), 0) << "the premise: R3 has not heard L2 is lame";
  leg.bus("body.activate_phasing.activate_R3", activation);
  leg.step();
  expect_five_legged_table(coupled_clocks(leg, "R3"), leg_index("R3"), kL2);
}

// L2 recovers as R2 turns lame (their heartbeats at the same boundary): M stays 5, so the
// oscillators get no new M, but the body sends a new activation with R2 out, and the legs
// re-phase to kFiveLegged[R2] — also on a host that still has L2 for the leg out. (A corner
// leg out is the slow wave: a new M.)
TEST(FiveLeggedGait, ANewLegOutWhileMStaysFiveRephasesTheLegs) {
  BodyWithPeers b = walking_body(2.0);
  b.lame_leg = "L2";
  b.beat_value = 2;
  b.run_to(2.45);
  ASSERT_EQ(hc::decode_gait_activation(activation_after_stage1(b, "R3")).out,
            static_cast<int>(kL2));
  b.run_to(3.3);
  b.lame_leg = "R2";  // from the boundary at 3.6 s: L2 beats 1, R2 beats 2
  int m_sent = 0;
  while (b.r.t() < 3.65 - 1e-9) {
    b.run_to(b.r.t() + b.p.tick_s);
    if (b.r.sent("body.speed.M")) ++m_sent;
  }
  ASSERT_EQ(b.r.var("body.peer_watch.lame"), 1 << kR2) << "the premise: R2 is the leg out now";
  EXPECT_EQ(b.stages(), hc::kFiveLeggedStages);
  EXPECT_EQ(m_sent, 0) << "the same M: nothing new for the oscillators";
  const hb::Value activation = activation_after_stage1(b, "L1");
  EXPECT_EQ(hc::decode_gait_activation(activation),
            (hc::GaitActivation{hc::kFiveLeggedStages, static_cast<int>(kR2)}));

  Rig leg = leg_rig("L1");
  leg.bus("body.speed.M", 4);
  leg.run_to(2.45);
  leg.bus("L2.failure_recognition.heartbeat", 2);  // L1's host heard L2 lame, not R2
  leg.run_to(b.r.t());
  ASSERT_EQ(leg.var("L1.peer_watch.lame"), 1 << kL2);
  leg.bus("body.activate_phasing.activate_L1", activation);
  leg.step();
  expect_five_legged_table(coupled_clocks(leg, "L1"), leg_index("L1"), kR2);
}

namespace {

// One leg walking the tripod alone (its peers' verdicts do not matter here), put into
// stage 1 of its recovery at t = 0.6 through another leg's coupling agent.
Rig walking_leg(std::string_view leg, const hc::ControllerParams& p, bool ankle_pressed = false) {
  Rig r(hc::build_for_host(p, leg), p);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(10.0));
  if (ankle_pressed) r.hold_sensor(hc::names::leg_sensor(leg, "ankle"), ankle(0.004));
  hold_foot_height(r, leg, 0.0);
  r.bus("body.speed.M", 4);
  r.step();
  r.bus(std::string(leg == "L3" ? "L2" : "L3") + ".coupling_agent." + std::string(leg) + "clock",
        4);
  r.run_to(after_boundary(0.6, p));
  return r;
}

// A perfect servo: the pots read what the actuators were sent (the tick before).
void follow(Rig& r, std::string_view leg) {
  const std::string l(leg);
  r.hold_sensor(hc::names::leg_sensor(leg, "lift_pos"), r.value(l + ".lift_cmd"));
  r.hold_sensor(hc::names::leg_sensor(leg, "swing_pos"), r.value(l + ".swing_cmd"));
  r.hold_sensor(hc::names::leg_sensor(leg, "ext_pos"), r.value(l + ".ext_cmd"));
}

// The contact sensors as the phase has them: unloaded in stage 1 (the foot in the air),
// loaded from the touch-down in stage 2 on; a dead ankle reads nothing.
void contact_by_phase(Rig& r, std::string_view leg, bool ankle_dead) {
  const bool support = r.value(std::string(leg) + ".clock") != 1;
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(support ? 10.0 : 0.0));
  r.hold_sensor(hc::names::leg_sensor(leg, "ankle"), ankle(support && !ankle_dead ? 0.004 : 0.0));
}

// Walks on (`walk_to`, `step_s` at a time) until `done()`, at most to `until_s`: when it was
// done, -1 if never.
template <class Walk, class Done>
double walk_until(const Rig& r, Walk&& walk_to, double until_s, double step_s, Done&& done) {
  for (double t = r.t(); t < until_s - 1e-9; t += step_s) {
    walk_to(t + step_s);
    if (done()) return r.t();
  }
  return -1.0;
}

}  // namespace

// A leg's own heartbeats reach its own peer watch whatever the bus does: they are no
// evidence that the bus carried its peers'. Alone on a bus that delivers nothing (a loss
// burst that blanks it), the leg takes no peer for lost; once the bus carries one peer's
// heartbeats, the peers silent on it are lost after lost_after_messages of them.
TEST(PeerWatch, ALegsOwnHeartbeatsAreNoEvidenceAgainstItsPeers) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L2", p);
  const auto walk_to = [&](double until_s, bool r1_beats) {
    while (r.t() < until_s - 1e-9) {
      const double next = r.t() + p.tick_s;
      const double k = std::round(next / p.stage_s);
      if (r1_beats && std::abs(next - k * p.stage_s - p.tick_s) < 1e-6)
        r.bus("R1.failure_recognition.heartbeat", 1);
      follow(r, "L2");
      contact_by_phase(r, "L2", false);
      r.step();
    }
  };
  walk_to(6.0, false);
  EXPECT_EQ(r.var("L2.peer_watch.lost"), 0) << "its own heartbeats counted against its peers";
  EXPECT_EQ(r.value("L2.peer_lost_active"), 0);
  walk_to(6.0 + p.lost_after_messages * p.stage_s + p.lost_grace_s + 0.05, true);
  EXPECT_EQ(r.var("L2.peer_watch.lost"), 0b110101) << "every peer but R1 (bit 3), not L2 itself";
  EXPECT_EQ(r.value("L2.peer_lost_active"), 1);
}

// A lost leg holds whatever pose it had. One whose last heartbeat said its foot was in the
// air recruits the lift-body agent (its foot clears the ground); one whose foot was down
// does not: its rigid leg would pin that corner while the others raised the rest.
TEST(PeerWatch, ALostLegRaisesTheBodyOnlyIfItsFootWasInTheAir) {
  const hc::ControllerParams p;
  constexpr hb::Value kThere = 1;              // a heartbeat: there, not lame
  constexpr hb::Value kThereFootDown = 1 | 4;  // ... and its foot down in the stage that begins
  for (const hb::Value last_beat : {kThere, kThereFootDown}) {
    SCOPED_TRACE(last_beat);
    Rig r = walking_leg("L2", p);
    const double silent_from = 3.0;
    while (r.t() < silent_from + p.lost_after_messages * p.stage_s + p.lost_grace_s + 0.5) {
      const double next = r.t() + p.tick_s;
      const double k = std::round(next / p.stage_s);
      if (std::abs(next - k * p.stage_s - p.tick_s) < 1e-6) {
        for (const char* peer : {"L1", "L3", "R1", "R3"})
          r.bus(std::string(peer) + ".failure_recognition.heartbeat", kThereFootDown);
        if (next < silent_from) r.bus("R2.failure_recognition.heartbeat", last_beat);
      }
      follow(r, "L2");
      contact_by_phase(r, "L2", false);
      r.step();
    }
    EXPECT_EQ(r.var("L2.peer_watch.lost"), 1 << 4) << "R2 (bit 4) lost, and only R2";
    if (last_beat == kThereFootDown) {
      EXPECT_EQ(r.var("L2.lift_body.raise"), 0) << "raised with R2's foot pinning its corner";
    } else {
      EXPECT_GT(r.var("L2.lift_body.raise"), 0) << "R2's foot in the air, left to drag";
    }
  }
}

TEST(FailureRecognition, ALegWhoseJointsFollowIsNeverLame) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L2", p);
  while (r.t() < 8.0) {
    follow(r, "L2");
    contact_by_phase(r, "L2", false);
    r.step();
  }
  EXPECT_EQ(r.value("L2.lame_active"), 0);
  EXPECT_EQ(r.value("L2.masked_active"), 0);
}

TEST(FailureRecognition, AJointThatDoesNotFollowMakesTheLegLameUntilItFollowsAgain) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L2", p);
  // The pots stay at the stance (a locked leg) while stage 1 lifts and swings the foot.
  double lame_at = -1.0;
  while (r.t() < 3.0 && lame_at < 0) {
    r.step();
    if (r.value("L2.lame_active") != 0) lame_at = r.t();
  }
  ASSERT_GT(lame_at, 0.6 + p.failure_persist_s - 0.05) << "lame before failure_persist_s";
  EXPECT_LT(lame_at, 0.6 + p.stage_s + p.failure_persist_s) << "within the recovery";
  EXPECT_EQ(r.var("L2.failure_recognition.lame"), 1);
  // Lame: the actuators hold the lame pose, lifted clear and drawn in; with the extension
  // still at its stance (its pot held there), the lift raised so that the foot clears the
  // ground all the same.
  const auto& m = p.model;
  const hannibal::model::LegJoints stance =
      hannibal::model::lifted_joints(m, 1, 0.0, m.clearance, 0.0);
  const hannibal::model::LegJoints pose = hc::lame_pose(p, 1, stance.extension);
  hannibal::model::LegJoints drawn_in =
      hannibal::model::lifted_joints(m, 1, 0.0, m.clearance, p.lame_lift_m);
  drawn_in.extension = m.extension.min;
  EXPECT_EQ(pose.extension, drawn_in.extension);
  EXPECT_GT(pose.lift, drawn_in.lift) << "a longer leg raised further";
  EXPECT_EQ(hc::lame_pose(p, 1, m.extension.min).lift, drawn_in.lift) << "drawn in: as before";
  // The foot lame_lift_m above its stance, with the extension where it is.
  const double hip_z = m.hip_position(1).z;
  EXPECT_NEAR(hip_z + stance.extension * std::sin(pose.lift),
              hannibal::model::stance_foot_position(m, 1, 0.0, m.clearance).z + p.lame_lift_m,
              1e-9);
  r.step();
  EXPECT_EQ(r.value("L2.lift_cmd"), angle(pose.lift));
  EXPECT_EQ(r.value("L2.ext_cmd"), hc::to_value(pose.extension, hc::units::kExtension));
  // Its heartbeats say lame from the next stage boundary.
  std::optional<hb::Value> beat;
  while (!beat && r.t() < lame_at + p.stage_s + 0.05) {
    r.step();
    beat = r.sent("L2.failure_recognition.heartbeat");
  }
  ASSERT_TRUE(beat.has_value());
  EXPECT_EQ(*beat, 2);
  // The joints follow again (the fault cleared): back after recover_s.
  const double cleared = r.t();
  while (r.t() < cleared + p.recover_s + 0.2 && r.value("L2.lame_active") != 0) {
    follow(r, "L2");
    r.step();
  }
  EXPECT_EQ(r.value("L2.lame_active"), 0);
  EXPECT_GE(r.t(), cleared + p.recover_s - 0.05);
}

// Noisy pots: each reading jumps further from the last than its joint can move in a tick,
// so the pots are masked (not the leg lame); masked, a pot is no evidence against its
// joint: stuck far from the commands, it no longer makes the leg lame.
TEST(FailureRecognition, NoisyPotsAreMaskedAndNoLongerCount) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L2", p);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  const std::string l = "L2";
  double masked_at = -1.0;
  while (r.t() < 4.0) {
    r.hold_sensor(hc::names::leg_sensor(l, "lift_pos"),
                  angle(r.value(l + ".lift_cmd") * hc::units::kAngle + 0.05 * noise(rng)));
    r.hold_sensor(hc::names::leg_sensor(l, "swing_pos"),
                  angle(r.value(l + ".swing_cmd") * hc::units::kAngle + 0.05 * noise(rng)));
    r.hold_sensor(hc::names::leg_sensor(l, "ext_pos"),
                  hc::to_value(r.value(l + ".ext_cmd") * hc::units::kExtension + 0.02 * noise(rng),
                               hc::units::kExtension));
    contact_by_phase(r, l, false);
    r.step();
    if (masked_at < 0 && r.value(l + ".masked_active") != 0) masked_at = r.t();
  }
  ASSERT_GT(masked_at, 0.0) << "noisy pots never masked";
  EXPECT_GE(masked_at, 0.6 + 0.5 * p.pot_persist_s) << "masked before enough jumps";
  EXPECT_LE(masked_at, 0.6 + 3.0 * p.pot_persist_s);
  EXPECT_EQ(r.var("L2.failure_recognition.pot_mask"), 0b111);
  EXPECT_EQ(r.value("L2.lame_active"), 0) << "masked, not lame";
  // Now far from their commands for longer than failure_persist_s: still not lame.
  r.hold_sensor(hc::names::leg_sensor(l, "lift_pos"), angle(0.5));
  r.hold_sensor(hc::names::leg_sensor(l, "swing_pos"), angle(0.7));
  r.hold_sensor(hc::names::leg_sensor(l, "ext_pos"), hc::to_value(0.22, hc::units::kExtension));
  const double stuck = r.t();
  while (r.t() < stuck + 4.0 * p.failure_persist_s) {
    contact_by_phase(r, l, false);
    r.step();
  }
  EXPECT_EQ(r.value("L2.lame_active"), 0) << "a masked pot counted in the actuator check";
}

// (Contact itself does not change: a dead ankle never says pressed, masked or not.)
TEST(FailureRecognition, ADeadAnkleIsOutvotedAndMasked) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L1", p);
  double masked_at = -1.0;
  while (r.t() < 8.0) {
    follow(r, "L1");
    contact_by_phase(r, "L1", true);
    r.step();
    if (masked_at < 0 && r.value("L1.masked_active") != 0) masked_at = r.t();
  }
  ASSERT_GT(masked_at, 0.0) << "the dead ankle was never masked";
  EXPECT_GE(masked_at, 0.6 + p.sensor_persist_s) << "masked before sensor_persist_s";
  EXPECT_EQ(r.var("L1.failure_recognition.mask"), 1) << "the ankle (bit 0), not the load";
  EXPECT_EQ(r.value("L1.lame_active"), 0);
}

// A biased ankle (pressed all the time) on a foot that is unloaded for one support stage
// in two (a hill's trough: the other feet carry the body): the phase would outvote the F1
// load sensor there, but the ankle has been outvoted for saying loaded in the air, so
// the load's unloaded readings do not count against it, and it is the ankle that is
// masked (before, the load was, and the step agent, believing the ankle alone, latched
// each foothold higher in the air).
TEST(FailureRecognition, ABiasedAnkleIsMaskedNotTheLoadItDisagreesWithInSupport) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L1", p);
  int load_masked = 0;
  while (r.t() < 16.0) {
    follow(r, "L1");
    const int c = r.value("L1.clock");
    r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(c == 2 || c == 4 ? 10.0 : 0.0));
    r.hold_sensor(hc::names::leg_sensor("L1", "ankle"), ankle(0.004));
    r.step();
    if (r.var("L1.failure_recognition.mask") == 2) ++load_masked;
  }
  EXPECT_EQ(load_masked, 0) << "the load masked for " << load_masked << " ticks";
  EXPECT_EQ(r.var("L1.failure_recognition.mask"), 1) << "the biased ankle (bit 0)";
  EXPECT_EQ(r.value("L1.lame_active"), 0);
}

// Two faults on one leg's contact sensors: the F1 load sensor dead (masked), then the ankle
// biased, saying loaded with the foot lifted. The ankle is masked too, once the phase has
// outvoted it for saying loaded in the air; until then the step agent does not believe a
// touch it never saw begin until the foot is down at the expected ground (before, a masked
// load had any reported contact believed, and the foot latched 1.8 cm up in the air: L2 at
// 10 s on flat ground rolled 15 deg and turned 21 deg). With both masked the foot is placed
// by position, and the ankle, healthy again, is believed again.
TEST(FailureRecognition, AnAnkleBiasedOnALegWhoseLoadIsMaskedIsMaskedToo) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L1", p, true);
  // A healthy ankle: pressed in support and once stage 2 has brought the foot down.
  const auto loaded = [&] {
    const hb::Value c = r.value("L1.clock");
    return c >= 3 || (c == 2 && r.value("L1.servo.height") <= pos(0.001));
  };
  bool ankle_biased = false;
  int holds = 0;
  const auto walk_to = [&](double until_s) {
    while (r.t() < until_s - 1e-9) {
      follow(r, "L1");
      r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(0.0));  // dead
      r.hold_sensor(hc::names::leg_sensor("L1", "ankle"),
                    ankle(ankle_biased || loaded() ? 0.004 : 0.0));
      const bool frozen_before = r.var("L1.step.is_frozen") != 0;
      r.step();
      if (::testing::Test::HasFailure()) return;
      if (!frozen_before && r.var("L1.step.is_frozen") != 0) {
        // Where the foot was latched: at the nominal ground (height 0), not above it.
        EXPECT_LE(r.value("L1.servo.height"), pos(0.0045)) << "latched in the air, t=" << r.t();
      }
      if (r.sent("L1.step.hold")) ++holds;
    }
  };
  walk_to(8.0);
  ASSERT_EQ(r.var("L1.failure_recognition.mask"), 2) << "the dead load (bit 1)";
  ankle_biased = true;
  const double both_at =
      walk_until(r, walk_to, 24.0, 0.1, [&] { return r.var("L1.failure_recognition.mask") == 3; });
  ASSERT_GT(both_at, 0.0) << "the biased ankle was never masked beside the dead load";
  EXPECT_GE(both_at, 8.0 + p.sensor_persist_s) << "masked before sensor_persist_s";
  EXPECT_EQ(r.value("L1.masked_active"), 1);
  EXPECT_EQ(r.value("L1.lame_active"), 0);
  // Both masked: the foot comes down to the ground by position, and the clock never waits.
  holds = 0;
  walk_to(both_at + 5.0);
  EXPECT_EQ(r.var("L1.failure_recognition.mask"), 3);
  EXPECT_EQ(holds, 0) << "the clock held for a foot placed by position";
  // The ankle's bias cleared: believed again; the dead load stays masked.
  ankle_biased = false;
  const double ankle_back_at = walk_until(
      r, walk_to, both_at + 45.0, 0.1, [&] { return r.var("L1.failure_recognition.mask") == 2; });
  EXPECT_GT(ankle_back_at, 0.0) << "the healthy ankle was never believed again";
  EXPECT_EQ(r.value("L1.masked_active"), 1) << "the load is still masked";
}

// The other order: the ankle biased (masked), then the F1 load sensor dead. The foot never
// seems down, the step agent holds its stage 2 for support, and there the phase alone
// outvotes the load for saying unloaded (before, the masked ankle's record of saying loaded
// in the air protected it, and the clock waited for ever); both masked, the foot is placed
// by position and the clock goes on.
TEST(FailureRecognition, ALoadSensorDeadOnALegWhoseAnkleIsMaskedIsMaskedToo) {
  const hc::ControllerParams p;
  Rig r = walking_leg("L1", p, true);
  bool load_dead = false;
  const auto walk_to = [&](double until_s) {
    while (r.t() < until_s - 1e-9) {
      follow(r, "L1");
      const hb::Value c = r.value("L1.clock");
      const bool down = c >= 3 || (c == 2 && r.value("L1.servo.height") <= pos(0.001));
      r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(down && !load_dead ? 10.0 : 0.0));
      r.hold_sensor(hc::names::leg_sensor("L1", "ankle"), ankle(0.004));  // biased
      r.step();
    }
  };
  walk_to(16.0);
  ASSERT_EQ(r.var("L1.failure_recognition.mask"), 1) << "the biased ankle (bit 0)";
  load_dead = true;
  const double both_at =
      walk_until(r, walk_to, 30.0, 0.1, [&] { return r.var("L1.failure_recognition.mask") == 3; });
  ASSERT_GT(both_at, 0.0) << "the dead load was never masked beside the biased ankle";
  EXPECT_GE(both_at, 16.0 + p.sensor_persist_s);
  // The clock goes on: the leg's stage changes again within a period.
  const hb::Value stage_then = r.value("L1.clock");
  const bool moved_on = walk_until(r, walk_to, both_at + 2 * 2.4, 0.05,
                                   [&] { return r.value("L1.clock") != stage_then; }) > 0;
  EXPECT_TRUE(moved_on) << "the clock still waits for L1";
  EXPECT_EQ(r.value("L1.lame_active"), 0);
}
