#include "hannibal/model/kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace hannibal::model {

namespace {

// Rotation about +y by angle a (right-handed): x -> (cos a, 0, -sin a).
Vec3 rotate_y(const Vec3& p, double a) {
  const double c = std::cos(a);
  const double s = std::sin(a);
  return {c * p.x + s * p.z, p.y, -s * p.x + c * p.z};
}

}  // namespace

Vec3 forward_kinematics(const RobotModel& m, int leg, const LegJoints& q, double spine) {
  const double s = side_sign(leg);
  const double cl = std::cos(q.lift);
  const Vec3 dir{cl * std::sin(q.swing), s * cl * std::cos(q.swing), std::sin(q.lift)};
  const Vec3 foot_leg = m.hip_position(leg) + q.extension * dir;
  return spine == 0.0 ? foot_leg : rotate_y(foot_leg, spine);
}

std::optional<LegJoints> inverse_kinematics_unlimited(const RobotModel& m, int leg,
                                                      const Vec3& foot, double spine) {
  const Vec3 foot_leg = spine == 0.0 ? foot : rotate_y(foot, -spine);
  const Vec3 rel = foot_leg - m.hip_position(leg);
  const double s = side_sign(leg);
  const double outward = s * rel.y;  // horizontal distance away from the body side
  const double rho = std::hypot(rel.x, rel.y);
  if (!(rho > 1e-9) || !(outward > 0.0) || !std::isfinite(rho) || !std::isfinite(rel.z)) {
    return std::nullopt;
  }
  LegJoints q;
  q.swing = std::atan2(rel.x, outward);
  q.lift = std::atan2(rel.z, rho);
  q.extension = std::hypot(rho, rel.z);
  return q;
}

std::optional<LegJoints> inverse_kinematics(const RobotModel& m, int leg, const Vec3& foot,
                                            double spine) {
  auto q = inverse_kinematics_unlimited(m, leg, foot, spine);
  if (!q) return std::nullopt;
  // Points on the edge of the workspace may come back a rounding error outside a range.
  constexpr double kTolerance = 1e-9;
  for (std::size_t j = 0; j < kJointsPerLeg; ++j) {
    const JointLimits& l = m.limits(j);
    if ((*q)[j] < l.min - kTolerance || (*q)[j] > l.max + kTolerance) return std::nullopt;
    (*q)[j] = std::clamp((*q)[j], l.min, l.max);
  }
  return q;
}

bool within_limits(const RobotModel& m, const LegJoints& q) noexcept {
  return m.lift.contains(q.lift) && m.swing.contains(q.swing) && m.extension.contains(q.extension);
}

LegJoints clamp_to_limits(const RobotModel& m, const LegJoints& q) noexcept {
  LegJoints r;
  for (std::size_t j = 0; j < kJointsPerLeg; ++j) {
    const JointLimits& l = m.limits(j);
    r[j] = std::clamp(q[j], l.min, l.max);
  }
  return r;
}

Vec3 stance_foot_position(const RobotModel& m, int leg, double offset, double clearance) {
  const Vec3 hip = m.hip_position(leg);
  return {hip.x + offset, side_sign(leg) * (m.hip_y + m.foot_reach),
          -(m.body_height / 2.0 + clearance) + m.foot_radius()};
}

Vec3 stance_foot_position(const RobotModel& m, int leg, double offset) {
  return stance_foot_position(m, leg, offset, m.clearance);
}

namespace {

LegJoints ik_clamped(const RobotModel& m, int leg, const Vec3& p) {
  // The stance points are always beside the hip, so the unlimited IK exists.
  const auto q = inverse_kinematics_unlimited(m, leg, p);
  return q ? clamp_to_limits(m, *q) : standing_joints(m, leg);
}

}  // namespace

LegJoints stance_joints(const RobotModel& m, int leg, double offset, double clearance) {
  return ik_clamped(m, leg, stance_foot_position(m, leg, offset, clearance));
}

LegJoints stance_joints(const RobotModel& m, int leg, double offset) {
  return stance_joints(m, leg, offset, m.clearance);
}

LegJoints lifted_joints(const RobotModel& m, int leg, double offset, double clearance,
                        double height) {
  Vec3 p = stance_foot_position(m, leg, offset, clearance);
  p.z += height;
  return ik_clamped(m, leg, p);
}

LegJoints lifted_joints(const RobotModel& m, int leg, double offset) {
  return lifted_joints(m, leg, offset, m.clearance, m.step_height);
}

double swing_for_offset(const RobotModel& m, double offset) noexcept {
  return std::atan2(offset, m.foot_reach);
}

double offset_for_swing(const RobotModel& m, double swing) noexcept {
  return m.foot_reach * std::tan(swing);
}

LegJoints standing_joints(const RobotModel& m, int leg) {
  const Vec3 p = stance_foot_position(m, leg, 0.0, m.clearance);
  const Vec3 rel = p - m.hip_position(leg);
  const double rho = std::abs(rel.y);
  return {std::atan2(rel.z, rho), 0.0, std::hypot(rho, rel.z)};
}

}  // namespace hannibal::model
