// The body agents (paper §6.2, figure 7; steering), each driven through the body's built
// network: commands as sensor inputs, the legs' reports as bus messages, and what the body
// broadcasts read from its transmit list. The posture agents: test_posture.cpp.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rig.hpp"

using namespace ctl_test;

namespace {

Rig body_rig(const hc::ControllerParams& p = {}) {
  return Rig(hc::build_for_host(p, hc::kBodyHost), p);
}

std::string activate(std::string_view leg) {
  return "body.activate_phasing.activate_" + std::string(leg);
}
std::string stage1(std::string_view leg) {
  return std::string(leg) + ".oscillator.stage1";
}

// Legs whose coupling agent the last tick activated, with the M handed to it.
std::vector<std::pair<std::string, hb::Value>> activated(const Rig& r) {
  std::vector<std::pair<std::string, hb::Value>> out;
  for (std::string_view leg : hc::kLegHosts) {
    if (auto v = r.sent(activate(leg))) out.emplace_back(std::string(leg), *v);
  }
  return out;
}

using Activations = std::vector<std::pair<std::string, hb::Value>>;

}  // namespace

// ---- speed -----------------------------------------------------------------------------

TEST(Speed, BroadcastsMWhenTheGaitChanges) {
  Rig r = body_rig();
  r.step();
  EXPECT_FALSE(r.sent("body.speed.M"));
  r.sensor_once(hc::names::kBodyGait, 6);
  r.step();
  EXPECT_EQ(r.sent("body.speed.M"), hb::Value{6});
  EXPECT_EQ(r.sent_to("body.speed.M"), hb::kBroadcast) << "one message for every oscillator";
  EXPECT_EQ(r.value(hc::names::kBodyStages), 6);
  r.sensor_once(hc::names::kBodyGait, 6);
  r.step();
  EXPECT_FALSE(r.sent("body.speed.M")) << "the same gait again is no news";
  r.sensor_once(hc::names::kBodyGait, 12);
  r.step();
  EXPECT_EQ(r.sent("body.speed.M"), hb::Value{12});
  EXPECT_EQ(r.value(hc::names::kBodyStages), 12);
  r.sensor_once(hc::names::kBodyGait, 0);
  r.step();
  EXPECT_EQ(r.sent("body.speed.M"), hb::Value{0}) << "stand";
}

TEST(Speed, ResendsMToALegThatRejoins) {
  Rig r = body_rig();
  r.sensor_once(hc::names::kBodyGait, 4);
  r.step();
  r.bus("L2.oscillator.hello", 1);  // every leg says hello on its first tick: no news
  r.step();
  EXPECT_FALSE(r.sent("body.speed.M"));
  r.run_to(2.0);
  r.bus("L2.oscillator.hello", 1);  // a restarted leg
  r.step();
  EXPECT_EQ(r.sent("body.speed.M"), hb::Value{4});
  // ... and the activate-phasing agent re-phases every leg from the next stage-1 leg.
  r.bus(stage1("R1"), 1);
  r.step();
  EXPECT_EQ(activated(r), (Activations{{"R1", 4}}));
}

TEST(Speed, AStandingRobotIgnoresHellos) {
  Rig r = body_rig();
  r.run_to(1.0);
  r.bus("L1.oscillator.hello", 1);
  r.step();
  EXPECT_FALSE(r.sent("body.speed.M"));
}

// ---- activate_phasing ------------------------------------------------------------------

TEST(ActivatePhasing, FromStandingL3Leads) {
  Rig r = body_rig();
  r.run_to(0.3);
  r.sensor_once(hc::names::kBodyGait, 12);
  r.step();
  EXPECT_EQ(activated(r), (Activations{{"L3", 12}}));
  r.step();
  EXPECT_TRUE(activated(r).empty());
  // Stand, then walk again: L3 again, whatever was in stage 1.
  r.sensor_once(hc::names::kBodyGait, 0);
  r.step();
  EXPECT_TRUE(activated(r).empty());
  r.bus(stage1("R1"), 1);
  r.sensor_once(hc::names::kBodyGait, 6);
  r.step();
  EXPECT_EQ(activated(r), (Activations{{"L3", 6}}));
}

TEST(ActivatePhasing, PicksTheMostPosteriorLegInStageOne) {
  // Each case: legs that entered stage 1 in the current stage (before the gait change),
  // and the one whose coupling agent is activated.
  const std::vector<std::pair<std::vector<std::string_view>, std::string>> cases = {
      {{"L1", "R2"}, "R2"}, {{"L1", "R1", "L2"}, "L2"}, {{"R3", "L2"}, "R3"}, {{"L3", "R3"}, "L3"},
      {{"R1"}, "R1"},       {{"L1", "R1"}, "L1"}};
  for (const auto& [in_stage1, expected] : cases) {
    Rig r = body_rig();
    r.sensor_once(hc::names::kBodyGait, 12);
    r.step();
    r.run_to(1.2);
    for (std::string_view leg : in_stage1) r.bus(stage1(leg), 1);
    r.run_to(1.4);
    r.sensor_once(hc::names::kBodyGait, 6);
    r.step();
    EXPECT_EQ(activated(r), (Activations{{expected, 6}})) << "expected " << expected;
  }
}

TEST(ActivatePhasing, WaitsForALegToEnterStageOne) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  r.sensor_once(hc::names::kBodyGait, 4);
  r.step();
  r.run_to(1.0);
  r.bus(stage1("L3"), 1);  // entered stage 1 more than a stage before the change: stale
  r.run_to(1.0 + p.stage_s);
  r.sensor_once(hc::names::kBodyGait, 12);
  r.step();
  EXPECT_TRUE(activated(r).empty());
  r.run_to(2.0);
  EXPECT_TRUE(activated(r).empty());
  r.bus(stage1("L1"), 1);
  r.step();
  EXPECT_EQ(activated(r), (Activations{{"L1", 12}}))
      << "the first leg to enter stage 1 under the new M";
  r.bus(stage1("L3"), 1);
  r.step();
  EXPECT_TRUE(activated(r).empty()) << "one activation per new M";
}

namespace {
// The ticks (sim time) up to `to` at which the body broadcast M, and at which it
// activated L3's coupling agent.
struct Starts {
  std::vector<double> m_sent;
  std::vector<double> l3_activated;
};
Starts starts_until(Rig& r, double to, const std::function<void(Rig&)>& each_tick = {}) {
  Starts s;
  while (r.t() < to - 1e-9) {
    if (each_tick) each_tick(r);
    r.step();
    if (r.sent("body.speed.M")) s.m_sent.push_back(r.t());
    if (r.sent(activate("L3"))) s.l3_activated.push_back(r.t());
  }
  return s;
}
}  // namespace

TEST(ActivatePhasing, AStartLostOnTheBusIsSentAgainAfterOnePeriodWithoutAReport) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  r.sensor_once(hc::names::kBodyGait, 4);
  // No leg reports stage 1 (the M broadcast or L3's activation was lost): the start is
  // repeated every period of the gait (4 stages), M and L3's activation together.
  const Starts lost = starts_until(r, 8.0);
  ASSERT_EQ(lost.m_sent.size(), 4u);
  ASSERT_EQ(lost.l3_activated.size(), 4u);
  for (std::size_t i = 1; i < lost.m_sent.size(); ++i) {
    EXPECT_NEAR(lost.m_sent[i] - lost.m_sent[i - 1], 4 * p.stage_s, 0.025) << i;
    EXPECT_NEAR(lost.l3_activated[i], lost.m_sent[i], 1e-9) << "with the activation";
  }
  // A report disarms it: then nothing is repeated, however long the clocks are held.
  r.bus(stage1("L3"), 1);
  const Starts walking = starts_until(r, 20.0);
  EXPECT_TRUE(walking.m_sent.empty());
  EXPECT_TRUE(walking.l3_activated.empty());
}

TEST(ActivatePhasing, AStartThatGetsThroughIsNeverRepeated) {
  hc::ControllerParams p = rig_params();
  Rig r = body_rig(p);
  r.sensor_once(hc::names::kBodyGait, 6);
  r.step();
  r.run_to(0.1);
  r.bus(stage1("L3"), 1);  // L3 started its first recovery
  EXPECT_TRUE(starts_until(r, 15.0).m_sent.empty());
  // A gait change is not a start from standing: no repeat either when the legs are slow
  // to report (held clocks).
  r.sensor_once(hc::names::kBodyGait, 4);
  const Starts change = starts_until(r, 30.0);
  EXPECT_EQ(change.m_sent.size(), 1u) << "the change itself only";
  EXPECT_TRUE(change.l3_activated.empty());
}

// ---- direction and turn ----------------------------------------------------------------

TEST(Steering, DirectionAndTurnAreBroadcastOnChange) {
  Rig r = body_rig();
  struct Case {
    std::string_view sensor, wire;
    std::vector<hb::Value> commands;
    std::vector<bool> sent;
  };
  const std::vector<Case> cases = {
      {hc::names::kBodyDirection,
       "body.direction.out",
       {1, 1, -1, -1, 1},
       {true, false, true, false, true}},
      {hc::names::kBodyTurn,
       "body.turn.out",
       {0, 250, 250, -1000, 0},
       {true, true, false, true, true}},
  };
  for (const Case& c : cases) {
    for (std::size_t k = 0; k < c.commands.size(); ++k) {
      r.sensor_once(c.sensor, c.commands[k]);
      r.step();
      EXPECT_EQ(r.sent(c.wire), c.sent[k] ? std::optional<hb::Value>(c.commands[k]) : std::nullopt)
          << c.wire << " command " << k;
      if (c.sent[k]) {
        EXPECT_EQ(r.sent_to(c.wire), hb::kBroadcast);
      }
    }
  }
}
