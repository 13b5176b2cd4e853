#include <cmath>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"

namespace hm = hannibal::model;

namespace {

const hm::RobotModel& robot() {
  return hm::kHannibal;
}

double dist(const hm::Vec3& a, const hm::Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

}  // namespace

TEST(Kinematics, IkOfFkIsIdentityOverTheJointRanges) {
  int checked = 0;
  for (double spine : {0.0, 0.2, -0.3}) {
    for (int leg = 0; leg < hm::kNumLegs; ++leg) {
      for (double lift = robot().lift.min; lift <= robot().lift.max; lift += 0.1) {
        for (double swing = robot().swing.min; swing <= robot().swing.max; swing += 0.1) {
          for (double ext = robot().extension.min; ext <= robot().extension.max; ext += 0.02) {
            const hm::LegJoints q{lift, swing, ext};
            const hm::Vec3 p = hm::forward_kinematics(robot(), leg, q, spine);
            const auto back = hm::inverse_kinematics(robot(), leg, p, spine);
            ASSERT_TRUE(back.has_value())
                << "leg " << leg << " lift " << lift << " swing " << swing;
            EXPECT_NEAR(back->lift, lift, 1e-9);
            EXPECT_NEAR(back->swing, swing, 1e-9);
            EXPECT_NEAR(back->extension, ext, 1e-9);
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 10000);
}

TEST(Kinematics, FkOfIkIsIdentityOverTheStride) {
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    for (double off = robot().pep_offset(); off <= robot().aep_offset() + 1e-12; off += 0.01) {
      for (double up : {0.0, 0.02, robot().step_height}) {
        hm::Vec3 p = hm::stance_foot_position(robot(), leg, off);
        p.z += up;
        const auto q = hm::inverse_kinematics(robot(), leg, p);
        ASSERT_TRUE(q.has_value());
        EXPECT_LT(dist(hm::forward_kinematics(robot(), leg, *q), p), 1e-12);
      }
    }
  }
}

TEST(Kinematics, SignConventions) {
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    const hm::LegJoints q = hm::standing_joints(robot(), leg);
    const hm::Vec3 p = hm::forward_kinematics(robot(), leg, q);
    const hm::Vec3 hip = robot().hip_position(leg);
    // Feet stick out on their own side, below the hips.
    EXPECT_GT(hm::side_sign(leg) * p.y, robot().hip_y);
    EXPECT_LT(p.z, hip.z);
    // Positive lift raises the foot.
    hm::LegJoints up = q;
    up.lift += 0.1;
    EXPECT_GT(hm::forward_kinematics(robot(), leg, up).z, p.z + 0.01);
    // Positive swing moves the foot towards +x, on both sides.
    hm::LegJoints fwd = q;
    fwd.swing += 0.1;
    EXPECT_GT(hm::forward_kinematics(robot(), leg, fwd).x, p.x + 0.005);
    // Positive extension lengthens the leg (and, standing, pushes the foot down).
    hm::LegJoints lng = q;
    lng.extension += 0.01;
    const hm::Vec3 pl = hm::forward_kinematics(robot(), leg, lng);
    EXPECT_NEAR(dist(pl, hip), dist(p, hip) + 0.01, 1e-12);
    EXPECT_LT(pl.z, p.z);
  }
}

TEST(Kinematics, LeftAndRightAreMirrorImages) {
  const hm::LegJoints q{-0.7, 0.3, 0.15};
  for (int row = 0; row < 3; ++row) {
    const hm::Vec3 l = hm::forward_kinematics(robot(), row, q);
    const hm::Vec3 r = hm::forward_kinematics(robot(), row + 3, q);
    EXPECT_NEAR(l.x, r.x, 1e-12);
    EXPECT_NEAR(l.y, -r.y, 1e-12);
    EXPECT_NEAR(l.z, r.z, 1e-12);
  }
}

TEST(Kinematics, SpineRotatesAllLegsAboutTheLateralAxis) {
  // Positive spine = rotation about +y: the front of the leg frame goes down.
  const hm::LegJoints q = hm::standing_joints(robot(), 0);
  const hm::Vec3 p0 = hm::forward_kinematics(robot(), 0, q, 0.0);
  const hm::Vec3 p1 = hm::forward_kinematics(robot(), 0, q, 0.1);
  EXPECT_NEAR(p1.x, std::cos(0.1) * p0.x + std::sin(0.1) * p0.z, 1e-12);
  EXPECT_NEAR(p1.z, -std::sin(0.1) * p0.x + std::cos(0.1) * p0.z, 1e-12);
  EXPECT_NEAR(p1.y, p0.y, 1e-12);
}

TEST(Kinematics, StanceHelpersPutTheFootOnTheGround) {
  const double ground_z = -(robot().body_height / 2.0 + robot().clearance);
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    const hm::Vec3 hip = robot().hip_position(leg);
    for (double off : {robot().pep_offset(), 0.0, robot().aep_offset()}) {
      const hm::Vec3 p = hm::forward_kinematics(robot(), leg, hm::stance_joints(robot(), leg, off));
      EXPECT_NEAR(p.x, hip.x + off, 1e-12);
      EXPECT_NEAR(p.z - robot().foot_radius(), ground_z, 1e-12);  // foot bottom on the ground
      EXPECT_NEAR(std::abs(p.y), robot().hip_y + robot().foot_reach, 1e-12);
      const hm::Vec3 up =
          hm::forward_kinematics(robot(), leg, hm::lifted_joints(robot(), leg, off));
      EXPECT_NEAR(up.z, p.z + robot().step_height, 1e-12);
      EXPECT_NEAR(up.x, p.x, 1e-12);
      EXPECT_TRUE(hm::within_limits(robot(), hm::lifted_joints(robot(), leg, off)));
    }
    // Another clearance: the body 3 cm higher.
    const hm::Vec3 hi =
        hm::forward_kinematics(robot(), leg, hm::stance_joints(robot(), leg, 0.0, 0.13));
    EXPECT_NEAR(hi.z, ground_z - 0.03 + robot().foot_radius(), 1e-12);
  }
  // The standing pose is the stance pose at offset 0, and its swing is 0.
  const hm::LegJoints s = hm::standing_joints(robot(), 4);
  const hm::LegJoints t = hm::stance_joints(robot(), 4, 0.0);
  EXPECT_NEAR(s.lift, t.lift, 1e-12);
  EXPECT_NEAR(s.extension, t.extension, 1e-12);
  EXPECT_DOUBLE_EQ(s.swing, 0.0);
  EXPECT_NEAR(s.lift, -0.8822, 1e-3);
}

TEST(Kinematics, SwingForOffset) {
  EXPECT_DOUBLE_EQ(hm::swing_for_offset(robot(), 0.0), 0.0);
  for (double off = -0.08; off <= 0.08; off += 0.01) {
    EXPECT_NEAR(hm::offset_for_swing(robot(), hm::swing_for_offset(robot(), off)), off, 1e-12);
    EXPECT_NEAR(hm::stance_joints(robot(), 1, off).swing, hm::swing_for_offset(robot(), off),
                1e-12);
  }
}

TEST(Kinematics, UnreachablePointsAreRefused) {
  // On the body side of the hip.
  EXPECT_FALSE(hm::inverse_kinematics(robot(), 0, {0.13, 0.0, -0.1}).has_value());
  // Too far away for the extension range.
  EXPECT_FALSE(hm::inverse_kinematics(robot(), 0, {0.13, 0.5, -0.1}).has_value());
  EXPECT_TRUE(hm::inverse_kinematics_unlimited(robot(), 0, {0.13, 0.5, -0.1}).has_value());
  // The swing axis itself is degenerate.
  const hm::Vec3 hip = robot().hip_position(2);
  EXPECT_FALSE(
      hm::inverse_kinematics_unlimited(robot(), 2, {hip.x, hip.y, hip.z - 0.1}).has_value());
  // NaN in, nothing out.
  EXPECT_FALSE(hm::inverse_kinematics(robot(), 0, {std::nan(""), 0.2, -0.1}).has_value());
  // Clamping brings any joint vector back into range.
  const hm::LegJoints c = hm::clamp_to_limits(robot(), {5.0, -5.0, 1.0});
  EXPECT_TRUE(hm::within_limits(robot(), c));
  EXPECT_DOUBLE_EQ(c.lift, robot().lift.max);
  EXPECT_DOUBLE_EQ(c.swing, robot().swing.min);
  EXPECT_DOUBLE_EQ(c.extension, robot().extension.max);
}
