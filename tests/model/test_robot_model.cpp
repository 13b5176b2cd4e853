#include <string>

#include <gtest/gtest.h>

#include "hannibal/model/kinematics.hpp"
#include "hannibal/model/robot_model.hpp"

namespace hm = hannibal::model;

TEST(RobotModel, DefaultsAreThePaperRobot) {
  const hm::RobotModel& m = hm::kHannibal;
  EXPECT_DOUBLE_EQ(m.body_length, 0.356);
  EXPECT_NEAR(m.total_mass(), 2.72, 1e-9);
  EXPECT_NEAR(m.clearance + m.body_height, 0.203, 1e-9);  // standing overall height
  EXPECT_DOUBLE_EQ(m.clearance, 0.10);
  EXPECT_DOUBLE_EQ(m.stride, 0.10);
  EXPECT_DOUBLE_EQ(m.foot_diameter, 0.02);
  EXPECT_EQ(hm::kNumDof, 19);
  EXPECT_EQ(hm::validate(m), "");
}

TEST(RobotModel, ValidateCatchesNonsense) {
  hm::RobotModel m;
  m.body_mass = -1.0;
  EXPECT_NE(hm::validate(m), "");
  m = hm::RobotModel{};
  m.lift.min = 1.0;  // min > max
  EXPECT_NE(hm::validate(m), "");
  m = hm::RobotModel{};
  m.swing = {-0.1, 0.1, 2.0, 20.0};  // the stride no longer fits
  EXPECT_NE(hm::validate(m), "");
}

TEST(RobotModel, LegNamesAndOrder) {
  EXPECT_EQ(hm::leg_from_name("L1"), 0);
  EXPECT_EQ(hm::leg_from_name("L3"), 2);
  EXPECT_EQ(hm::leg_from_name("R1"), 3);
  EXPECT_EQ(hm::leg_from_name("R3"), 5);
  EXPECT_FALSE(hm::leg_from_name("X1").has_value());
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    EXPECT_EQ(hm::leg_from_name(hm::kLegNames[static_cast<std::size_t>(leg)]), leg);
    EXPECT_EQ(hm::is_left(leg), leg < 3);
  }
  // Hips: front row ahead of the middle, middle ahead of the rear; left at +y.
  const hm::RobotModel& m = hm::kHannibal;
  EXPECT_GT(m.hip_position(0).x, m.hip_position(1).x);
  EXPECT_GT(m.hip_position(1).x, m.hip_position(2).x);
  EXPECT_GT(m.hip_position(0).y, 0.0);
  EXPECT_LT(m.hip_position(3).y, 0.0);
  EXPECT_EQ(m.hip_position(0).x, m.hip_position(3).x);
}

// The corner legs, by name: the front and rear of each side; nothing else is one.
TEST(RobotModel, TheCornerLegsAreTheFrontAndRearOfEachSide) {
  std::string corners;
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    if (hm::is_corner_leg(leg))
      corners += std::string(hm::kLegNames[static_cast<std::size_t>(leg)]);
  }
  EXPECT_EQ(corners, "L1L3R1R3");
  EXPECT_FALSE(hm::is_corner_leg(-1));
  EXPECT_FALSE(hm::is_corner_leg(hm::kNumLegs));
}

TEST(RobotModel, TheLegAcrossIsTheSameRowOnTheOtherSide) {
  std::string pairs;
  for (int leg = 0; leg < hm::kNumLegs; ++leg) {
    const int across = hm::leg_across(leg);
    EXPECT_EQ(hm::leg_row(across), hm::leg_row(leg));
    EXPECT_NE(hm::is_left(across), hm::is_left(leg));
    EXPECT_EQ(hm::leg_across(across), leg);
    pairs += std::string(hm::kLegNames[static_cast<std::size_t>(across)]);
  }
  EXPECT_EQ(pairs, "R1R2R3L1L2L3");
}
