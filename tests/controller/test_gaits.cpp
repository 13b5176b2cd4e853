// The coupling table of figure 9 (controller::kGaits, coupled_clock) and the gaits it
// produces when the whole network runs: phase offsets, stages 1..M, duty factor (M-2)/M.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <ostream>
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

// The five-legged gait: with the leg out left aside, each table gives the other five
// every clock 1..M once (two legs in the air at every stage), and coupled_clock keeps its
// offsets from whichever leg is the reference, the leg out included (it may be the one
// activated). Without a leg out there is no such gait.
TEST(FiveLegged, EveryStageHasTwoLegsInTheAirAndTheCoupledClockKeepsTheTable) {
  const int m = hc::kFiveLeggedStages;
  for (std::size_t out = 0; out < 6; ++out) {
    const std::array<int, 6>& table = hc::kFiveLegged[out];
    const auto at = [&](int leg) { return table[static_cast<std::size_t>(leg)]; };
    std::array<int, hc::kFiveLeggedStages + 1> count{};
    for (std::size_t leg = 0; leg < 6; ++leg) {
      if (leg == out) continue;
      ASSERT_GE(table[leg], 1);
      ASSERT_LE(table[leg], m);
      ++count[static_cast<std::size_t>(table[leg])];
    }
    for (int c = 1; c <= m; ++c)
      EXPECT_EQ(count[static_cast<std::size_t>(c)], 1) << "out " << out << " clock " << c;
    for (int ref = 0; ref < 6; ++ref) {
      for (int ref_clock = 1; ref_clock <= m; ++ref_clock) {
        for (int leg = 0; leg < 6; ++leg) {
          const int c = hc::coupled_clock(m, ref, ref_clock, leg, static_cast<int>(out));
          EXPECT_EQ(mod(c - ref_clock, m), mod(at(leg) - at(ref), m))
              << "out " << out << " ref " << ref << " at " << ref_clock << " leg " << leg;
        }
      }
    }
  }
  EXPECT_EQ(hc::coupled_clock(m, 2, 1, 0), 0);
  EXPECT_EQ(hc::coupled_clock(m, 2, 1, 0, 6), 0);
  EXPECT_EQ(hc::coupled_clock(4, 2, 1, 1, 1), 3) << "the other gaits do not look at the leg out";
}

// The activation frame carries the leg out with M = 5 in one 16-bit message; every other
// gait's activation is M alone, the value it had before. A value the body cannot send (a
// flipped bit) activates nothing.
TEST(FiveLegged, TheActivationCarriesTheLegOutWithMInOneMessage) {
  for (const hc::GaitTable& g : hc::kGaits) {
    EXPECT_EQ(hc::encode_gait_activation(g.m, -1), g.m);
    EXPECT_EQ(hc::encode_gait_activation(g.m, 2), g.m) << "only M = 5 has a leg out";
    EXPECT_EQ(hc::decode_gait_activation(static_cast<hb::Value>(g.m)),
              (hc::GaitActivation{g.m, -1}));
  }
  for (int out = 0; out < 6; ++out) {
    const hb::Value v = hc::encode_gait_activation(hc::kFiveLeggedStages, out);
    EXPECT_GT(v, 0);
    EXPECT_EQ(hc::decode_gait_activation(v), (hc::GaitActivation{hc::kFiveLeggedStages, out}));
  }
  EXPECT_EQ(hc::encode_gait_activation(0, -1), 0);
  EXPECT_EQ(hc::decode_gait_activation(0).m, 0) << "stand";
  EXPECT_EQ(hc::decode_gait_activation(hc::kFiveLeggedStages).m, 0) << "M = 5 without a leg out";
  EXPECT_EQ(hc::decode_gait_activation(4 | (2 << hc::kActivationOutShift)).m, 0)
      << "a leg out with the tripod";
  EXPECT_EQ(hc::decode_gait_activation(5 | (7 << hc::kActivationOutShift)).m, 0) << "no leg 6";
  EXPECT_EQ(hc::decode_gait_activation(static_cast<hb::Value>(4 | 0x4000)).m, 0);
  EXPECT_EQ(hc::decode_gait_activation(-4).m, 0);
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

// Figure 11, §6.3: every change between the three gaits, commanded on every tick of a
// period of the old gait. The old gait runs on until the activate-phasing agent sees a leg
// enter stage 1 (at most a stage: every gait starts a recovery at least every other stage),
// then the coupling agent re-phases every leg to the new gait's table. No stretch of more
// than a stage may hold all six legs in support (clock >= 3): going slower used to wait
// for a clock counting to the new, larger M to reach 1 again (up to 8 stages).
struct Change {
  int from;
  int to;
};

void PrintTo(const Change& c, std::ostream* os) {
  *os << "M=" << c.from << " -> M=" << c.to;
}

class GaitTransition : public ::testing::TestWithParam<Change> {};

TEST_P(GaitTransition, RephasesWithinAStageAndNeverStandsStill) {
  const Change change = GetParam();
  Rig walking = robot_rig();
  const double stage = walking.params().stage_s;
  const double tick = walking.params().tick_s;
  walking.run_to(0.1);
  walking.sensor_once(hc::names::kBodyGait, static_cast<hb::Value>(change.from));
  walking.run_to(0.1 + change.from * stage);  // one period of the old gait
  const int offsets = static_cast<int>(std::lround(change.from * stage / tick));
  // Per command time: the longest all-support stretch (ticks) and whether the table held.
  int worst_all_support = 0;
  double worst_at = 0.0;
  int unsettled = 0;
  std::string first_unsettled;
  for (int k = 0; k < offsets; ++k) {
    Rig r = walking;
    r.run_to(walking.t() + tick * k);
    r.sensor_once(hc::names::kBodyGait, static_cast<hb::Value>(change.to));
    const double t_command = r.t() + tick;  // read on the next tick
    // A stage of waiting, the stage-1 report, the activation and the re-inits (a tick each).
    const double t_settled = t_command + stage + 5 * tick;
    const double t_end = t_settled + change.to * stage;
    int all_support = 0;
    bool settled = true;
    while (r.t() < t_end - 1e-9) {
      r.step();
      if (HasFatalFailure()) return;
      const std::array<int, 6> c = clocks(r);
      const bool standing = std::all_of(c.begin(), c.end(), [](int x) { return x >= 3; });
      all_support = standing ? all_support + 1 : 0;
      if (all_support > worst_all_support) {
        worst_all_support = all_support;
        worst_at = t_command;
      }
      if (r.t() < t_settled || !settled) continue;
      bool ok = r.value(hc::names::kBodyStages) == change.to;
      for (std::size_t i = 0; i < 6; ++i) {
        ok = ok && c[i] >= 1 && c[i] <= change.to &&
             mod(c[i] - c[2], change.to) ==
                 mod(gait(change.to).clock[i] - gait(change.to).clock[2], change.to);
      }
      if (!ok) {
        settled = false;
        if (unsettled++ == 0)
          first_unsettled = "commanded at t=" + std::to_string(t_command) +
                            ", out of the table at t=" + std::to_string(r.t());
      }
    }
  }
  EXPECT_LE(worst_all_support * tick, stage + 1e-9)
      << "every leg in support for " << worst_all_support * tick
      << " s (commanded at t=" << worst_at << ")";
  EXPECT_EQ(unsettled, 0) << "of " << offsets << " command times; the first " << first_unsettled;
}

INSTANTIATE_TEST_SUITE_P(AllSix, GaitTransition,
                         ::testing::Values(Change{12, 6}, Change{6, 4}, Change{12, 4}, Change{4, 6},
                                           Change{6, 12}, Change{4, 12}),
                         [](const ::testing::TestParamInfo<Change>& i) {
                           return "M" + std::to_string(i.param.from) + "_to_M" +
                                  std::to_string(i.param.to);
                         });
