#include "hannibal/physics_server/scripted_gait.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hannibal/model/kinematics.hpp"

namespace hannibal::physics {

ScriptedTripod::ScriptedTripod(const model::RobotModel& m, const TripodParams& p) : m_(m), p_(p) {
  if (p_.stride < 0.0) p_.stride = m.stride;
  if (p_.step_height < 0.0) p_.step_height = m.step_height;
  if (p_.clearance < 0.0) p_.clearance = m.clearance;
  p_.duty = std::clamp(p_.duty, 0.05, 0.95);
  if (!(p_.period_s > 0.0)) p_.period_s = 1.2;
}

double ScriptedTripod::phase(int leg, double t) const {
  // Tripod A = L1, L3, R2 starts supporting; tripod B = L2, R1, R3 half a period later.
  // The cycle is shifted by half a support so that at t = 0 tripod A is mid-support and
  // tripod B mid-recovery: both have their feet at offset 0, the standing pose.
  const bool group_b = leg == 1 || leg == 3 || leg == 5;
  const double ph = t / p_.period_s + (group_b ? 0.5 : 0.0) + 0.5 * p_.duty;
  return ph - std::floor(ph);
}

model::LegJoints ScriptedTripod::joints(int leg, double t) const {
  const double ramp =
      p_.ramp_periods > 0.0 ? std::clamp(t / (p_.ramp_periods * p_.period_s), 0.0, 1.0) : 1.0;
  const double stride = p_.stride * ramp * p_.direction;
  const double lift = p_.step_height * ramp;
  const double ph = phase(leg, t);
  if (ph < p_.duty) {
    const double u = ph / p_.duty;
    return model::stance_joints(m_, leg, stride * (0.5 - u), p_.clearance);
  }
  const double u = (ph - p_.duty) / (1.0 - p_.duty);
  const double height = lift * std::sin(std::numbers::pi * u);
  return model::lifted_joints(m_, leg, stride * (u - 0.5), p_.clearance, height);
}

std::array<LegCommand, model::kNumLegs> ScriptedTripod::commands(double t) const {
  std::array<LegCommand, model::kNumLegs> out{};
  for (int leg = 0; leg < model::kNumLegs; ++leg) {
    out[static_cast<std::size_t>(leg)] = full_power_command(m_, joints(leg, t));
  }
  return out;
}

}  // namespace hannibal::physics
