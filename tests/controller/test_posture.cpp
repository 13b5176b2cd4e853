// Posture on slopes (paper §2.2, §2.3, figure 17): the spine agent that keeps the legs
// vertical from the inclinometer and the spine pot, the lean agent that leans the body
// into a slope and broadcasts the hips' frame pitch, and the leg servo that turns that
// pitch into foot heights. Pitch in REP 103: positive = nose down; an incline ahead is a
// negative pitch of the ground.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "rig.hpp"

using namespace ctl_test;

namespace {

constexpr double kDeg = hc::kDegree;
constexpr std::string_view kPosture = "body.lean.posture";

Rig body_rig(const hc::ControllerParams& p = {}) {
  return Rig(hc::build_for_host(p, hc::kBodyHost), p);
}

// The body standing on ground of pitch `ground` with its legs vertical (the spine pot
// reads minus the body pitch) and the body at `ground` plus `lean`.
void attitude(Rig& r, double ground, double lean = 0.0) {
  r.hold_sensor(hc::names::kBodyPitch, angle(ground + lean));
  r.hold_sensor(hc::names::kBodySpinePos, angle(-(ground + lean)));
}

double lean_deg(const Rig& r) {
  return r.var("body.lean.lean") * hc::units::kAngle / kDeg;
}

// The last posture message the body sent before (or at) `until_s`.
std::optional<hb::Value> last_posture(Rig& r, double until_s) {
  std::optional<hb::Value> last;
  while (r.t() < until_s - 1e-9) {
    r.step();
    if (auto v = r.sent(kPosture)) last = v;
  }
  return last;
}

}  // namespace

// ---- spine_level -----------------------------------------------------------------------

TEST(SpineLevel, TurnsTheSpineAgainstTheLegsPitchInTheWorld) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  // The legs' pitch is body pitch + spine pot: 10° nose up and the spine at +9.7° leaves
  // them 0.3° off vertical, inside the dead band, so the spine does not move.
  r.hold_sensor(hc::names::kBodyPitch, angle(-10.0 * kDeg));
  r.hold_sensor(hc::names::kBodySpinePos, angle(9.7 * kDeg));
  r.run_to(1.0);
  EXPECT_EQ(r.value(hc::names::kBodySpine), 0);
  // The pot at 0: the legs lean 10° nose up, so the spine turns them nose down (positive),
  // at legs_vertical_gain_per_s per rad beyond the dead band, every tick.
  r.hold_sensor(hc::names::kBodySpinePos, 0);
  hb::Value last = r.value(hc::names::kBodySpine);
  for (int k = 0; k < 50; ++k) {
    r.step();
    EXPECT_GT(r.value(hc::names::kBodySpine), last) << "t=" << r.t();
    last = r.value(hc::names::kBodySpine);
  }
  const double beyond = (10.0 * kDeg) - p.legs_vertical_dead_band;
  // Each tick's target is a 16-bit message: the rounding moves it by up to half a count a tick.
  EXPECT_NEAR(last * hc::units::kAngle, p.legs_vertical_gain_per_s * 0.5 * beyond,
              25 * hc::units::kAngle);
  // Legs vertical again (the pot now reads what the body pitch needs): it holds.
  r.hold_sensor(hc::names::kBodySpinePos, angle(10.0 * kDeg));
  r.run_to(3.0);
  EXPECT_EQ(r.value(hc::names::kBodySpine), last);
  // Legs nose down: back through zero, and never beyond 0.9 of the joint's range.
  r.hold_sensor(hc::names::kBodySpinePos, angle(30.0 * kDeg));
  r.run_to(30.0);
  EXPECT_EQ(r.value(hc::names::kBodySpine), angle(0.9 * p.model.spine.min));
  r.hold_sensor(hc::names::kBodySpinePos, angle(-30.0 * kDeg));
  r.run_to(60.0);
  EXPECT_EQ(r.value(hc::names::kBodySpine), angle(0.9 * p.model.spine.max));
}

// ---- lean ------------------------------------------------------------------------------

TEST(Lean, NoLeanBelowTheOnsetAndNothingSentOnFlatGround) {
  hc::ControllerParams p = rig_params();
  for (double ground : {0.0, -4.5 * kDeg, 4.5 * kDeg}) {
    Rig r = body_rig(p);
    attitude(r, ground);
    EXPECT_FALSE(last_posture(r, 10.0)) << "ground " << ground / kDeg << "°: nothing to send";
    EXPECT_EQ(r.var("body.lean.state"), 0);
    EXPECT_EQ(r.var("body.lean.lean"), 0);
  }
}

TEST(Lean, LeansForwardOnAnInclineAndBackOnADecline) {
  hc::ControllerParams p = rig_params();
  struct Case {
    double ground;
    double lean;
  };
  for (const Case c : {Case{-10.0 * kDeg, p.lean_forward}, Case{15.0 * kDeg, -p.lean_back},
                       Case{-6.0 * kDeg, p.lean_forward}, Case{20.0 * kDeg, -p.lean_back}}) {
    Rig r = body_rig(p);
    attitude(r, c.ground);
    r.run_to(0.2);
    EXPECT_EQ(r.var("body.lean.lean"), 0) << "the slope estimate is low-passed";
    // The body follows the lean it is given (as the legs make it do): the agent must
    // still see the ground's own slope, not the body's.
    while (r.t() < 8.0) {
      r.step();
      attitude(r, c.ground, r.var("body.lean.lean") * hc::units::kAngle);
    }
    EXPECT_NEAR(lean_deg(r), c.lean / kDeg, 0.01) << "ground " << c.ground / kDeg << "°";
    EXPECT_EQ(r.var("body.lean.state"), c.lean > 0 ? 1 : -1);
  }
}

TEST(Lean, ResendsThePostureEachSecondWhileLeaning) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  auto hold_ground = [&](double ground, double until) {
    std::vector<double> at;
    while (r.t() < until - 1e-9) {
      r.step();
      if (r.sent(kPosture)) at.push_back(r.t());
      attitude(r, ground, r.var("body.lean.lean") * hc::units::kAngle);
    }
    return at;
  };
  hold_ground(-10.0 * kDeg, 8.0);
  ASSERT_EQ(r.var("body.lean.state"), 1);
  // Settled: the same posture again once a second (a message the bus lost is replaced).
  const std::vector<double> at = hold_ground(-10.0 * kDeg, 12.0);
  ASSERT_EQ(at.size(), 4U);
  for (std::size_t k = 1; k < at.size(); ++k) EXPECT_NEAR(at[k] - at[k - 1], 1.0, 1e-9);
}

TEST(Lean, ReachesTheLeanAtItsRate) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  attitude(r, -10.0 * kDeg);
  while (r.var("body.lean.state") == 0 && r.t() < 5.0) r.step();
  // The filter reaches -5° of a -10° step after ln 2 of its time constant.
  EXPECT_NEAR(r.t(), std::log(2.0) * p.slope_filter_s, 0.05);
  const double started = r.t();
  while (r.var("body.lean.lean") < angle(p.lean_forward) && r.t() < 10.0) r.step();
  EXPECT_NEAR(r.t() - started, p.lean_forward / p.lean_rate_per_s, 0.06);
}

TEST(Lean, HysteresisBetweenReleaseAndOnset) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  auto hold_ground = [&](double ground, double until) {
    while (r.t() < until) {
      r.step();
      attitude(r, ground, r.var("body.lean.lean") * hc::units::kAngle);
    }
  };
  hold_ground(-4.5 * kDeg, 10.0);
  EXPECT_EQ(r.var("body.lean.state"), 0) << "4.5° does not start a lean";
  hold_ground(-7.0 * kDeg, 20.0);
  EXPECT_EQ(r.var("body.lean.state"), 1);
  hold_ground(-4.5 * kDeg, 30.0);
  EXPECT_EQ(r.var("body.lean.state"), 1) << "4.5° does not end one either";
  EXPECT_NEAR(lean_deg(r), p.lean_forward / kDeg, 0.01);
  hold_ground(-3.5 * kDeg, 40.0);
  EXPECT_EQ(r.var("body.lean.state"), 0) << "below the release";
  EXPECT_EQ(r.var("body.lean.lean"), 0);
}

TEST(Lean, BroadcastsSpinePlusLean) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  // The body 10° nose up and the legs 2° nose up: the spine agent keeps turning the spine
  // (1.5° beyond the dead band, times its gain), the lean agent leans forward, and the
  // posture message to the legs follows their sum in steps of posture_step.
  r.hold_sensor(hc::names::kBodyPitch, angle(-10.0 * kDeg));
  r.hold_sensor(hc::names::kBodySpinePos, angle(8.0 * kDeg));
  int messages = 0;
  while (r.t() < 3.0) {
    r.step();
    if (auto v = r.sent(kPosture)) {
      ++messages;
      EXPECT_EQ(r.sent_to(kPosture), hb::kBroadcast) << "one message for every leg";
      EXPECT_EQ(*v, r.value(hc::names::kBodySpine) + r.var("body.lean.lean")) << "t=" << r.t();
    }
  }
  // Each message moves the legs by at least posture_step and by at most that plus one
  // tick's movement.
  const double spine_rate = p.legs_vertical_gain_per_s * (2.0 * kDeg - p.legs_vertical_dead_band);
  const double moved = spine_rate * 3.0 + p.lean_forward;
  const double per_tick = (spine_rate + p.lean_rate_per_s) * p.tick_s;
  ASSERT_LT(moved / p.posture_step, 250.0) << "fewer messages than ticks, or this says nothing";
  EXPECT_LE(messages, moved / p.posture_step + 1);
  EXPECT_GE(messages, moved / (p.posture_step + per_tick) - 1);
  EXPECT_NEAR(lean_deg(r), p.lean_forward / kDeg, 0.01);
}

// ---- servo -----------------------------------------------------------------------------

TEST(Servo, PostureRaisesEachFootByItsForeAftPositionTimesTheTangent) {
  hc::ControllerParams p = rig_params();
  const double tilt = 8.0 * kDeg;
  for (std::string_view leg : hc::kLegHosts) {
    const int i = static_cast<int>(leg_index(leg));
    const std::string servo = std::string(leg) + ".servo.";
    Rig r = leg_rig(leg, p);
    r.run_to(0.5);
    auto joints = [&](double extra_height) {
      const double x = r.value(servo + "x") * hc::units::kPosition;
      const double h = r.value(servo + "height") * hc::units::kPosition;
      return hannibal::model::lifted_joints(p.model, i, x, p.model.clearance, h + extra_height);
    };
    // No posture message: exactly the foot targets' joints, as without the input.
    hannibal::model::LegJoints q = joints(0.0);
    EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "ext_cmd")),
              hc::to_value(q.extension, hc::units::kExtension))
        << leg;
    const hb::Value level_ext = r.value(hc::names::leg_actuator(leg, "ext_cmd"));
    r.bus(kPosture, angle(tilt));
    r.step();
    r.step();
    const double foot_x = p.model.hip_position(i).x + r.value(servo + "x") * hc::units::kPosition;
    q = joints(foot_x * std::tan(angle(tilt) * hc::units::kAngle));
    EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "lift_cmd")), angle(q.lift)) << leg;
    EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "swing_cmd")), angle(q.swing)) << leg;
    EXPECT_EQ(r.value(hc::names::leg_actuator(leg, "ext_cmd")),
              hc::to_value(q.extension, hc::units::kExtension))
        << leg;
    // Nose down relative to the ground: the front legs shorten, the rear legs lengthen.
    const int row = hannibal::model::leg_row(i);
    const hb::Value ext = r.value(hc::names::leg_actuator(leg, "ext_cmd"));
    if (row == 0) {
      EXPECT_LT(ext, level_ext) << leg;
    } else if (row == 2) {
      EXPECT_GT(ext, level_ext) << leg;
    }
  }
}
