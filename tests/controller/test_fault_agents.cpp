// Fault tolerance (controller/src/fault_agents.cpp), driven through built networks with it
// on: the peer watch and the five-legged gait on the body's host, and one leg's failure
// recognition (joints that do not follow, a contact sensor outvoted).
#include <cmath>
#include <set>
#include <string>
#include <string_view>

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

namespace {

// One leg walking the tripod alone (its peers' verdicts do not matter here), put into
// stage 1 of its recovery at t = 0.6 through another leg's coupling agent.
Rig walking_leg(std::string_view leg, const hc::ControllerParams& p) {
  Rig r(hc::build_for_host(p, leg), p);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(10.0));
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
  // Lame: the actuators hold the lame pose, lifted clear and drawn in.
  const auto& m = p.model;
  hannibal::model::LegJoints pose =
      hannibal::model::lifted_joints(m, 1, 0.0, m.clearance, p.lame_lift_m);
  pose.extension = m.extension.min;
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
