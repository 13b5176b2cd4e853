// The coupling table of figure 9 (controller::kGaits, coupled_clock) and the gaits it
// produces when the whole network runs: phase offsets, stages 1..M, duty factor (M-2)/M.
#include <array>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "rig.hpp"

using namespace ctl_test;

namespace {

int mod(int a, int m) {
  return ((a % m) + m) % m;
}

const hc::GaitTable& gait(int m) {
  for (const hc::GaitTable& g : hc::kGaits) {
    if (g.m == m) return g;
  }
  throw std::out_of_range("no gait with M=" + std::to_string(m));
}

// Figure 9, the L3 coupling agent's outputs, by leg name as the paper writes them.
const std::map<int, std::map<std::string, int>> kFigure9 = {
    {12, {{"L3", 1}, {"L2", 11}, {"L1", 9}, {"R3", 7}, {"R2", 5}, {"R1", 3}}},  // slow wave
    {6, {{"L3", 1}, {"L2", 5}, {"L1", 3}, {"R3", 4}, {"R2", 2}, {"R1", 6}}},    // ripple
    {4, {{"L3", 1}, {"L2", 3}, {"L1", 1}, {"R3", 3}, {"R2", 1}, {"R1", 3}}},    // tripod
};

int clock_of(const hc::GaitTable& g, int leg) {
  return g.clock[static_cast<std::size_t>(leg)];
}

std::array<int, 6> clocks(const Rig& r) {
  std::array<int, 6> c{};
  for (std::size_t i = 0; i < 6; ++i)
    c[i] = r.value(hc::names::leg_actuator(hc::kLegHosts[i], "clock"));
  return c;
}

}  // namespace

TEST(Figure9, ThreeGaitsWithFourSixAndTwelveStages) {
  ASSERT_EQ(hc::kGaits.size(), 3u);
  EXPECT_EQ(hc::kGaits[0].m, 12);  // slow wave
  EXPECT_EQ(hc::kGaits[1].m, 6);   // ripple
  EXPECT_EQ(hc::kGaits[2].m, 4);   // tripod
}

TEST(Figure9, ReinitialisationValuesForEveryLeg) {
  for (const auto& [m, legs] : kFigure9) {
    for (const auto& [leg, clock] : legs) {
      EXPECT_EQ(gait(m).clock[leg_index(leg)], clock) << "M=" << m << " leg " << leg;
    }
  }
}

// §6.3: contralateral legs 180° apart; on each side the hind, middle and fore legs step one
// recovery (two stages) after each other, posterior to anterior.
TEST(Figure9, PhaseRelations) {
  const std::array<std::array<std::string_view, 3>, 2> sides = {
      {{"L3", "L2", "L1"}, {"R3", "R2", "R1"}}};
  for (const hc::GaitTable& g : hc::kGaits) {
    for (std::string_view seg : {"1", "2", "3"}) {
      const int l = g.clock[leg_index("L" + std::string(seg))];
      const int r = g.clock[leg_index("R" + std::string(seg))];
      EXPECT_EQ(mod(l - r, g.m), g.m / 2) << "M=" << g.m << " segment " << seg;
    }
    for (const auto& side : sides) {
      for (std::size_t k = 0; k + 1 < side.size(); ++k) {
        const int behind = g.clock[leg_index(side[k])];
        const int ahead = g.clock[leg_index(side[k + 1])];
        EXPECT_EQ(mod(behind - ahead, g.m), 2)
            << "M=" << g.m << " " << side[k] << " -> " << side[k + 1];
      }
    }
  }
}

TEST(Figure9, CoupledClockIsRelativeToTheReferenceLeg) {
  for (const hc::GaitTable& g : hc::kGaits) {
    for (int ref = 0; ref < 6; ++ref) {
      for (int ref_clock = 1; ref_clock <= g.m; ++ref_clock) {
        for (int leg = 0; leg < 6; ++leg) {
          const int c = hc::coupled_clock(g.m, ref, ref_clock, leg);
          ASSERT_GE(c, 1);
          ASSERT_LE(c, g.m);
          // Same offset to the reference as in the table.
          EXPECT_EQ(mod(c - ref_clock, g.m), mod(clock_of(g, leg) - clock_of(g, ref), g.m))
              << "M=" << g.m << " ref " << ref << " at " << ref_clock << " leg " << leg;
        }
        EXPECT_EQ(hc::coupled_clock(g.m, ref, ref_clock, ref), ref_clock);
      }
    }
    // The table itself is what L3 at 1 hands out (figure 9).
    for (int leg = 0; leg < 6; ++leg)
      EXPECT_EQ(hc::coupled_clock(g.m, 2, 1, leg), clock_of(g, leg));
  }
  EXPECT_EQ(hc::coupled_clock(5, 2, 1, 0), 0);  // no such gait
  EXPECT_EQ(hc::coupled_clock(0, 2, 1, 0), 0);
  // A standing leg (clock 0) counts as stage 1; a clock beyond M as M.
  EXPECT_EQ(hc::coupled_clock(6, 2, 0, 0), 3);
  EXPECT_EQ(hc::coupled_clock(6, 2, 9, 2), 6);
}

// The whole network started from standing: L3 leads, every leg runs through 1..M one stage
// each, keeps the table's offsets, and supports (M-2)/M of the time.
class GaitRun : public ::testing::TestWithParam<int> {};

TEST_P(GaitRun, StagesOffsetsAndDutyFactor) {
  const int m = GetParam();
  Rig r = robot_rig();
  r.run_to(0.5);
  for (int c : clocks(r)) EXPECT_EQ(c, 0) << "standing before the gait command";
  r.sensor_once(hc::names::kBodyGait, static_cast<hb::Value>(m));
  r.step();
  const double t0 = r.t();
  EXPECT_EQ(r.value(hc::names::kBodyStages), m);
  // M and the activation reach the legs a tick later (delayed wires), the re-inits of
  // the other legs one more tick later.
  r.step();
  EXPECT_EQ(clocks(r)[leg_index("L3")], 1) << "from standing the L3 coupling agent leads";
  const double stage = r.params().stage_s;
  const int ticks_per_stage = static_cast<int>(std::lround(stage / r.params().tick_s));
  std::array<int, 6> support_ticks{};
  // Two whole periods from the first boundary after the command.
  r.run_to(std::ceil(t0 / stage) * stage);
  std::array<int, 6> previous = clocks(r);
  int ticks = 0;
  const int total = 2 * m * ticks_per_stage;
  for (; ticks < total; ++ticks) {
    r.step();
    if (HasFatalFailure()) return;
    const std::array<int, 6> c = clocks(r);
    const bool boundary = ticks % ticks_per_stage == 0;
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_EQ(mod(c[i] - c[2], m), mod(gait(m).clock[i] - gait(m).clock[2], m))
          << "M=" << m << " leg " << hc::kLegHosts[i] << " t=" << r.t();
      EXPECT_EQ(c[i], boundary ? previous[i] % m + 1 : previous[i])
          << "leg " << hc::kLegHosts[i] << " t=" << r.t();
      // The io layer (and the gait plot) calls clock 1 and 2 the recovery phase.
      if (c[i] >= 3) ++support_ticks[i];
    }
    previous = c;
  }
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(support_ticks[i] * m, (m - 2) * total)
        << "duty factor of " << hc::kLegHosts[i] << " M=" << m;
  }
}

INSTANTIATE_TEST_SUITE_P(Gaits, GaitRun, ::testing::Values(12, 6, 4),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return "M" + std::to_string(i.param);
                         });

// Figure 11: a new M re-phases the running legs to the new gait's table.
TEST(GaitTransition, EveryChangeEndsInTheNewTable) {
  Rig r = robot_rig();
  r.run_to(0.1);
  double t = 0.1;
  for (int m : {12, 6, 4, 12, 4, 6}) {
    r.sensor_once(hc::names::kBodyGait, static_cast<hb::Value>(m));
    // Going slower waits for a leg to reach stage 1 (up to a period), then re-phases.
    t += (2 * m + 2) * r.params().stage_s + 0.05;
    r.run_to(t);
    if (HasFatalFailure()) return;
    const std::array<int, 6> c = clocks(r);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_GE(c[i], 1);
      EXPECT_LE(c[i], m);
      EXPECT_EQ(mod(c[i] - c[2], m), mod(gait(m).clock[i] - gait(m).clock[2], m))
          << "M=" << m << " leg " << hc::kLegHosts[i] << " t=" << r.t();
    }
  }
}
