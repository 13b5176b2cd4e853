#include "hannibal/model/robot_model.hpp"

#include <cmath>
#include <sstream>

#include "hannibal/model/kinematics.hpp"

namespace hannibal::model {

std::optional<int> leg_from_name(std::string_view name) noexcept {
  for (int i = 0; i < kNumLegs; ++i) {
    if (kLegNames[static_cast<std::size_t>(i)] == name) return i;
  }
  return std::nullopt;
}

namespace {

bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

bool good_limits(const JointLimits& l) {
  return std::isfinite(l.min) && std::isfinite(l.max) && l.min < l.max &&
         positive(l.max_velocity) && positive(l.max_force);
}

}  // namespace

std::string validate(const RobotModel& m) {
  std::ostringstream why;
  auto need = [&why](bool ok, const char* what) {
    if (!ok) why << (why.tellp() > 0 ? "; " : "") << what;
  };
  need(positive(m.body_length) && positive(m.body_width) && positive(m.body_height),
       "body dimensions must be positive");
  need(positive(m.body_mass) && positive(m.spine_frame_mass) && positive(m.hip_mass) &&
           positive(m.thigh_mass) && positive(m.shank_mass) && positive(m.foot_mass),
       "masses must be positive");
  need(positive(m.thigh_length) && positive(m.thigh_radius) && positive(m.shank_length) &&
           positive(m.shank_radius) && positive(m.foot_diameter),
       "leg dimensions must be positive");
  need(m.thigh_length > 2.0 * m.thigh_radius, "thigh_length must exceed its diameter");
  need(m.shank_length > 2.0 * m.shank_radius, "shank_length must exceed its diameter");
  need(positive(m.hip_y), "hip_y must be positive");
  need(positive(m.shank_com_from_foot), "shank_com_from_foot must be positive");
  need(std::isfinite(m.hip_z) && std::isfinite(m.hip_x[0]) && std::isfinite(m.hip_x[1]) &&
           std::isfinite(m.hip_x[2]),
       "hip positions must be finite");
  need(positive(m.clearance) && positive(m.stride) && positive(m.foot_reach) &&
           positive(m.step_height),
       "clearance, stride, foot_reach and step_height must be positive");
  need(good_limits(m.lift) && good_limits(m.swing) && good_limits(m.extension) &&
           good_limits(m.spine),
       "joint limits must be ordered with positive velocity and force limits");
  need(m.extension.min > 0.0, "extension.min must be positive");
  need(positive(m.ankle_stiffness) && positive(m.ankle_travel),
       "ankle parameters must be positive");
  need(positive(m.gravity), "gravity must be positive");
  if (why.tellp() == 0) {
    // The whole nominal stride, standing and lifted, must be reachable.
    for (int leg = 0; leg < kNumLegs; ++leg) {
      for (double off : {m.pep_offset(), 0.0, m.aep_offset()}) {
        const Vec3 p = stance_foot_position(m, leg, off, m.clearance);
        const Vec3 up{p.x, p.y, p.z + m.step_height};
        if (!inverse_kinematics(m, leg, p) || !inverse_kinematics(m, leg, up)) {
          need(false, "the nominal stride is outside the joint ranges");
          return why.str();
        }
      }
    }
  }
  return why.str();
}

}  // namespace hannibal::model
