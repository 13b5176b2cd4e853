// The rough-terrain agents of figures 12–14 (controller/src/rough_terrain_agents.cpp),
// each driven through one leg's built network: the swing-collision and step-in-hole
// virtual sensors, step-high, lift-body and find-foothold.
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "rig.hpp"

namespace {

using namespace ctl_test;

constexpr std::string_view kM = "body.speed.M";

// Sets `leg`'s clock through another leg's coupling agent (a re-init message).
void reinit(Rig& r, std::string_view leg, int clock) {
  r.bus(std::string(leg == "L3" ? "L2" : "L3") + ".coupling_agent." + std::string(leg) + "clock",
        static_cast<hb::Value>(clock));
}

// A leg walking the tripod, put into stage 1 of its recovery at t = 0.6.
Rig recovering_leg(std::string_view leg, const hc::ControllerParams& p) {
  Rig r = leg_rig(leg, p);
  r.bus(kM, 4);
  r.step();
  reinit(r, leg, 4);
  r.run_to(after_boundary(0.6) + 0.1);
  EXPECT_EQ(r.value(std::string(leg) + ".clock"), 1);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(0.0));  // the foot is up
  return r;
}

hb::Value force(double n) {
  return hc::to_value(n, hc::units::kLoad);
}

// `leg` walking the tripod, in its support stroke from t = 0.3.
Rig supporting_leg(std::string_view leg, const hc::ControllerParams& p) {
  Rig r = leg_rig(leg, p);
  r.bus(kM, 4);
  r.step();
  reinit(r, leg, 3);
  r.run_to(0.3);
  return r;
}

}  // namespace

TEST(SwingCollision, AFootPushedBackWhileSwingingCollidesOnlyInRecovery) {
  hc::ControllerParams p = rig_params();
  Rig r = recovering_leg("L1", p);
  EXPECT_EQ(r.value("L1.step_high.collision"), 0);
  // One tick of a jolt is not a collision; two are.
  r.hold_sensor(hc::names::leg_sensor("L1", "hforce"), force(-3.0 * p.collision_force_n));
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 0) << "one tick";
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 1) << "two ticks against the swing";
  // A foot loaded from below as much as from the side is on the ground, not colliding.
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(3.0 * p.collision_force_n));
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 0) << "loaded from below";
  // A push forward (with the swing) is not an obstacle either.
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(0.0));
  r.hold_sensor(hc::names::leg_sensor("L1", "hforce"), force(3.0 * p.collision_force_n));
  r.step();
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 0) << "pushed with the swing";
}

// A foot raised against an obstacle's face is pulled down by the face's friction as it
// slides up it (negative load, as big as the push): that is the face, not the ground, which
// only pushes up. Judged by the load's size, it was no collision, and step-high ended with
// the foot still at the face (fig17_box_large climbed the 12 cm box).
TEST(SwingCollision, AFootPulledDownByTheFacesFrictionStillCollides) {
  hc::ControllerParams p = rig_params();
  Rig r = recovering_leg("L1", p);
  r.hold_sensor(hc::names::leg_sensor("L1", "hforce"), force(-3.0 * p.collision_force_n));
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(-3.0 * p.collision_force_n));
  r.step();
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 1) << "pulled down while pushed back";
  // Loaded from below as much: the ground.
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(3.0 * p.collision_force_n));
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 0) << "loaded from below";
}

TEST(StepHigh, RaisesTheFootBacksItOffAndRecruitsLiftBodyAboveASmallObstacle) {
  hc::ControllerParams p = rig_params();
  Rig r = recovering_leg("L2", p);
  const hb::Value x_before = r.value("L2.servo.x");
  r.hold_sensor(hc::names::leg_sensor("L2", "hforce"), force(-3.0 * p.collision_force_n));
  r.run_to(r.t() + 0.05);
  EXPECT_EQ(r.value("L2.servo.height"), pos(p.high_step_height_m)) << "extend-elbow";
  EXPECT_LT(r.value("L2.servo.x"), x_before) << "backed off the obstacle's face";
  // Low on the obstacle's face: a small obstacle, no help needed.
  bool recruited = false;
  for (int i = 0; i < 20; ++i) {
    r.step();
    recruited = recruited || r.sent("L2.step_high.recruit").has_value();
  }
  EXPECT_FALSE(recruited) << "colliding below h/3";
  // Still colliding with the foot above h/3: a medium obstacle; the body must rise.
  hold_foot_height(r, "L2", p.small_obstacle_m + 0.01);
  for (int i = 0; i < 20 && !recruited; ++i) {
    r.step();
    if (r.sent("L2.step_high.recruit")) {
      recruited = true;
      EXPECT_EQ(r.sent_to("L2.step_high.recruit"), hb::kBroadcast);
    }
  }
  EXPECT_TRUE(recruited) << "colliding above h/3";
  // Up, clear and at its target: step-high lets the step agent step down.
  r.hold_sensor(hc::names::leg_sensor("L2", "hforce"), 0);
  hold_foot_height(r, "L2", p.high_step_height_m);
  r.hold_sensor(hc::names::leg_sensor("L2", "swing_pos"),
                angle(hannibal::model::swing_for_offset(p.model, p.stride_m / 2)));
  r.run_to(0.6 + p.swing_stages * p.stage_s + 0.05);
  ASSERT_EQ(r.value("L2.clock"), 2);
  EXPECT_LT(r.value("L2.servo.height"), pos(p.high_step_height_m)) << "stepping down";
}

// A target beyond the swing joint's range (find-foothold's farthest search target) is reached
// at the joint's limit: a foot that stepped high there must still step down, not hang up
// waiting (and hold the robot for good).
TEST(StepHigh, ATargetBeyondTheSwingsRangeIsReachedAtTheJointsLimit) {
  hc::ControllerParams p = rig_params();
  const double limit = hannibal::model::offset_for_swing(p.model, p.model.swing.max);
  p.stride_m = 2.0 * (limit + 0.03);  // the AEP 3 cm beyond the swing's reach
  Rig r = recovering_leg("L2", p);
  r.hold_sensor(hc::names::leg_sensor("L2", "hforce"), force(-3.0 * p.collision_force_n));
  r.run_to(r.t() + 0.05);
  ASSERT_EQ(r.value("L2.servo.height"), pos(p.high_step_height_m)) << "extend-elbow";
  // Up and clear, the swing stopped at its limit short of the target.
  r.hold_sensor(hc::names::leg_sensor("L2", "hforce"), 0);
  hold_foot_height(r, "L2", p.high_step_height_m);
  r.hold_sensor(hc::names::leg_sensor("L2", "swing_pos"), angle(p.model.swing.max));
  r.run_to(0.6 + p.swing_stages * p.stage_s + 0.05);
  ASSERT_EQ(r.value("L2.clock"), 2);
  EXPECT_LT(r.value("L2.servo.height"), pos(p.high_step_height_m)) << "stepping down";
}

TEST(LiftBody, ARecruitRaisesTheStanceAndTheBodyComesDownAfterTheHold) {
  hc::ControllerParams p = rig_params();
  Rig r = supporting_leg("R2", p);
  const hb::Value stance = r.value("R2.servo.height");
  r.bus("L1.step_high.recruit", 1);
  r.run_to(r.t() + p.lift_body_m / p.lift_body_rate_m_s + 0.05);
  EXPECT_EQ(r.value("R2.support.raise"), pos(p.lift_body_m)) << "up at its rate";
  EXPECT_EQ(r.value("R2.servo.height"), stance - pos(p.lift_body_m))
      << "the supporting foot pushes down, the body rises";
  r.run_to(0.3 + p.lift_body_hold_s + p.lift_body_m / p.lift_body_rate_m_s + 0.1);
  EXPECT_EQ(r.value("R2.support.raise"), 0) << "down again without requests";
}

// Backing up (figure 15) from the obstacle the body was raised for, it stays up: its front
// can be over the obstacle's top. It comes down once the robot walks forward again.
TEST(LiftBody, TheBodyStaysUpWhileTheRobotBacksUp) {
  hc::ControllerParams p = rig_params();
  Rig r = supporting_leg("R2", p);
  r.bus("L1.step_high.recruit", 1);
  r.run_to(r.t() + p.lift_body_m / p.lift_body_rate_m_s + 0.05);
  ASSERT_EQ(r.value("R2.support.raise"), pos(p.lift_body_m));
  r.bus("body.direction.out", -1);
  r.run_to(r.t() + 2.0 * p.lift_body_hold_s);
  EXPECT_EQ(r.value("R2.support.raise"), pos(p.lift_body_m)) << "up while backing up";
  r.bus("body.direction.out", 1);
  r.run_to(r.t() + p.lift_body_m / p.lift_body_rate_m_s + 0.1);
  EXPECT_EQ(r.value("R2.support.raise"), 0) << "down when walking forward";
}

// A backup with the body down does not raise it (the cliff of figure 17).
TEST(LiftBody, ABackupAloneDoesNotRaiseTheBody) {
  hc::ControllerParams p = rig_params();
  Rig r = supporting_leg("R2", p);
  r.bus("body.direction.out", -1);
  r.run_to(1.0);
  EXPECT_EQ(r.value("R2.support.raise"), 0);
}

TEST(FindFoothold, AFootInAHoleRepeatsItsRecoveryWhileTheOthersWait) {
  hc::ControllerParams p = rig_params();
  Rig r = leg_rig("L3", p);
  r.bus(kM, 4);
  r.step();
  reinit(r, "L3", 1);
  r.hold_sensor(hc::names::leg_sensor("L3", "load"), load(0.0));
  r.run_to(after_boundary(0.6));
  ASSERT_EQ(r.value("L3.clock"), 2);
  // Deep below the expected ground and unloaded: step-in-hole.
  hold_foot_height(r, "L3", -p.hole_depth_m - 0.005);
  r.run_to(0.6 + 0.5 * p.stage_s);
  EXPECT_EQ(r.value("L3.find_foothold.hole"), 1);
  EXPECT_EQ(r.value("L3.swing.offset"), 0) << "the new target with the new recovery";
  // The other legs are held over the boundary; this leg's recovery starts again.
  bool held_others = false;
  while (r.t() < 1.2 - 1e-9) {
    r.step();
    held_others = held_others || r.sent("L3.find_foothold.hold").has_value();
  }
  EXPECT_TRUE(held_others);
  r.run_to(after_boundary(1.2) + p.tick_s);
  EXPECT_EQ(r.value("L3.clock"), 1) << "the recovery again, to the new target";
  EXPECT_EQ(r.value("L3.swing.offset"), pos(-p.foothold_search_step_m)) << "behind first";
  // The foot finds ground behind the hole at the end of the new step: the search goes on,
  // forward, to measure the hole.
  hold_foot_height(r, "L3", 0.0);
  r.run_to(1.8 + 0.5 * p.stage_s);
  ASSERT_EQ(r.value("L3.clock"), 2);
  r.hold_sensor(hc::names::leg_sensor("L3", "load"), load(5.0));
  auto holds_until = [&r](double until) {
    bool holds = false;
    while (r.t() < until - 1e-9) {
      r.step();
      holds = holds || r.sent("L3.find_foothold.hold").has_value();
    }
    return holds;
  };
  EXPECT_TRUE(holds_until(2.4)) << "ground behind: on searching";
  r.run_to(after_boundary(2.4) + p.tick_s);
  EXPECT_EQ(r.value("L3.clock"), 1);
  EXPECT_EQ(r.value("L3.swing.offset"), pos(p.foothold_search_step_m)) << "then ahead";
  // Ground ahead too, two search steps from the ground behind (a narrow hole): the foot
  // stands on it, the search ends and the others go on.
  r.hold_sensor(hc::names::leg_sensor("L3", "load"), load(0.0));
  r.run_to(3.0 + 0.5 * p.stage_s);
  ASSERT_EQ(r.value("L3.clock"), 2);
  r.hold_sensor(hc::names::leg_sensor("L3", "load"), load(5.0));
  r.run_to(3.6 - 0.05);
  EXPECT_FALSE(holds_until(3.6)) << "found: the others go on";
  r.run_to(after_boundary(3.6) + p.tick_s);
  EXPECT_EQ(r.value("L3.clock"), 3);
  EXPECT_EQ(r.var("L3.find_foothold.active"), 0);
  EXPECT_EQ(r.var("L3.cliff.cliff"), 0) << "crossed, no cliff";
}

// Figure 15: a leg's avoid-obstacle message makes the body walk backwards, turning away from
// the obstacle's side, for backup_strokes support strokes (the tripod's, 2 stages each, before
// any gait is heard); then the commanded direction and turn
// come back.
TEST(Backup, AnAvoidMessageBacksTheRobotAwayAndThenResumes) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, hc::kBodyHost), p);
  r.sensor_once(hc::names::kBodyDirection, 1);
  r.sensor_once(hc::names::kBodyTurn, 0);
  r.step();
  EXPECT_EQ(r.sent("body.direction.out"), hb::Value{1});
  r.run_to(1.0);
  r.bus("L1.step_high.avoid", 1);  // an obstacle on the left
  r.step();
  r.step();
  EXPECT_EQ(r.value("body.backup_active"), 1);
  EXPECT_EQ(r.value("body.direction.command"), -1) << "backwards";
  EXPECT_EQ(r.value("body.turn.command"), hc::to_value(p.backup_turn, hc::units::kTurn))
      << "nose to the right, away from the left";
  // Later avoid messages while backing up change nothing.
  r.bus("R1.step_high.avoid", -1);
  r.run_to(1.0 + 0.5 * p.backup_strokes * 2 * p.stage_s);
  EXPECT_EQ(r.value("body.turn.command"), hc::to_value(p.backup_turn, hc::units::kTurn));
  r.run_to(1.0 + p.backup_strokes * 2 * p.stage_s + 0.1);
  EXPECT_EQ(r.value("body.backup_active"), 0);
  EXPECT_EQ(r.value("body.direction.command"), 1) << "the commanded direction again";
  EXPECT_EQ(r.value("body.turn.command"), 0);
  // An obstacle on the right turns the other way.
  r.bus("R2.step_high.avoid", -1);
  r.step();
  r.step();
  EXPECT_EQ(r.value("body.turn.command"), -hc::to_value(p.backup_turn, hc::units::kTurn));
}

// Every gait backs up as far: the ripple's support stroke lasts M-2 = 4 stages, so its
// backup lasts twice the tripod's stages.
TEST(Backup, TheRippleBacksUpForAsManyStrokesAsTheTripod) {
  hc::ControllerParams p = rig_params();
  Rig r(hc::build_for_host(p, hc::kBodyHost), p);
  r.sensor_once(hc::names::kBodyDirection, 1);
  r.sensor_once(hc::names::kBodyTurn, 0);
  r.sensor_once(hc::names::kBodyGait, 6);
  r.run_to(1.0);
  ASSERT_EQ(r.value(hc::names::kBodyStages), 6);
  r.bus("L1.step_high.avoid", 1);
  r.step();
  r.step();
  ASSERT_EQ(r.value("body.direction.command"), -1);
  const double stroke_s = (6 - 2) * p.stage_s;
  r.run_to(1.0 + p.backup_strokes * stroke_s - 0.1);
  EXPECT_EQ(r.value("body.direction.command"), -1) << "still backing up";
  r.run_to(1.0 + p.backup_strokes * stroke_s + 0.1);
  EXPECT_EQ(r.value("body.direction.command"), 1) << "done";
}

namespace {

// A recovering L1 colliding with a wall: high on its face (recruiting lift-body, its own
// included, so the body is raised) and still colliding with the foot as high as it goes.
Rig blocked_at_the_top(const hc::ControllerParams& p) {
  Rig r = recovering_leg("L1", p);
  r.hold_sensor(hc::names::leg_sensor("L1", "hforce"), force(-3.0 * p.collision_force_n));
  hold_foot_height(r, "L1", p.small_obstacle_m + 0.01);
  r.run_to(r.t() + p.lift_body_m / p.lift_body_rate_m_s + 0.05);
  EXPECT_EQ(r.value("L1.step_high.raise"), pos(p.lift_body_m)) << "the body is up";
  hold_foot_height(r, "L1", p.high_step_height_m);  // and the foot as high as it goes
  return r;
}

// Runs until `until`, returning the avoid-obstacle messages L1 sent (and when).
std::vector<std::pair<double, hb::Value>> avoids_until(Rig& r, double until) {
  std::vector<std::pair<double, hb::Value>> sent;
  while (r.t() < until - 1e-9) {
    r.step();
    if (const auto v = r.sent("L1.step_high.avoid")) sent.emplace_back(r.t(), *v);
  }
  return sent;
}

// A leg of the tripod that lifted off at its PEP at t = 0.6 and swung to its AEP: at
// t = 1.2 + `into_stage2` in stage 2, its foot in the air.
Rig stepping_leg(std::string_view leg, const hc::ControllerParams& p, double into_stage2) {
  Rig r = leg_rig(leg, p);
  const std::string swing = hc::names::leg_sensor(leg, "swing_pos");
  r.hold_sensor(swing, angle(hannibal::model::swing_for_offset(p.model, -p.stride_m / 2)));
  r.bus(kM, 4);
  r.step();
  reinit(r, leg, 4);
  r.run_to(after_boundary(0.6) + p.tick_s);
  EXPECT_EQ(r.value(std::string(leg) + ".clock"), 1);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(0.0));
  hold_foot_height(r, leg, p.model.step_height);
  r.hold_sensor(swing, angle(hannibal::model::swing_for_offset(p.model, p.stride_m / 2)));
  r.run_to(1.2 + into_stage2);
  EXPECT_EQ(r.value(std::string(leg) + ".clock"), 2);
  return r;
}

// The search's next step, from the end of the stage in which the foot was down
// (`boundary`): the foot up in stage 1, then in the air into stage 2; `boundary` moves on to
// the end of that stage 2. False if the leg's clock is not where the search puts it.
bool to_the_next_search_step(Rig& r, std::string_view leg, double& boundary) {
  const hc::ControllerParams& p = r.params();
  const std::string l(leg);
  r.run_to(after_boundary(boundary) + p.tick_s);
  EXPECT_EQ(r.value(l + ".clock"), 1);
  if (r.value(l + ".clock") != 1) return false;
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(0.0));
  hold_foot_height(r, leg, p.model.step_height);
  boundary += p.stage_s;
  r.run_to(after_boundary(boundary) + p.tick_s);
  EXPECT_EQ(r.value(l + ".clock"), 2);
  boundary += p.stage_s;
  return r.value(l + ".clock") == 2;
}

// Whether `wire` is sent on any tick until `until_s`.
bool sent_until(Rig& r, std::string_view wire, double until_s) {
  bool sent = false;
  while (r.t() < until_s - 1e-9) {
    r.step();
    sent = sent || r.sent(wire).has_value();
  }
  return sent;
}

}  // namespace

// A foot that the pots put on the ground its step expected, while the load sensor reads
// nothing at all, is dragged on that ground, not pressed against a face. A dead load sensor
// reads nothing at every touch-down, where the stroke's drag pushes the foot back: before,
// each touch-down was a collision, and step-high lifted the foot again (R3's dead load
// sensor at 7 s on flat ground held the robot for 9 s).
TEST(SwingCollision, APushWithTheFootOnTheGroundItsStepExpectedIsTheGround) {
  hc::ControllerParams p = rig_params();
  Rig r = stepping_leg("L1", p, 0.5 * p.stage_s);
  r.hold_sensor(hc::names::leg_sensor("L1", "hforce"), force(-3.0 * p.collision_force_n));
  r.step();
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 1) << "the foot up: a face";
  hold_foot_height(r, "L1", 0.0);
  r.step();
  r.step();
  r.step();
  EXPECT_EQ(r.value("L1.step_high.collision"), 0) << "on the ground it expected, no load";
}

// Figure 15: a leg blocked with its foot at the top and the body raised gives the step up
// (step-high lets go) and sends avoid-obstacle to the body, its side in the value, once a
// stage until the robot walks the other way.
TEST(StepHigh, BlockedAtTheTopGivesUpAndAsksTheBodyToBackUp) {
  hc::ControllerParams p = rig_params();
  Rig r = blocked_at_the_top(p);
  const double t0 = r.t();
  const auto early = avoids_until(r, t0 + 0.5 * p.avoid_after_s);
  EXPECT_TRUE(early.empty()) << "not before avoid_after_s at the top";
  EXPECT_EQ(r.value("L1.step_high_active"), 1);
  const auto sent = avoids_until(r, t0 + p.avoid_after_s + 2.0 * p.stage_s + 0.05);
  ASSERT_FALSE(sent.empty()) << "blocked at the top: too large";
  EXPECT_LE(sent.front().first, t0 + p.avoid_after_s + 0.05);
  // The left side, sized as an obstacle (not a cliff: the backup agent turns less sharply).
  for (const auto& [t, side] : sent) EXPECT_EQ(side, 2) << "the left side, at t=" << t;
  EXPECT_GE(sent.size(), 2U) << "repeated while the robot still walks forward";
  EXPECT_LE(sent.size(), 4U) << "once a stage, not every tick";
  EXPECT_EQ(r.value("L1.step_high_active"), 0) << "gave this step up";
  // The body backs up: the direction broadcast turns negative, and the alerts stop.
  r.bus("body.direction.out", -1);
  r.step();
  EXPECT_TRUE(avoids_until(r, r.t() + 2.0 * p.stage_s).empty()) << "heard: walking back";
}

// A foot that step-high cannot raise (the body's corner rests on it: a lame L2 lifted
// clear, L3 at a block's face) is as high as it goes too: no higher for step_high_stall_s,
// the leg gives the step up and asks for a backup, pressed against the face or not
// (before, step-high waited for the top and held every clock for the rest of the run).
TEST(StepHigh, AFootItCannotRaiseIsGivenUpAsAtTheTop) {
  hc::ControllerParams p = rig_params();
  p.step_high_stall_s = 0.4;  // within the recovery
  Rig r = recovering_leg("L1", p);
  const std::string hforce = hc::names::leg_sensor("L1", "hforce");
  r.hold_sensor(hforce, force(-3.0 * p.collision_force_n));
  hold_foot_height(r, "L1", 0.5 * p.high_step_height_m);  // and there it stays
  r.run_to(r.t() + 0.05);
  ASSERT_EQ(r.value("L1.step_high_active"), 1);
  const double t0 = r.t();
  r.hold_sensor(hforce, 0);  // no longer pressed against the face
  EXPECT_TRUE(avoids_until(r, t0 + p.step_high_stall_s - 0.1).empty()) << "not before the stall";
  EXPECT_EQ(r.value("L1.step_high_active"), 1);
  const auto sent = avoids_until(r, t0 + p.step_high_stall_s + p.avoid_after_s + 0.1);
  ASSERT_FALSE(sent.empty()) << "a foot that does not rise: too large";
  EXPECT_EQ(sent.front().second, 2) << "the left side, as an obstacle";
  EXPECT_EQ(r.value("L1.step_high_active"), 0) << "gave this step up";
}

// Figure 16, stability first: while another leg's find-foothold holds the robot, this
// leg's avoid-obstacle is inhibited; once the foothold is found, it goes out.
TEST(StepHigh, AvoidWaitsWhileAnotherLegSearchesForAFoothold) {
  hc::ControllerParams p = rig_params();
  Rig r = blocked_at_the_top(p);
  const double searching_until = r.t() + p.avoid_after_s + 2.0 * p.stage_s;
  bool sent_while_searching = false;
  while (r.t() < searching_until - 1e-9) {
    r.bus("L3.find_foothold.hold", 1);  // L3 is searching (sent every tick, as it does)
    r.step();
    sent_while_searching = sent_while_searching || r.sent("L1.step_high.avoid").has_value();
  }
  EXPECT_FALSE(sent_while_searching) << "find-foothold inhibits avoid-obstacle";
  const auto after = avoids_until(r, r.t() + 1.5 * p.stage_s);
  EXPECT_FALSE(after.empty()) << "the foothold found, the alert goes out";
}

// A foothold a drop of h/4 or more below the ground the step expected (a foot wedged in a
// crevice, the ground below a cliff) is none: find-foothold searches on, as from a hole,
// and re-inits the leg although its foot stands (it holds its own oscillator too).
TEST(FindFoothold, AFootholdADropBelowIsNoneTheSearchGoesOn) {
  hc::ControllerParams p = rig_params();
  Rig r = stepping_leg("R1", p, 0.5 * p.stage_s);
  hold_foot_height(r, "R1", -p.hole_depth_m - 0.01);
  r.hold_sensor(hc::names::leg_sensor("R1", "load"), load(5.0));
  r.run_to(r.t() + 3 * p.tick_s);
  EXPECT_EQ(r.var("R1.find_foothold.active"), 1);
  bool held = false;
  while (r.t() < 1.8 - 1e-9) {
    r.step();
    held = held || r.sent("R1.find_foothold.hold").has_value();
  }
  EXPECT_TRUE(held) << "the others wait";
  r.run_to(after_boundary(1.8) + p.tick_s);
  EXPECT_EQ(r.value("R1.clock"), 1) << "the search's next step";
  EXPECT_EQ(r.value("R1.swing.offset"), pos(-p.foothold_search_step_m)) << "behind first";
  r.run_to(1.8 + 0.5 * p.stage_s);
  EXPECT_EQ(r.value("R1.clock"), 1) << "no advance: its own oscillator is held";
  EXPECT_EQ(r.var("R1.cliff.cliff"), 0) << "a crevice or a cliff: not known yet";
}

// A lower step within h/4 (a decline, a stone's far side) is a foothold: no search.
TEST(FindFoothold, ALowerFootholdWithinAQuarterOfTheBodyHeightIsOne) {
  hc::ControllerParams p = rig_params();
  Rig r = stepping_leg("L1", p, 0.5 * p.stage_s);
  hold_foot_height(r, "L1", -p.hole_depth_m + 0.008);
  r.hold_sensor(hc::names::leg_sensor("L1", "load"), load(5.0));
  EXPECT_FALSE(sent_until(r, "L1.find_foothold.hold", 3.0 + 2 * p.tick_s));
  EXPECT_EQ(r.var("L1.find_foothold.active"), 0);
  EXPECT_EQ(r.var("L1.cliff.cliff"), 0);
  EXPECT_EQ(r.value("L1.swing.offset"), 0);
}

// Searching, a foothold lower than the ground by more than edge_foothold_drop_m (a foot
// resting on the hole's edge, its centre over the hole) is none: the search goes on to its
// next target. Outside a search the same foothold is one (a lower step).
TEST(FindFoothold, WhileSearchingAFootOnTheHolesEdgeIsNoFoothold) {
  hc::ControllerParams p = rig_params();
  Rig r = stepping_leg("R2", p, p.tick_s);
  hold_foot_height(r, "R2", -p.hole_depth_m - 0.01);
  r.run_to(after_boundary(1.8) + p.tick_s);
  ASSERT_EQ(r.value("R2.clock"), 1) << "the search's first step";
  r.run_to(after_boundary(2.4) + p.tick_s);
  ASSERT_EQ(r.value("R2.clock"), 2);
  hold_foot_height(r, "R2", -p.edge_foothold_drop_m - 0.004);
  r.hold_sensor(hc::names::leg_sensor("R2", "load"), load(5.0));
  r.run_to(after_boundary(3.0) + p.tick_s);
  EXPECT_EQ(r.var("R2.find_foothold.active"), 1) << "on the edge: no foothold";
  EXPECT_EQ(r.value("R2.clock"), 1) << "the search's next step";
  EXPECT_EQ(r.value("R2.swing.offset"), pos(-2.0 * p.foothold_search_step_m))
      << "then further back";
}

// Figure 17's decline row at its limit (20 deg) and a gentle one (8 deg): the first foothold
// past the slope's edge can lie h/4 below the flat, and so can the search's targets behind
// it. Three footholds on one line falling ahead at a decline's grade are a slope: the search
// ends on the third, with no cliff. On the gentle one each target behind is higher than the
// last by less than the flat-ground tolerance, and the step agent reports where the foot is
// (it once took such a foothold for the last one: the line was level, and the ripple on the
// rough course's ridge backed up). Ground a drop below that is level (below a cliff) is no
// slope: with no ground within two steps behind, the hole is too wide, and the leg steps
// back to where it stood (the cliff sensor's retreat), as without the slope.
TEST(FindFoothold, FootholdsFallingEvenlyAheadAreADeclineLevelOnesAreNot) {
  hc::ControllerParams p = rig_params();
  const auto rise_per_step = [&](double degrees) {
    return std::tan(degrees * std::numbers::pi / 180.0) * p.foothold_search_step_m;
  };
  ASSERT_LT(rise_per_step(8.0), p.flat_ground_tolerance_m) << "the gentle decline's rise";
  ASSERT_GT(rise_per_step(20.0), p.flat_ground_tolerance_m) << "the steep decline's rise";
  for (const double degrees : {20.0, 8.0, 0.0}) {
    const bool decline = degrees > 0.0;
    SCOPED_TRACE(decline ? std::to_string(static_cast<int>(degrees)) + " deg decline"
                         : "level ground a drop below");
    const double grade = std::tan(degrees * std::numbers::pi / 180.0);
    Rig r = stepping_leg("L2", p, p.tick_s);
    // The search's first targets: the AEP, one step behind it, two steps behind.
    const std::vector<double> steps{0.0, -1.0, -2.0};
    double boundary = 1.8;  // the end of the stage in which the foot is down
    for (std::size_t i = 0; i < steps.size(); ++i) {
      EXPECT_EQ(r.value("L2.swing.offset"), pos(steps[i] * p.foothold_search_step_m));
      const double below = p.hole_depth_m + 0.01 + grade * steps[i] * p.foothold_search_step_m;
      ASSERT_GT(below, p.edge_foothold_drop_m) << "each one too low";
      hold_foot_height(r, "L2", -below);
      r.hold_sensor(hc::names::leg_sensor("L2", "load"), load(5.0));
      r.run_to(boundary - 0.1);
      if (i + 1 == steps.size()) break;
      EXPECT_EQ(r.var("L2.find_foothold.active"), 1) << steps[i];
      ASSERT_TRUE(to_the_next_search_step(r, "L2", boundary));
    }
    EXPECT_EQ(r.var("L2.find_foothold.active"), decline ? 0 : 1);
    EXPECT_EQ(r.var("L2.cliff.cliff"), decline ? 0 : 1);
    r.run_to(after_boundary(boundary) + p.tick_s);
    if (decline) {
      EXPECT_EQ(r.value("L2.clock"), 3) << "the foot stands on the slope: its support";
    } else {
      EXPECT_EQ(r.value("L2.clock"), 1) << "the retreat's step";
      EXPECT_EQ(r.value("L2.swing.offset"), pos(-p.stride_m)) << "back where it stood";
    }
  }
}

// Figure 17's cliff and gap rows. find-foothold searches behind the hole, then ahead; a
// narrow hole has ground behind and ahead (the search finds both: no cliff, the foot
// stands ahead). No foothold at the farthest forward target (here: ground a drop below)
// is nothing within the leg's reach ahead: a cliff; and a hole with no ground within two
// search steps behind it is too wide to cross: the same. The leg steps back to where its
// foot stood, holding the others meanwhile, and only then (stability first, figure 16)
// alerts the backup agent, its side, once a stage until the robot walks backwards.
TEST(Cliff, NoFootholdAtTheFarthestForwardTargetIsACliffACreviceIsNot) {
  hc::ControllerParams p = rig_params();
  enum class Case { crevice, cliff, wide };
  for (const Case c : {Case::crevice, Case::cliff, Case::wide}) {
    const bool crevice = c == Case::crevice;
    SCOPED_TRACE(crevice ? "crevice" : (c == Case::cliff ? "cliff" : "wide"));
    Rig r = stepping_leg("L2", p, p.tick_s);
    // The targets, in search steps from the AEP, and whether the foot finds ground there:
    // the crevice has ground behind and at the first forward one; the cliff ground behind
    // but none up to the farthest forward one, where the ground is low; the wide gap none
    // behind.
    struct Target {
      double steps;
      bool ground;
    };
    const std::vector<Target> targets =
        crevice ? std::vector<Target>{{0.0, false}, {-1.0, true}, {1.0, true}}
        : c == Case::cliff
            ? std::vector<Target>{{0.0, false}, {-1.0, true}, {1.0, false}, {2.0, false}}
            : std::vector<Target>{{0.0, false}, {-1.0, false}, {-2.0, false}};
    double boundary = 1.8;  // the end of the stage in which the foot is down
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const double target = targets[i].steps;
      EXPECT_EQ(r.value("L2.swing.offset"), pos(target * p.foothold_search_step_m));
      const bool last = i + 1 == targets.size();
      if (crevice && last) {
        hold_foot_height(r, "L2", 0.0);
        r.hold_sensor(hc::names::leg_sensor("L2", "load"), load(5.0));
        EXPECT_FALSE(sent_until(r, "L2.cliff.avoid", boundary + 3 * p.stage_s));
        EXPECT_EQ(r.var("L2.cliff.cliff"), 0) << "ground ahead: a crevice";
        EXPECT_EQ(r.var("L2.find_foothold.active"), 0) << "found";
        break;
      }
      if (targets[i].ground) {
        hold_foot_height(r, "L2", 0.0);
        r.hold_sensor(hc::names::leg_sensor("L2", "load"), load(5.0));
      } else if (last && c == Case::cliff) {
        hold_foot_height(r, "L2", -p.hole_depth_m - 0.01);
        r.hold_sensor(hc::names::leg_sensor("L2", "load"), load(5.0));
      } else {
        hold_foot_height(r, "L2", -p.hole_depth_m - 0.005);
      }
      r.run_to(boundary - 0.1);
      EXPECT_EQ(r.var("L2.find_foothold.active"), 1) << target;
      EXPECT_EQ(r.var("L2.cliff.cliff"), last ? 1 : 0) << target;
      // The next step: up again, then down into stage 2.
      ASSERT_TRUE(to_the_next_search_step(r, "L2", boundary));
    }
    if (crevice) continue;
    // Back where it lifted off: the PEP, a stride behind the AEP. No alert while it steps.
    EXPECT_EQ(r.value("L2.swing.offset"), pos(-p.stride_m)) << "back where it stood";
    EXPECT_EQ(r.var("L2.find_foothold.active"), 1);
    hold_foot_height(r, "L2", 0.0);
    r.hold_sensor(hc::names::leg_sensor("L2", "load"), load(5.0));
    EXPECT_FALSE(sent_until(r, "L2.cliff.avoid", boundary - 0.1)) << "stability first";
    EXPECT_EQ(r.var("L2.find_foothold.active"), 0) << "standing where it stood";
    std::optional<hb::Value> avoid;
    while (r.t() < boundary + 2 * p.tick_s - 1e-9 && !avoid) {
      r.step();
      avoid = r.sent("L2.cliff.avoid");
      if (avoid) {
        EXPECT_EQ(r.sent_to("L2.cliff.avoid"), r.net().find_host("body"));
      }
    }
    EXPECT_EQ(avoid, hb::Value{1}) << "avoid-obstacle, left side";
    EXPECT_TRUE(sent_until(r, "L2.cliff.avoid", boundary + p.stage_s + 2 * p.tick_s))
        << "once a stage";
    r.bus("body.direction.out", -1);
    EXPECT_FALSE(sent_until(r, "L2.cliff.avoid", boundary + 3 * p.stage_s)) << "heard";
    EXPECT_EQ(r.var("L2.cliff.cliff"), 0);
  }
}
