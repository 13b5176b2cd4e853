// Physics as a stage of the tick loop: with `lockstep.actuation_delay_ticks` 0 the command of
// tick k drives the step from t(k); with 1 it drives the step from t(k+1) (the pipelined
// lockstep, docs/architecture.md §3.2), and the telemetry row of tick k is the state at t(k)
// in both.
#include <string>

#include <gtest/gtest.h>

#include "hannibal/physics_server/physics_stage.hpp"
#include "hannibal/physics_server/scripted_gait.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;
namespace hs = hannibal::scenario;
namespace ls = hannibal::lockstep;

namespace {

constexpr double kTick = 0.01;
constexpr std::uint32_t kTicks = 12;
constexpr std::uint32_t kChangedTick = 5;  // the tick whose command differs between runs

// Lift angle of leg L1 read from the sensor frame of every tick 0..kTicks; at kChangedTick
// L1 is commanded `lift_offset` above its standing lift (every other tick: standing).
std::vector<double> lift_per_tick(int delay, double lift_offset) {
  const hs::Scenario s = hs::parse_scenario(
      "name: t\nduration_s: 0.12\nlockstep: {actuation_delay_ticks: " + std::to_string(delay) +
          "}\n",
      "test.yaml");
  hp::PhysicsStage stage(s, {});
  const hm::LegJoints standing = stage.world().joint_positions(0);
  const ls::NodeSet all = ls::NodeSet().set();
  std::vector<double> lift;
  for (std::uint32_t k = 0; k <= kTicks; ++k) {
    const double t = k * kTick;
    const bool last = k == kTicks;
    stage.begin_tick(k, t, all);
    lift.push_back(stage.leg_sensors(0).angle[0]);
    stage.overlap_tick(k, t, last);
    for (int leg = 0; leg < hm::kNumLegs; ++leg) {
      hm::LegJoints q = stage.world().joint_positions(leg);
      if (leg == 0) {
        q = standing;
        if (k == kChangedTick) q[0] += lift_offset;
      }
      EXPECT_EQ(stage.accept_leg(hm::leg_node(leg), hp::full_power_command(hm::kHannibal, q), {}),
                hp::CommandStatus::accepted);
    }
    stage.end_tick(k, t, all, last);
  }
  return lift;
}

// The first tick whose sensed lift differs between the two runs (kTicks + 1 if none).
std::uint32_t first_difference(const std::vector<double>& a, const std::vector<double>& b) {
  for (std::uint32_t k = 0; k < a.size(); ++k) {
    if (a[k] != b[k]) return k;
  }
  return kTicks + 1;
}

TEST(PhysicsStage, WithoutDelayTheCommandOfTickKDrivesTheStepFromTk) {
  const auto still = lift_per_tick(0, 0.0);
  const auto lifted = lift_per_tick(0, 0.2);
  EXPECT_EQ(first_difference(still, lifted), kChangedTick + 1);
}

TEST(PhysicsStage, WithDelayOneTheCommandOfTickKActsFromTheNextTick) {
  const auto still = lift_per_tick(1, 0.0);
  const auto lifted = lift_per_tick(1, 0.2);
  EXPECT_EQ(first_difference(still, lifted), kChangedTick + 2);
}

TEST(PhysicsStage, BothSettingsStepTheSameNumberOfTimes) {
  for (int delay : {0, 1}) {
    const hs::Scenario s = hs::parse_scenario(
        "name: t\nduration_s: 0.05\nlockstep: {actuation_delay_ticks: " + std::to_string(delay) +
            "}\n",
        "test.yaml");
    hp::PhysicsStage stage(s, {});
    const ls::NodeSet all = ls::NodeSet().set();
    for (std::uint32_t k = 0; k <= 5; ++k) {
      stage.begin_tick(k, k * kTick, all);
      stage.overlap_tick(k, k * kTick, k == 5);
      stage.end_tick(k, k * kTick, all, k == 5);
    }
    EXPECT_EQ(stage.world().ticks(), 5U) << "delay " << delay;
  }
}

}  // namespace
