// The paper's own claims about the emergent gaits (§6.3, figures 9–11), measured from the
// telemetry of real cluster runs: `hannibal launch` with nine processes over DDS, Bullet
// physics, the I²C bus emulator and the seven behaviour networks, in lockstep.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "hannibal/launcher/analysis.hpp"
#include "hannibal/launcher/inprocess.hpp"
#include "hannibal/scenario/parse.hpp"

using namespace hannibal;
using launcher::Table;

namespace {

constexpr double kStage = 0.6;

struct GaitRun {
  Table tel;
  launcher::InProcessResult result;
};

// Runs the scenario on the cluster and returns its telemetry.
GaitRun run(const std::string& yaml, const std::string& name) {
  const std::filesystem::path base = std::filesystem::path(HANNIBAL_TEST_OUT);
  std::filesystem::create_directories(base);
  const std::filesystem::path file = base / (name + ".yaml");
  const std::filesystem::path dir = base / name;
  std::filesystem::remove_all(dir);
  std::ofstream(file) << "name: " << name << "\n" << yaml;
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string log = (base / (name + ".launcher.log")).string();
    if (freopen(log.c_str(), "w", stdout) == nullptr) _exit(127);
    execl(HANNIBAL_BIN, "hannibal", "launch", file.c_str(), "--out", dir.c_str(), "--no-plots", "--no-progress",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 2) << name << ": launcher status " << status;
  GaitRun r;
  r.tel = launcher::read_csv(dir / "telemetry.csv");
  return r;
}

// One cluster run per gait, shared by every test that examines that gait.
const GaitRun& gait_run(const std::string& gait, double duration) {
  static std::map<std::string, GaitRun> runs;
  auto it = runs.find(gait);
  if (it == runs.end()) {
    it = runs.emplace(gait, run("gait: " + gait + "\nduration_s: " + std::to_string(duration) + "\n", "gait_" + gait)).first;
  }
  return it->second;
}

double x_at(const Table& tel, double t) { return tel.rows.at(static_cast<std::size_t>(std::lround(t * 100)))[tel.index("x")]; }

struct GaitCase {
  const char* gait;
  int m;
  double duration;
};

class GaitProperties : public ::testing::TestWithParam<GaitCase> {
 protected:
  const GaitRun& walk() { return gait_run(GetParam().gait, GetParam().duration); }
  double period() const { return GetParam().m * kStage; }
  // Whole periods after two periods of start-up.
  std::pair<double, double> window() const {
    const double t0 = 2 * period();
    const double n = std::floor((GetParam().duration - t0) / period());
    return {t0, t0 + n * period()};
  }
};

}  // namespace

TEST_P(GaitProperties, DutyFactorIsMMinus2OverM) {
  const auto [t0, t1] = window();
  const double want = (GetParam().m - 2.0) / GetParam().m;
  for (const std::string& leg : launcher::kLegs) {
    EXPECT_NEAR(launcher::duty_factor(walk().tel, leg, t0, t1), want, 0.05) << leg;
  }
}

TEST_P(GaitProperties, ContralateralLegsAreHalfAPeriodApart) {
  const auto [t0, t1] = window();
  for (const auto& [l, r] : {std::pair{"L1", "R1"}, std::pair{"L2", "R2"}, std::pair{"L3", "R3"}}) {
    const double lag = launcher::mean_phase_lag(launcher::recovery_onsets(walk().tel, l, t0, t1),
                                                launcher::recovery_onsets(walk().tel, r, t0, t1), period());
    EXPECT_NEAR(lag * 360.0, 180.0, 15.0) << l << " vs " << r;
  }
}

TEST_P(GaitProperties, SupportingLegsPropelTheBodyAsFarAsTheStridePredicts) {
  const auto [t0, t1] = window();
  const int m = GetParam().m;
  // Each leg moves S backwards over its M-2 support stages, and all supporting legs move
  // together: the body advances S every M-2 stages.
  const double predicted = 0.10 * (t1 - t0) / ((m - 2) * kStage);
  const double covered = x_at(walk().tel, t1) - x_at(walk().tel, t0);
  EXPECT_GE(covered, 0.8 * predicted) << "covered " << covered << " m, predicted " << predicted << " m";
  EXPECT_LE(covered, 1.2 * predicted);
  const launcher::Motion mo = launcher::motion(walk().tel);
  EXPECT_LT(mo.max_abs_roll_deg, 10.0);
  EXPECT_LT(mo.max_abs_pitch_deg, 10.0);
  EXPECT_FALSE(mo.fell);
}

TEST_P(GaitProperties, ProtractionTimeIsConstantAcrossGaits) {
  // §6.3: the oscillator keeps protraction (recovery) time constant: two stages.
  const auto [t0, t1] = window();
  for (const std::string& leg : launcher::kLegs) {
    const double recovery_fraction = 1.0 - launcher::duty_factor(walk().tel, leg, t0, t1);
    EXPECT_NEAR(recovery_fraction * period(), 2 * kStage, 0.1) << leg;
  }
}

INSTANTIATE_TEST_SUITE_P(Gaits, GaitProperties,
                         ::testing::Values(GaitCase{"tripod", 4, 24.0}, GaitCase{"ripple", 6, 30.0},
                                           GaitCase{"slow_wave", 12, 44.0}),
                         [](const auto& p) { return std::string(p.param.gait); });

class WaveGaits : public GaitProperties {};

TEST_P(WaveGaits, ProtractionRunsFromPosteriorToAnterior) {
  const auto [t0, t1] = window();
  for (const char* side : {"L", "R"}) {
    const std::string rear = std::string(side) + "3";
    const std::string mid = std::string(side) + "2";
    const std::string front = std::string(side) + "1";
    const auto onsets_rear = launcher::recovery_onsets(walk().tel, rear, t0, t1);
    const double to_mid = launcher::mean_phase_lag(onsets_rear, launcher::recovery_onsets(walk().tel, mid, t0, t1), period());
    const double to_front =
        launcher::mean_phase_lag(onsets_rear, launcher::recovery_onsets(walk().tel, front, t0, t1), period());
    EXPECT_GT(to_mid, 0.05) << side;
    EXPECT_GT(to_front, to_mid) << side << ": rear -> middle " << to_mid << ", rear -> front " << to_front;
    EXPECT_LT(to_front, 0.95) << side;
  }
}

TEST_P(WaveGaits, NoLegProtractsUntilTheLegBehindSupports) {
  const auto [t0, t1] = window();
  const Table& tel = walk().tel;
  const std::size_t ti = tel.index("t");
  for (const auto& [front, behind] :
       {std::pair{"L1", "L2"}, std::pair{"L2", "L3"}, std::pair{"R1", "R2"}, std::pair{"R2", "R3"}}) {
    const std::size_t fi = tel.index(std::string(front) + "_recovery");
    const std::size_t bi = tel.index(std::string(behind) + "_recovery");
    int onsets = 0;
    for (std::size_t k = 1; k < tel.size(); ++k) {
      const auto& r = tel.rows[k];
      if (r[ti] < t0 || r[ti] >= t1) continue;
      if (tel.rows[k - 1][fi] < 0.5 && r[fi] > 0.5) {
        ++onsets;
        EXPECT_LT(r[bi], 0.5) << front << " lifted at t=" << r[ti] << " while " << behind << " was recovering";
      }
    }
    EXPECT_GE(onsets, 2) << front;
  }
}

INSTANTIATE_TEST_SUITE_P(Gaits, WaveGaits, ::testing::Values(GaitCase{"ripple", 6, 30.0}, GaitCase{"slow_wave", 12, 44.0}),
                         [](const auto& p) { return std::string(p.param.gait); });

TEST(GaitSpeed, TripodIsFasterThanRippleIsFasterThanSlowWave) {
  std::map<std::string, double> speed;
  for (const auto& [gait, duration] : {std::pair{"tripod", 24.0}, std::pair{"ripple", 30.0}, std::pair{"slow_wave", 44.0}}) {
    const GaitRun& r = gait_run(gait, duration);
    speed[gait] = (x_at(r.tel, 24.0) - x_at(r.tel, 8.0)) / 16.0;
  }
  EXPECT_GT(speed["tripod"], speed["ripple"]);
  EXPECT_GT(speed["ripple"], speed["slow_wave"]);
  EXPECT_GT(speed["slow_wave"], 0.005);
}

TEST(GaitTransitions, SettleWithinOnePeriodWithoutAFall) {
  // Figure 11: slow wave -> ripple -> tripod.
  const GaitRun r = run("gait: slow_wave\nduration_s: 36\ncommands:\n  - {t: 12, gait: ripple}\n  - {t: 24, gait: tripod}\n",
                    "transitions");
  const launcher::Motion mo = launcher::motion(r.tel);
  EXPECT_FALSE(mo.fell);
  EXPECT_LT(mo.max_abs_roll_deg, 10.0);
  EXPECT_LT(mo.max_abs_pitch_deg, 10.0);
  for (const auto& [t_change, m] : {std::pair{12.0, 6}, std::pair{24.0, 4}}) {
    // One new period to settle (the activate-phasing agent may wait up to a stage for a
    // leg in stage 1), then the new gait's duty factor and phase relations hold.
    const double period = m * kStage;
    const double t0 = t_change + period + kStage;
    const double t1 = t0 + 2 * period;
    for (const std::string& leg : launcher::kLegs) {
      EXPECT_NEAR(launcher::duty_factor(r.tel, leg, t0, t1), (m - 2.0) / m, 0.05) << leg << " after t=" << t_change;
    }
    const double lag = launcher::mean_phase_lag(launcher::recovery_onsets(r.tel, "L2", t0, t1),
                                                launcher::recovery_onsets(r.tel, "R2", t0, t1), period);
    EXPECT_NEAR(lag * 360.0, 180.0, 15.0) << "after t=" << t_change;
    // The stages-per-period column shows the new M.
    EXPECT_EQ(r.tel.rows.at(static_cast<std::size_t>(t0 * 100))[r.tel.index("M")], m);
  }
}

TEST(Steering, PositiveTurnTurnsLeftNegativeTurnsRight) {
  const GaitRun left = run("gait: tripod\nduration_s: 12\nturn: 0.5\n", "turn_left");
  const GaitRun right = run("gait: tripod\nduration_s: 12\nturn: -0.5\n", "turn_right");
  EXPECT_GT(launcher::motion(left.tel).heading_change_deg, 20.0);
  EXPECT_LT(launcher::motion(right.tel).heading_change_deg, -20.0);
}

TEST(Steering, BackwardWalkingMovesTheBodyBackward) {
  const GaitRun r = run("gait: tripod\nduration_s: 12\ndirection: backward\n", "backward");
  const launcher::Motion mo = launcher::motion(r.tel);
  EXPECT_LT(mo.distance_m, -0.5);
  EXPECT_LT(std::abs(mo.heading_change_deg), 10.0);
}

TEST(Stand, AllLegsSupportAndTheBodyStaysPut) {
  const GaitRun r = run("gait: stand\nduration_s: 5\n", "stand");
  const launcher::Motion mo = launcher::motion(r.tel);
  EXPECT_LT(std::abs(mo.distance_m), 0.005);
  for (const std::string& leg : launcher::kLegs) {
    EXPECT_DOUBLE_EQ(launcher::duty_factor(r.tel, leg, 0.5, 5.0), 1.0) << leg;
    EXPECT_GT(launcher::contact_fraction(r.tel, leg, 0.5, 5.0), 0.99) << leg;
  }
}

TEST(Hosting, CentralisedAndDistributedRunTheSameBehaviourCode) {
  const scenario::Scenario s = scenario::parse_scenario("gait: ripple\nduration_s: 12\n", "hosting.yaml");
  const auto dir = std::filesystem::path(HANNIBAL_TEST_OUT);
  const auto d = launcher::run_inprocess(s, {.hosting = launcher::Hosting::distributed, .out_dir = dir / "h_dist"});
  const auto c = launcher::run_inprocess(s, {.hosting = launcher::Hosting::centralised, .out_dir = dir / "h_cent"});
  EXPECT_EQ(d.afsm_count, c.afsm_count);
  EXPECT_GT(d.bus_frames, 0u) << "distributed wires cross the bus";
  EXPECT_EQ(c.bus_frames, 0u) << "centralised wires never touch the bus";
  const Table td = launcher::read_csv(dir / "h_dist" / "telemetry.csv");
  const Table tc = launcher::read_csv(dir / "h_cent" / "telemetry.csv");
  // Same gait either way: the bus only delays inter-leg messages by a tick or two.
  for (const std::string& leg : launcher::kLegs) {
    EXPECT_NEAR(launcher::duty_factor(td, leg, 7.2, 10.8), launcher::duty_factor(tc, leg, 7.2, 10.8), 0.02) << leg;
  }
  EXPECT_NEAR(launcher::motion(td).distance_m, launcher::motion(tc).distance_m, 0.05);
}
