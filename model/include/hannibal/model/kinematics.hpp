// Closed-form leg kinematics of the RobotModel, shared by the physics server and the leg
// controllers. All positions are foot-centre positions.
//
// Frames: the leg frame is the spine frame (the frame the hips are mounted on); the body
// frame is the leg frame rotated by the spine angle about +y through the body centre:
//   p_body = Ry(spine) · p_leg.
// With spine = 0 both are the same. Joint conventions (see model/README.md):
//   lift      elevation of the leg above the horizontal [rad]; 0 = leg horizontal,
//             positive = foot up (standing is about -0.88 rad)
//   swing     rotation about the vertical hip axis [rad]; 0 = leg straight out sideways,
//             positive = foot towards +x, on both sides
//   extension distance from the hip (where the swing and lift axes meet) to the foot
//             centre [m]; positive = longer leg
// Forward kinematics, in the leg frame, for leg side s (+1 left, -1 right):
//   foot = hip + extension · (cos(lift)·sin(swing), s·cos(lift)·cos(swing), sin(lift))
#pragma once

#include <optional>

#include "hannibal/model/robot_model.hpp"

namespace hannibal::model {

// Foot centre in the body frame (spine angle in rad).
Vec3 forward_kinematics(const RobotModel& m, int leg, const LegJoints& q, double spine = 0.0);

// Joint values that put the foot centre at `foot` (body frame), ignoring joint ranges.
// nullopt only if the point is degenerate (on the swing axis, or behind the hip on the
// body side so that |swing| would exceed 90°).
std::optional<LegJoints> inverse_kinematics_unlimited(const RobotModel& m, int leg,
                                                      const Vec3& foot, double spine = 0.0);

// As above, but nullopt also if any joint would leave its range (by more than 1e-9;
// results within that of a range end are clamped into the range).
std::optional<LegJoints> inverse_kinematics(const RobotModel& m, int leg, const Vec3& foot,
                                            double spine = 0.0);

bool within_limits(const RobotModel& m, const LegJoints& q) noexcept;
LegJoints clamp_to_limits(const RobotModel& m, const LegJoints& q) noexcept;

// --- helpers for the controllers ------------------------------------------------------
//
// `offset` is the foot's fore/aft position along its stride, in m, relative to its
// neutral point (straight out sideways from the hip, foot_reach away): +stride/2 is the
// AEP (front), -stride/2 the PEP (back). The foot moves on a line parallel to x, so the
// whole stride keeps the same lateral foot position. These work in the leg frame (level
// legs), independent of the spine angle.

// Foot centre (leg frame) touching flat ground with the body bottom `clearance` above it.
Vec3 stance_foot_position(const RobotModel& m, int leg, double offset, double clearance);
Vec3 stance_foot_position(const RobotModel& m, int leg, double offset);  // nominal clearance

// Joints of a supporting foot at `offset` with the given (default nominal) clearance.
// Out-of-range values are clamped to the joint ranges.
LegJoints stance_joints(const RobotModel& m, int leg, double offset, double clearance);
LegJoints stance_joints(const RobotModel& m, int leg, double offset);

// Joints of a recovering ("lifted") foot: straight above its stance point at `offset`,
// raised by `height` (default model.step_height). Clamped to the joint ranges.
LegJoints lifted_joints(const RobotModel& m, int leg, double offset, double clearance,
                        double height);
LegJoints lifted_joints(const RobotModel& m, int leg, double offset);

// The swing angle that puts the foot at `offset` (at the nominal reach), and its inverse.
double swing_for_offset(const RobotModel& m, double offset) noexcept;
double offset_for_swing(const RobotModel& m, double swing) noexcept;

// The standing pose: every foot at offset 0 with the nominal clearance.
LegJoints standing_joints(const RobotModel& m, int leg);

}  // namespace hannibal::model
