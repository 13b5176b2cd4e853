// The robot's one model description: every dimension, mass, joint range and limit of
// Hannibal lives in RobotModel (defaults = the robot of paper §2, docs/glossary.md §2). The
// physics server builds its multibody from it and the leg controllers compute their
// joint targets from it, so both sides always agree. Conventions are in model/README.md.
//
// Frames (ROS REP 103): x forward, y left, z up; SI units (m, kg, s, rad, N, N·m).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace hannibal::model {

// --- legs and joints -----------------------------------------------------------------

inline constexpr int kNumLegs = 6;
inline constexpr int kJointsPerLeg = 3;
inline constexpr int kNumDof = kNumLegs * kJointsPerLeg + 1;  // 19: 18 leg joints + spine

// Leg order everywhere (arrays, telemetry columns, IDL node ids 1..6): index 0..5.
enum class Leg : int { L1 = 0, L2 = 1, L3 = 2, R1 = 3, R2 = 4, R3 = 5 };
inline constexpr std::array<std::string_view, kNumLegs> kLegNames = {"L1", "L2", "L3",
                                                                     "R1", "R2", "R3"};
// "L1".."R3" -> 0..5; nullopt for anything else.
std::optional<int> leg_from_name(std::string_view name) noexcept;

constexpr bool is_valid_leg(int leg) noexcept {
  return leg >= 0 && leg < kNumLegs;
}
constexpr bool is_left(int leg) noexcept {
  return leg < 3;
}
// +1 for the left legs (they stick out towards +y), -1 for the right legs.
constexpr double side_sign(int leg) noexcept {
  return leg < 3 ? 1.0 : -1.0;
}
// 0 = front (L1, R1), 1 = middle (L2, R2), 2 = rear (L3, R3).
constexpr int leg_row(int leg) noexcept {
  return leg % 3;
}
// The leg of the same row on the other side (L1 <-> R1, L2 <-> R2, L3 <-> R3).
constexpr int leg_across(int leg) noexcept {
  return is_left(leg) ? leg + 3 : leg - 3;
}
// A leg at a corner of the body: L1, L3, R1, R3 (front or rear row). False for the middle
// legs and for anything that is not a leg (-1: none).
constexpr bool is_corner_leg(int leg) noexcept {
  return is_valid_leg(leg) && leg_row(leg) != 1;
}

// Joint order inside a leg: index 0..2.
enum class Joint : int { lift = 0, swing = 1, extension = 2 };
inline constexpr std::array<std::string_view, kJointsPerLeg> kJointNames = {"lift", "swing",
                                                                            "extension"};

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  friend constexpr Vec3 operator+(Vec3 a, Vec3 b) noexcept {
    return {a.x + b.x, a.y + b.y, a.z + b.z};
  }
  friend constexpr Vec3 operator-(Vec3 a, Vec3 b) noexcept {
    return {a.x - b.x, a.y - b.y, a.z - b.z};
  }
  friend constexpr Vec3 operator*(double k, Vec3 a) noexcept { return {k * a.x, k * a.y, k * a.z}; }
  friend constexpr bool operator==(const Vec3&, const Vec3&) = default;
};

// One value per joint of a leg: lift [rad], swing [rad], extension [m]. Used for
// positions, velocities, velocity limits and force limits alike.
struct LegJoints {
  double lift = 0.0;
  double swing = 0.0;
  double extension = 0.0;

  constexpr double& operator[](std::size_t i) noexcept {
    return i == 0 ? lift : (i == 1 ? swing : extension);
  }
  constexpr double operator[](std::size_t i) const noexcept {
    return i == 0 ? lift : (i == 1 ? swing : extension);
  }
  constexpr double& operator[](Joint j) noexcept { return (*this)[static_cast<std::size_t>(j)]; }
  constexpr double operator[](Joint j) const noexcept {
    return (*this)[static_cast<std::size_t>(j)];
  }
  friend constexpr bool operator==(const LegJoints&, const LegJoints&) = default;
};

// Range [min, max] of a joint's position, and the largest velocity and force/torque its
// servo may be commanded to use (rad, rad/s, N·m for revolute; m, m/s, N for prismatic).
struct JointLimits {
  double min = 0.0;
  double max = 0.0;
  double max_velocity = 0.0;
  double max_force = 0.0;
  constexpr bool contains(double q) const noexcept { return q >= min && q <= max; }
};

// --- the model -----------------------------------------------------------------------
//
// Structure (a floating-base tree, 19 DOF):
//   body (base; box)
//   └─ spine frame   revolute about body +y through the body centre (the spine DOF)
//      └─ per leg: hip yoke  revolute "swing" about the vertical axis at the hip
//                  └─ thigh  revolute "lift" about the horizontal axis along x at the hip
//                     └─ shank+foot  prismatic "extension" along the leg
// The six hips are mounted on the spine frame, so turning the spine pitches all six legs
// about the lateral axis together (the paper's global leg-rotation DOF); with spine = 0
// the spine frame coincides with the body frame. See model/README.md.
struct RobotModel {
  // Body: a box centred on the body frame origin.
  double body_length = 0.356;      // m, along x (14 in)
  double body_width = 0.14;        // m, along y
  double body_height = 0.103;      // m, along z; standing overall height = clearance + this
  double body_mass = 1.60;         // kg, the base link
  double spine_frame_mass = 0.40;  // kg, the frame that carries the six hips

  // Hips (the point where the swing and lift axes meet), in the spine frame (= body
  // frame at spine 0): x per row (front, middle, rear), |y|, z.
  std::array<double, 3> hip_x = {0.13, 0.0, -0.13};
  double hip_y = 0.07;   // m, on the body sides
  double hip_z = -0.02;  // m, below the body centre

  // Leg links.
  double hip_mass = 0.03;      // kg, swing yoke
  double thigh_mass = 0.05;    // kg, lift link (outer tube)
  double shank_mass = 0.03;    // kg, extension link (inner tube)
  double foot_mass = 0.01;     // kg, the foot at the end of the inner tube (same link)
  double thigh_length = 0.06;  // m, hip to the end of the outer tube (collision capsule)
  double thigh_radius = 0.008;
  double shank_length = 0.09;  // m, the inner tube's collision capsule above the foot
  double shank_radius = 0.005;
  double shank_com_from_foot = 0.045;  // m, inner tube + foot COM measured up the leg from the foot
  double foot_diameter = 0.02;         // m (named parameter)

  // Named gait parameters (paper §2, §6.1; tests and scenarios refer to them).
  double clearance = 0.10;    // h: body bottom above the ground, standing
  double stride = 0.10;       // |PEP - AEP|, along x
  double foot_reach = 0.10;   // m, nominal horizontal hip-to-foot distance, sideways
  double step_height = 0.02;  // m, how far a recovering foot rises: below h/4 (figure 17)

  // Joint ranges and servo limits. Extension is the distance hip -> foot centre.
  JointLimits lift{-1.45, 0.60, 2.0, 20.0};        // rad, rad/s, N·m
  JointLimits swing{-0.80, 0.80, 2.0, 20.0};       // rad, rad/s, N·m
  JointLimits extension{0.09, 0.23, 0.25, 200.0};  // m, m/s, N
  JointLimits spine{-0.50, 0.50, 1.0, 20.0};       // rad, rad/s, N·m

  // Ankle potentiometer: the foot's compliant pad compresses by load / stiffness, up to
  // its travel.
  double ankle_stiffness = 2000.0;  // N/m
  double ankle_travel = 0.005;      // m

  double gravity = 9.81;  // m/s²

  // --- derived values ---
  constexpr double foot_radius() const noexcept { return foot_diameter / 2.0; }
  constexpr double leg_mass() const noexcept {
    return hip_mass + thigh_mass + shank_mass + foot_mass;
  }
  constexpr double total_mass() const noexcept {
    return body_mass + spine_frame_mass + kNumLegs * leg_mass();
  }
  constexpr double weight() const noexcept { return total_mass() * gravity; }
  // Body centre above flat ground when standing at `h` clearance.
  constexpr double body_center_height(double h) const noexcept { return h + body_height / 2.0; }
  // Fore/aft offsets of the anterior and posterior extreme positions along the stride
  // (relative to the foot's neutral point below-and-beside its hip).
  constexpr double aep_offset() const noexcept { return stride / 2.0; }
  constexpr double pep_offset() const noexcept { return -stride / 2.0; }
  // The hip of a leg in the spine frame.
  constexpr Vec3 hip_position(int leg) const noexcept {
    return {hip_x[static_cast<std::size_t>(leg_row(leg))], side_sign(leg) * hip_y, hip_z};
  }
  constexpr const JointLimits& limits(Joint j) const noexcept {
    return j == Joint::lift ? lift : (j == Joint::swing ? swing : extension);
  }
  constexpr const JointLimits& limits(std::size_t j) const noexcept {
    return limits(static_cast<Joint>(j));
  }
};

// The default Hannibal (paper §2): 0.356 m long, 0.203 m high standing, 2.72 kg.
inline constexpr RobotModel kHannibal{};

// Checks that the numbers are physically meaningful (positive sizes and masses, ordered
// ranges, the nominal stance inside the joint ranges). Returns an empty string if they
// are, otherwise what is wrong.
std::string validate(const RobotModel& m);

}  // namespace hannibal::model
