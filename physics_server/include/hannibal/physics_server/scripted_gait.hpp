// A scripted open-loop tripod gait built from the model's kinematics helpers: the proof
// that the model can walk (tests, benchmark) — not the paper's controller.
//
// Tripods: A = {L1, R2, L3}, B = {R1, L2, R3}, half a period apart. Within a period a
// leg supports for `duty` of the time, its foot moving in a straight line from AEP to
// PEP at the nominal clearance, then recovers: lifted by step_height·sin(πu) while it
// moves back to the AEP. Stride and lift grow from zero over the first period so the
// gait starts from the standing pose.
#pragma once

#include <array>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hannibal::physics {

struct TripodParams {
  double period_s = 1.2;      // one step cycle
  double duty = 0.5;          // supporting fraction of the cycle
  double stride = -1.0;       // m; < 0: model.stride
  double step_height = -1.0;  // m; < 0: model.step_height
  double clearance = -1.0;    // m; < 0: model.clearance
  double direction = 1.0;     // +1 forward, -1 backward
  double ramp_periods = 1.0;  // stride and lift grow linearly over this many periods
};

class ScriptedTripod {
 public:
  explicit ScriptedTripod(const model::RobotModel& m, const TripodParams& p = {});
  // Joint targets of a leg at time t since the start of the gait.
  model::LegJoints joints(int leg, double t) const;
  // Commands for all six legs at time t (full velocity and force limits).
  std::array<LegCommand, model::kNumLegs> commands(double t) const;
  // Phase of a leg in [0, 1): [0, duty) supporting, [duty, 1) recovering.
  double phase(int leg, double t) const;
  const TripodParams& params() const noexcept { return p_; }

 private:
  model::RobotModel m_;
  TripodParams p_;
};

}  // namespace hannibal::physics
