// The model can walk: a scripted tripod built from the model's kinematics helpers moves
// the robot forward on flat ground without falling. The controllers rely on this.
#include <cmath>

#include <gtest/gtest.h>

#include "hannibal/physics_server/scripted_gait.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;
namespace hs = hannibal::scenario;

namespace {

struct Walk {
  double distance, lateral, max_roll, max_pitch, min_clearance, yaw;
};

Walk walk(const hp::TripodParams& p, double seconds,
          const std::vector<hs::TerrainFeature>& terrain = {}) {
  const hm::RobotModel& m = hm::kHannibal;
  hp::World w(m, hs::PhysicsConfig{}, terrain, 1);
  const hp::ScriptedTripod gait(m, p);
  Walk r{0, 0, 0, 0, 1, 0};
  const auto ticks = static_cast<int>(std::lround(seconds / 0.01));
  for (int i = 0; i < ticks; ++i) {
    const auto cmds = gait.commands(w.sim_time());
    for (int leg = 0; leg < hm::kNumLegs; ++leg) {
      EXPECT_EQ(w.set_leg_command(leg, cmds[static_cast<std::size_t>(leg)]),
                hp::CommandStatus::accepted);
    }
    w.step_tick(0.01);
    const hp::Telemetry t = w.telemetry();
    r.max_roll = std::max(r.max_roll, std::abs(t.roll));
    r.max_pitch = std::max(r.max_pitch, std::abs(t.pitch));
    r.min_clearance = std::min(r.min_clearance, w.body_clearance());
  }
  const hp::Telemetry t = w.telemetry();
  r.distance = t.x;
  r.lateral = t.y;
  r.yaw = t.yaw;
  return r;
}

constexpr double kDeg = 3.14159265358979323846 / 180.0;

}  // namespace

TEST(Gait, ScriptedTripodWalksForward) {
  // 1.2 s cycle, 0.10 m stride, duty 0.5: ideally stride / (duty · period) = 0.167 m/s
  // once the stride has ramped up over the first cycle.
  const Walk r = walk({}, 8.0);
  EXPECT_GT(r.distance, 0.9);
  EXPECT_LT(r.distance, 1.4);  // no faster than the feet allow
  EXPECT_LT(std::abs(r.lateral), 0.05);
  EXPECT_LT(std::abs(r.yaw), 5 * kDeg);
  EXPECT_LT(r.max_roll, 5 * kDeg);
  EXPECT_LT(r.max_pitch, 5 * kDeg);
  EXPECT_GT(r.min_clearance, 0.08);
}

TEST(Gait, ScriptedTripodWalksBackward) {
  hp::TripodParams p;
  p.direction = -1.0;
  const Walk r = walk(p, 4.0);
  EXPECT_LT(r.distance, -0.35);
  EXPECT_GT(r.min_clearance, 0.08);
}

TEST(Gait, ScriptedTripodCrossesPebbles) {
  hs::TerrainFeature rocks;
  rocks.type = hs::TerrainType::rocks;
  rocks.x = 0.3;
  rocks.length = 1.0;
  rocks.width = 0.6;
  rocks.density = 20.0;
  rocks.max_height = 0.01;
  const Walk r = walk({}, 8.0, {rocks});
  EXPECT_GT(r.distance, 0.7);
  EXPECT_LT(r.max_roll, 10 * kDeg);
  EXPECT_LT(r.max_pitch, 10 * kDeg);
}
