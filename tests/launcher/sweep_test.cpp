// `hannibal sweep`: experiment files (grid, ranges, errors with file:line:column), resume,
// aggregation, and whole sweeps in-process and on the cluster.
#include "hannibal/launcher/sweep.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/launcher/analysis.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hl = hannibal::launcher;
using hannibal::scenario::ScenarioError;

namespace {

const std::filesystem::path kOut = std::filesystem::path(HANNIBAL_TEST_OUT);

hl::Experiment parse(const std::string& text) {
  return hl::parse_experiment(text, "exp.yaml", HANNIBAL_SCENARIOS);
}

// The error's position and message, or a failure when the text parses.
ScenarioError parse_error(const std::string& text) {
  try {
    (void)parse(text);
  } catch (const ScenarioError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return ScenarioError("", 0, 0, "", "");
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> lines_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// `hannibal ARGS...` with its output in `log`; -1 if it had to be killed after `limit`.
int run_hannibal(const std::vector<std::string>& args, const std::filesystem::path& log,
                 std::chrono::seconds limit) {
  hannibal::cluster::SpawnOptions options;
  options.stdout_file = options.stderr_file = log;
  options.parent_death_signal = SIGTERM;
  const pid_t pid = hannibal::cluster::spawn(HANNIBAL_BIN, args, options);
  const auto status = hannibal::cluster::wait_exit_for(pid, limit);
  return status ? status->code() : -1;
}

// Processes whose command line mentions `text` (a sweep's output directory).
std::vector<std::string> processes_mentioning(const std::string& text) {
  std::vector<std::string> found;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string pid = entry.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = read_file(entry.path() / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find(text) != std::string::npos && std::to_string(getpid()) != pid)
      found.push_back(pid + ": " + cmd);
  }
  return found;
}

const char* kInlineBase = R"(base:
  name: tiny
  duration_s: 3
  gait: tripod
)";

}  // namespace

// ---- experiment files ----------------------------------------------------------------------

TEST(SweepExperiment, TheGridIsTheProductOfTheAxesTimesTheSeeds) {
  const hl::Experiment e = parse(std::string(kInlineBase) + R"(name: grid
axes:
  bus.latency_ms: [0, 10, 50]
  gait: [tripod, ripple]
seeds: [3, 7]
metrics: [stall_s, bus_utilization_peak]
)");
  EXPECT_EQ(e.name, "grid");
  ASSERT_EQ(e.axes.size(), 2u);
  EXPECT_EQ(e.axes[0].key_path, "bus.latency_ms");
  EXPECT_EQ(e.points.size(), 6u);
  EXPECT_EQ(e.runs.size(), 12u);
  EXPECT_EQ(e.seeds, (std::vector<std::uint64_t>{3, 7}));
  EXPECT_EQ(e.metrics, (std::vector<std::string>{"stall_s", "bus_utilization_peak"}));
  // First axis slowest; readable, unique names.
  EXPECT_EQ(e.points[0].name, "latency_ms-0_gait-tripod");
  EXPECT_EQ(e.points[1].name, "latency_ms-0_gait-ripple");
  EXPECT_EQ(e.points[5].name, "latency_ms-50_gait-ripple");
  EXPECT_EQ(e.runs[11].name, "latency_ms-50_gait-ripple-s7");
  std::set<std::string> names;
  for (const auto& r : e.runs) names.insert(r.name);
  EXPECT_EQ(names.size(), e.runs.size());
  // Each run's scenario is resolved through the scenario parser, with its values and seed.
  const auto s = hannibal::scenario::parse_scenario(e.runs[11].scenario_yaml, "run.yaml");
  EXPECT_DOUBLE_EQ(s.bus.latency_ms, 50.0);
  EXPECT_EQ(s.gait, hannibal::scenario::Gait::ripple);
  EXPECT_EQ(s.seed, 7u);
  EXPECT_DOUBLE_EQ(s.duration_s, 3.0);
}

TEST(SweepExperiment, SeedCountsAreOneToN) {
  const hl::Experiment e = parse(std::string(kInlineBase) + "seeds: 3\n");
  EXPECT_EQ(e.seeds, (std::vector<std::uint64_t>{1, 2, 3}));
  EXPECT_EQ(e.points.size(), 1u);
  EXPECT_EQ(e.runs.size(), 3u);
}

TEST(SweepExperiment, RangesAreLinearOrLogarithmic) {
  const auto lin = hl::range_values(0, 300, 4, false);
  ASSERT_EQ(lin.size(), 4u);
  EXPECT_DOUBLE_EQ(lin[1], 100.0);
  EXPECT_DOUBLE_EQ(lin[3], 300.0);
  const auto log = hl::range_values(5000, 100000, 3, true);
  ASSERT_EQ(log.size(), 3u);
  EXPECT_NEAR(log[1], std::sqrt(5000.0 * 100000.0), 1e-6);
  EXPECT_DOUBLE_EQ(log[2], 100000.0);
  const hl::Experiment e = parse(std::string(kInlineBase) + R"(axes:
  bus.bitrate_bps: {range: {from: 10000, to: 100000, steps: 2, scale: log}}
  bus.loss: {from: 0, to: 0.5, steps: 6}
)");
  ASSERT_EQ(e.axes.size(), 2u);
  EXPECT_TRUE(e.axes[0].log_scale);
  EXPECT_EQ(e.axes[0].values.size(), 2u);
  EXPECT_EQ(e.axes[1].values.size(), 6u);
  EXPECT_EQ(e.axes[1].values[5].text, "0.5");
  EXPECT_EQ(e.runs.size(), 12u);
}

TEST(SweepExperiment, ABaseFileIsRelativeToTheExperiment) {
  const hl::Experiment e = parse("base: flat_ripple.yaml\naxes: {bus.latency_ms: [0, 20]}\n");
  const auto s = hannibal::scenario::parse_scenario(e.runs[1].scenario_yaml, "run.yaml");
  EXPECT_EQ(s.gait, hannibal::scenario::Gait::ripple);
  EXPECT_DOUBLE_EQ(s.bus.latency_ms, 20.0);
}

TEST(SweepExperiment, ErrorsNameTheExperimentFileLineAndColumn) {
  struct Case {
    std::string text;
    int line;
    int column;
    std::string says;
  };
  const std::string b = kInlineBase;
  const std::vector<Case> cases = {
      {b + "metrics: [distance_m, speed]\n", 5, 23, "unknown metric 'speed'"},
      {b + "axes:\n  bus.latency_mss: [0, 10]\n", 6, 3, "unknown key"},
      {b + "axes:\n  bus.loss: [0, 0.5, 2]\n", 6, 22, "bus.loss"},
      {b + "axes:\n  gait: [tripod, canter]\n", 6, 18, "expected one of"},
      {b + "axes:\n  gait.speed: [1]\n", 6, 3, "not a mapping"},
      {b + "axes:\n  bus.loss: {from: 0, to: 1, steps: 0}\n", 6, 37, "integer in [1, 1000]"},
      {b + "axes:\n  bus.latency_ms: {from: 0, to: 10, steps: 3, scale: log}\n", 6, 19,
       "log range"},
      {b + "axes:\n  bus.loss: []\n", 6, 13, "at least one value"},
      {b + "seeds: 0\n", 5, 8, "seeds"},
      {b + "seeds: [1, 1]\n", 5, 12, "listed twice"},
      {b + "colour: red\n", 5, 1, "unknown key"},
      {"base: no_such_file.yaml\n", 1, 7, "cannot read"},
      {"base:\n  duration_s: -1\n", 2, 15, "duration_s"},
      {b + "set: {bus.loss: 3}\n", 5, 17, "bus.loss"},
      // The sweep sets seed and name itself: an axis or a fixed value for them would be
      // silently overridden.
      {b + "axes:\n  seed: [1, 2]\n", 6, 3, "use 'seeds:'"},
      {b + "set: {name: x}\n", 5, 7, "use 'name:'"},
      {b + "set: {bus..loss: 0.1}\n", 5, 7, "key path"},
  };
  for (const Case& c : cases) {
    const ScenarioError e = parse_error(c.text);
    EXPECT_EQ(e.line(), c.line) << e.what() << "\n" << c.text;
    EXPECT_EQ(e.column(), c.column) << e.what() << "\n" << c.text;
    EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("exp.yaml:"), std::string::npos) << e.what();
  }
}

// Point and run names are valid scenario names whatever the values and the file's name.
TEST(SweepExperiment, RunNamesAreValidScenarioNames) {
  const hl::Experiment e =
      parse(std::string(kInlineBase) + "name: a+b c\naxes:\n  bus.bitrate_bps: [1e+5, 2e+4]\n");
  ASSERT_EQ(e.runs.size(), 2u);
  for (const auto& r : e.runs) {
    EXPECT_EQ(r.name.find('+'), std::string::npos) << r.name;
    EXPECT_NO_THROW(hannibal::scenario::parse_scenario(r.scenario_yaml, "run.yaml")) << r.name;
  }
}

TEST(SweepExperiment, AnErrorInABaseFilePointsIntoIt) {
  const auto dir = kOut / "base_file_error";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "bad_base.yaml") << "name: b\nbus:\n  loss: 7\n";
  std::ofstream(dir / "exp.yaml") << "base: bad_base.yaml\n";
  try {
    (void)hl::load_experiment(dir / "exp.yaml");
    FAIL() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("bad_base.yaml:3:9"), std::string::npos) << e.what();
  }
}

// The experiment files the project ships (experiments/*.yaml) load: every run's scenario
// is valid and the name is the file's, so `hannibal sweep` on any of them starts.
TEST(SweepExperiment, EveryShippedExperimentLoads) {
  const std::filesystem::path dir =
      std::filesystem::path(HANNIBAL_SCENARIOS) / ".." / "experiments";
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    try {
      const hl::Experiment e = hl::load_experiment(entry.path());
      EXPECT_EQ(e.name, entry.path().stem().string());
      EXPECT_FALSE(e.runs.empty()) << entry.path();
    } catch (const std::exception& e) {
      ADD_FAILURE() << entry.path() << ": " << e.what();
    }
  }
  EXPECT_GE(files, 8U) << "experiments/ has the shipped experiment files";
}

TEST(SweepExperiment, MetricNamesIncludeEveryBehaviour) {
  EXPECT_TRUE(hl::is_metric("behaviour_events.step_high.activations"));
  EXPECT_TRUE(hl::is_metric("behaviour_events.lean.active_s"));
  EXPECT_FALSE(hl::is_metric("behaviour_events.fly.activations"));
  EXPECT_FALSE(hl::is_metric("behaviour_events.lean"));
  for (const std::string& m : hl::metric_names()) EXPECT_TRUE(hl::is_metric(m)) << m;
}

// ---- resume and aggregation ----------------------------------------------------------------

TEST(SweepResume, OnlyACompleteRunWithTheSameResolvedScenarioIsKept) {
  const auto dir = kOut / "resume_unit";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const hl::Experiment e = parse(std::string(kInlineBase) + "axes: {bus.loss: [0, 0.1]}\n");
  const std::string& yaml = e.runs[0].scenario_yaml;
  EXPECT_FALSE(hl::run_dir_is_complete(dir, yaml, true)) << "empty directory";
  std::ofstream(dir / "scenario.yaml") << yaml;
  std::ofstream(dir / "summary.json") << R"({"complete": false, "in_process": {}})";
  EXPECT_FALSE(hl::run_dir_is_complete(dir, yaml, true)) << "incomplete run";
  std::ofstream(dir / "summary.json") << R"({"complete": true, "in_process": {}})";
  EXPECT_TRUE(hl::run_dir_is_complete(dir, yaml, true));
  EXPECT_FALSE(hl::run_dir_is_complete(dir, yaml, false)) << "ran in-process, cluster asked";
  EXPECT_FALSE(hl::run_dir_is_complete(dir, e.runs[1].scenario_yaml, true)) << "another point";
  std::ofstream(dir / "summary.json") << R"({"complete": true})";
  EXPECT_TRUE(hl::run_dir_is_complete(dir, yaml, false)) << "a cluster run";
  EXPECT_FALSE(hl::run_dir_is_complete(dir, yaml, true)) << "a cluster run, in-process asked";
  std::ofstream(dir / "summary.json") << R"({"complete": tr)";
  EXPECT_FALSE(hl::run_dir_is_complete(dir, yaml, true)) << "truncated summary";
  EXPECT_NE(hl::scenario_hash(e.runs[0].scenario_yaml), hl::scenario_hash(e.runs[1].scenario_yaml));
}

TEST(SweepAggregate, MedianMinMaxIgnoreMissingValues) {
  const double nan = std::nan("");
  const hl::Aggregate odd = hl::aggregate({3.0, 1.0, nan, 2.0});
  EXPECT_EQ(odd.n, 3u);
  EXPECT_DOUBLE_EQ(odd.median, 2.0);
  EXPECT_DOUBLE_EQ(odd.min, 1.0);
  EXPECT_DOUBLE_EQ(odd.max, 3.0);
  const hl::Aggregate even = hl::aggregate({4.0, 1.0, 2.0, 10.0});
  EXPECT_DOUBLE_EQ(even.median, 3.0);
  EXPECT_DOUBLE_EQ(even.max, 10.0);
  const hl::Aggregate none = hl::aggregate({nan});
  EXPECT_EQ(none.n, 0u);
  EXPECT_TRUE(std::isnan(none.median));
}

TEST(SweepMetrics, AStallIsEveryLegInSupportForLongerThanAStage) {
  hl::Table t;
  t.columns = {"t"};
  for (const std::string& leg : hl::kLegs) t.columns.push_back(leg + "_recovery");
  // 0..1 s: L1 recovering; 1..2.5 s: nobody (a 1.5 s stall); 2.5..3 s: R3; 3..3.5 s: nobody.
  for (int i = 0; i < 300; ++i) {
    const double time = i * 0.01;
    std::vector<double> row(t.columns.size(), 0.0);
    row[0] = time;
    if (time < 1.0) row[1] = 1.0;
    if (time >= 2.5) row[6] = 1.0;
    t.rows.push_back(row);
  }
  for (int i = 300; i < 350; ++i) {
    std::vector<double> row(t.columns.size(), 0.0);
    row[0] = i * 0.01;
    t.rows.push_back(row);
  }
  EXPECT_NEAR(hl::stall_s(t, 0.6, 0.0, 10.0), 1.5, 0.011);
  EXPECT_DOUBLE_EQ(hl::stall_s(t, 2.0, 0.0, 10.0), 0.0) << "shorter than the stage";
  EXPECT_NEAR(hl::stall_s(t, 0.3, 2.6, 10.0), 0.49, 0.011) << "only within the window";
  EXPECT_DOUBLE_EQ(hl::stall_s(t, 1.5, 0.0, 10.0), 0.0) << "exactly one stage is no stall";
}

TEST(SweepMetrics, TravelFollowsTheBodysHeadingOnATurnAndIsNegativeBackwards) {
  hl::Table t;
  t.columns = {"t", "x", "y", "z", "roll", "pitch", "yaw"};
  // A quarter circle of radius 2 m, heading along the tangent: the arc is pi m long while
  // the displacement along the start heading is only 2 m.
  constexpr int kRows = 500;
  for (int i = 0; i <= kRows; ++i) {
    const double a = (std::numbers::pi / 2.0) * i / kRows;
    t.rows.push_back({i * 0.01, 2.0 * std::sin(a), 2.0 - 2.0 * std::cos(a), 0.1, 0.0, 0.0, a});
  }
  const hl::Motion forward = hl::motion(t);
  EXPECT_NEAR(forward.travel_m, std::numbers::pi, 1e-3);
  EXPECT_NEAR(forward.distance_m, 2.0, 1e-9);
  // The same path driven backwards (heading pointing away from the motion).
  for (auto& row : t.rows) row[6] += std::numbers::pi;
  EXPECT_NEAR(hl::motion(t).travel_m, -std::numbers::pi, 1e-3);
}

TEST(SweepMetrics, ThePredictionScalesWithTheCentresShareOfATurningStride) {
  hannibal::scenario::Scenario s;
  s.gait = hannibal::scenario::Gait::tripod;
  const double straight = hl::predicted_distance_m(s, 0.0, 10.0);
  EXPECT_GT(straight, 0.0);
  s.turn = 0.5;  // the left stride is halved, the right one whole
  EXPECT_NEAR(hl::predicted_distance_m(s, 0.0, 10.0), 0.5 * straight, 1e-12);
  s.turn = -1.0;  // turning on the spot
  EXPECT_NEAR(hl::predicted_distance_m(s, 0.0, 10.0), 0.0, 1e-12);
}

TEST(SweepMetrics, TheBusPeakIsTheBusiestWholeSecond) {
  const auto dir = kOut / "peak_unit";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "bus_utilization.csv") << "t,utilization\n0,0.2\n1,0.3\n2,0.25\n3,1\n";
  // The run ended 10 ms into its fourth second: one burst filled that tail.
  std::ofstream(dir / "summary.json") << R"({"complete": true, "sim_time_s": 3.01})";
  EXPECT_DOUBLE_EQ(hl::read_run_metrics(dir).values.at("bus_utilization_peak"), 0.3);
  std::ofstream(dir / "summary.json") << R"({"complete": true, "sim_time_s": 4.0})";
  EXPECT_DOUBLE_EQ(hl::read_run_metrics(dir).values.at("bus_utilization_peak"), 1.0)
      << "a whole fourth second counts";
}

TEST(SweepRunLimit, AHungRunIsStoppedAfterAGenerousWallLimit) {
  hannibal::scenario::Scenario s;
  s.duration_s = 20.0;
  EXPECT_DOUBLE_EQ(hl::run_wall_limit_s(s, std::nullopt), 100.0);
  s.mode = hannibal::scenario::Mode::realtime;
  s.lockstep.realtime_factor = 0.5;  // 40 s on the wall
  EXPECT_DOUBLE_EQ(hl::run_wall_limit_s(s, std::nullopt), 140.0);
  EXPECT_DOUBLE_EQ(hl::run_wall_limit_s(s, 7.5), 7.5) << "--run-timeout wins";
}

// ---- whole sweeps --------------------------------------------------------------------------

TEST(SweepInProcess, A2x2SweepWritesRunDirectoriesResultsAndPlotsAndResumes) {
  const auto dir = kOut / "inprocess";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "exp.yaml") << std::string(kInlineBase) + R"(name: two_by_two
axes:
  bus.latency_ms: [0, 40]
  gait: [tripod, ripple]
metrics: [stall_s, bus_utilization, bus_utilization_peak, latency_p99_us, real_time_factor,
          behaviour_events.hold.activations]
)";
  const auto out = dir / "out";
  const int rc = run_hannibal(
      {"sweep", (dir / "exp.yaml").string(), "--out", out.string(), "--in-process", "--jobs", "2"},
      dir / "sweep.log", std::chrono::seconds(240));
  ASSERT_EQ(rc, 0) << read_file(dir / "sweep.log");
  const auto csv = lines_of(out / "results.csv");
  ASSERT_EQ(csv.size(), 1u + 4u) << read_file(out / "results.csv");
  EXPECT_EQ(csv[0],
            "run,bus.latency_ms,gait,seed,complete,passed,distance_m,distance_ratio,fell,stall_s,"
            "bus_utilization,bus_utilization_peak,latency_p99_us,real_time_factor,"
            "behaviour_events.hold.activations");
  const hl::Table table = hl::read_csv(out / "results.csv");
  for (const auto& row : table.rows) {
    EXPECT_EQ(row[table.index("complete")], 1.0);
    EXPECT_GT(row[table.index("distance_m")], 0.0);
    EXPECT_TRUE(std::isfinite(row[table.index("distance_ratio")]));
    EXPECT_GT(row[table.index("bus_utilization_peak")], 0.0);
    EXPECT_GE(row[table.index("bus_utilization_peak")], row[table.index("bus_utilization")]);
  }
  for (const char* run : {"latency_ms-0_gait-tripod-s1", "latency_ms-0_gait-ripple-s1",
                          "latency_ms-40_gait-tripod-s1", "latency_ms-40_gait-ripple-s1"}) {
    for (const char* file : {"summary.json", "telemetry.csv", "bus.csv", "scenario.yaml"})
      EXPECT_TRUE(std::filesystem::exists(out / "runs" / run / file)) << run << "/" << file;
  }
  // The 40 ms bus delays the coupling messages by 40 ms: the latency shows in the table.
  EXPECT_GT(table.rows[2][table.index("latency_p99_us")],
            table.rows[0][table.index("latency_p99_us")]);
  const std::string md = read_file(out / "results.md");
  EXPECT_NE(md.find("| bus.latency_ms | gait | runs | passed |"), std::string::npos) << md;
  EXPECT_EQ(std::count(md.begin(), md.end(), '\n'), 4 + 2 + 4) << md;
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    EXPECT_TRUE(std::filesystem::exists(out / "plots" / "distance_ratio_vs_bus.latency_ms.png"));
  }

  // --resume keeps every complete run: nothing is run again, the results are the same.
  const auto mtime = std::filesystem::last_write_time(out / "runs" / "latency_ms-0_gait-tripod-s1" /
                                                      "summary.json");
  const int rc2 = run_hannibal(
      {"sweep", (dir / "exp.yaml").string(), "--out", out.string(), "--in-process", "--resume"},
      dir / "resume.log", std::chrono::seconds(120));
  ASSERT_EQ(rc2, 0) << read_file(dir / "resume.log");
  EXPECT_NE(read_file(dir / "resume.log").find("4 already complete"), std::string::npos)
      << read_file(dir / "resume.log");
  EXPECT_EQ(mtime, std::filesystem::last_write_time(out / "runs" / "latency_ms-0_gait-tripod-s1" /
                                                    "summary.json"));
  EXPECT_EQ(lines_of(out / "results.csv"), csv);
  // Without --resume an existing sweep is not overwritten.
  EXPECT_EQ(run_hannibal({"sweep", (dir / "exp.yaml").string(), "--out", out.string()},
                         dir / "again.log", std::chrono::seconds(60)),
            2);
}

TEST(SweepInProcess, ABadExperimentExits2BeforeAnythingRuns) {
  const auto dir = kOut / "bad";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "exp.yaml") << std::string(kInlineBase) + "axes:\n  bus.loss: [0, 1.5]\n";
  EXPECT_EQ(run_hannibal({"sweep", (dir / "exp.yaml").string(), "--out", (dir / "out").string(),
                          "--in-process"},
                         dir / "sweep.log", std::chrono::seconds(60)),
            2);
  EXPECT_NE(read_file(dir / "sweep.log").find("exp.yaml:6:17: key 'bus.loss'"), std::string::npos)
      << read_file(dir / "sweep.log");
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

TEST(SweepInProcess, ARunOverItsWallLimitIsStoppedAndCountedIncomplete) {
  const auto dir = kOut / "run_timeout";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // 300 s of sim time takes about 20 s in-process; the limit stops it after 1 s.
  std::ofstream(dir / "exp.yaml") << "base: {duration_s: 300, gait: tripod}\n";
  const auto out = dir / "out";
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(run_hannibal({"sweep", (dir / "exp.yaml").string(), "--out", out.string(),
                          "--in-process", "--no-progress", "--run-timeout", "1"},
                         dir / "sweep.log", std::chrono::seconds(60)),
            1)
      << read_file(dir / "sweep.log");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(15));
  EXPECT_NE(read_file(dir / "sweep.log").find("over its wall limit"), std::string::npos)
      << read_file(dir / "sweep.log");
  const hl::Table results = hl::read_csv(out / "results.csv");
  ASSERT_EQ(results.size(), 1u);
  EXPECT_DOUBLE_EQ(results.column("complete").front(), 0.0);
  EXPECT_TRUE(processes_mentioning(out.string()).empty())
      << "orphans: " << processes_mentioning(out.string()).front();
}

TEST(SweepInProcess, SigintStopsEveryRunAndResumeCompletesTheSweep) {
  const auto dir = kOut / "interrupt";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // Runs long enough (about 0.6 s each) that one is surely running when the signal comes.
  std::ofstream(dir / "exp.yaml") << R"(base: {duration_s: 12, gait: tripod}
axes: {bus.latency_ms: [0, 10, 20, 30]}
)";
  const auto out = dir / "out";
  hannibal::cluster::SpawnOptions options;
  options.stdout_file = options.stderr_file = dir / "sweep.log";
  options.parent_death_signal = SIGTERM;
  const pid_t sweep = hannibal::cluster::spawn(
      HANNIBAL_BIN,
      {"sweep", (dir / "exp.yaml").string(), "--out", out.string(), "--in-process", "--jobs", "1"},
      options);
  // Interrupt once the first run is complete, while the second is running.
  const auto first = out / "runs" / "latency_ms-0-s1" / "summary.json";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!std::filesystem::exists(first) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(std::filesystem::exists(first)) << read_file(dir / "sweep.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(sweep, SIGINT);
  const auto status = hannibal::cluster::wait_exit_for(sweep, std::chrono::seconds(30));
  ASSERT_TRUE(status.has_value()) << "the sweep did not stop";
  EXPECT_EQ(status->code(), 1) << read_file(dir / "sweep.log");
  EXPECT_NE(read_file(dir / "sweep.log").find("interrupted"), std::string::npos);
  // The sweep stopped its running child itself (not only the child's parent-death signal).
  const std::string log = read_file(dir / "sweep.log");
  EXPECT_NE(log.find("stopping 1 run(s)"), std::string::npos) << log;
  // The final progress line counts the run it stopped as incomplete.
  const std::size_t stopping = log.find("stopping 1 run(s)");
  ASSERT_NE(stopping, std::string::npos);
  EXPECT_NE(log.find(" 1 incomplete, 0 running", stopping), std::string::npos) << log;
  EXPECT_TRUE(processes_mentioning(out.string()).empty())
      << "orphans: " << processes_mentioning(out.string()).front();
  // The results so far: every run listed, the interrupted and unstarted ones incomplete.
  const hl::Table partial = hl::read_csv(out / "results.csv");
  ASSERT_EQ(partial.size(), 4u);
  const auto complete = partial.column("complete");
  EXPECT_EQ(complete[0], 1.0);
  EXPECT_LT(std::count(complete.begin(), complete.end(), 1.0), 4);

  const int rc = run_hannibal(
      {"sweep", (dir / "exp.yaml").string(), "--out", out.string(), "--in-process", "--resume"},
      dir / "resume.log", std::chrono::seconds(180));
  ASSERT_EQ(rc, 0) << read_file(dir / "resume.log");
  EXPECT_NE(read_file(dir / "resume.log").find("already complete"), std::string::npos);
  const hl::Table table = hl::read_csv(out / "results.csv");
  ASSERT_EQ(table.size(), 4u);
  for (const auto& row : table.rows) EXPECT_EQ(row[table.index("complete")], 1.0);
}

TEST(SweepCluster, A1x2SweepOnTheClusterCompletesEveryRun) {
  const auto dir = kOut / "cluster";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "exp.yaml") << R"(base: {duration_s: 3, gait: tripod}
axes:
  gait: [tripod]
  bus.latency_ms: [0, 30]
metrics: [bus_utilization, deadline_misses]
)";
  const auto out = dir / "out";
  const int rc = run_hannibal(
      {"sweep", (dir / "exp.yaml").string(), "--out", out.string(), "--jobs", "1", "--no-progress"},
      dir / "sweep.log", std::chrono::seconds(280));
  ASSERT_EQ(rc, 0) << read_file(dir / "sweep.log");
  const hl::Table table = hl::read_csv(out / "results.csv");
  ASSERT_EQ(table.size(), 2u);
  for (const auto& row : table.rows) {
    EXPECT_EQ(row[table.index("complete")], 1.0);
    EXPECT_GT(row[table.index("distance_m")], 0.0);
    EXPECT_GT(row[table.index("bus_utilization")], 0.0);
  }
  for (const char* run : {"gait-tripod_latency_ms-0-s1", "gait-tripod_latency_ms-30-s1"}) {
    const std::string summary = read_file(out / "runs" / run / "summary.json");
    EXPECT_NE(summary.find("\"domain_id\""), std::string::npos) << run;
    EXPECT_EQ(summary.find("\"in_process\""), std::string::npos) << run << ": not on the cluster";
  }
}

// results.csv's fields, a quoted field (the faults column: a YAML list) as one, a doubled
// quote in it as one quote (as sweep_results.cpp writes them). launcher::read_csv reads
// numbers only and drops a row whose cells do not match the header.
std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (ch == '"' && quoted && i + 1 < line.size() && line[i + 1] == '"') {
      fields.back() += '"';
      ++i;
    } else if (ch == '"') {
      quoted = !quoted;
    } else if (ch == ',' && !quoted) {
      fields.emplace_back();
    } else {
      fields.back() += ch;
    }
  }
  return fields;
}

struct Campaign {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> runs;

  std::string text(std::size_t run, const std::string& column) const {
    const auto at = std::find(columns.begin(), columns.end(), column);
    if (at == columns.end()) throw std::runtime_error("results.csv has no column " + column);
    return runs.at(run).at(static_cast<std::size_t>(at - columns.begin()));
  }
  // NaN where the field is empty (no value: a fault not recognised).
  double value(std::size_t run, const std::string& column) const {
    const std::string v = text(run, column);
    return v.empty() ? std::nan("") : std::stod(v);
  }
};

Campaign run_campaign(const std::string& name) {
  const auto dir = kOut / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto experiment =
      std::filesystem::path(HANNIBAL_SCENARIOS).parent_path() / "experiments" / (name + ".yaml");
  const auto out = dir / "out";
  const int rc = run_hannibal({"sweep", experiment.string(), "--out", out.string(), "--in-process",
                               "--jobs", "2", "--no-progress"},
                              dir / "sweep.log", std::chrono::seconds(540));
  EXPECT_EQ(rc, 0) << read_file(dir / "sweep.log");
  // The committed results (experiments/results, the README's fault tables) are this code's:
  // the table rows of results.md, line by line (a campaign has no wall-time column).
  const auto table_rows = [](const std::filesystem::path& md) {
    std::vector<std::string> rows;
    for (const std::string& line : lines_of(md)) {
      if (line.rfind('|', 0) == 0) rows.push_back(line);
    }
    return rows;
  };
  const auto committed = experiment.parent_path() / "results" / (name + ".md");
  const std::vector<std::string> measured = table_rows(out / "results.md");
  const std::vector<std::string> expected = table_rows(committed);
  EXPECT_FALSE(measured.empty());
  EXPECT_EQ(measured.size(), expected.size()) << committed;
  for (std::size_t i = 0; i < std::min(measured.size(), expected.size()); ++i) {
    EXPECT_EQ(measured[i], expected[i])
        << committed << " is stale: copy " << (out / "results.md")
        << " over it and update what the README quotes of it (scripts/fault-table makes the "
           "campaigns' tables)";
  }
  Campaign c;
  const auto lines = lines_of(out / "results.csv");
  if (lines.empty()) return c;
  c.columns = csv_fields(lines[0]);
  for (std::size_t i = 1; i < lines.size(); ++i) {
    c.runs.push_back(csv_fields(lines[i]));
    EXPECT_EQ(c.runs.back().size(), c.columns.size()) << lines[i];
  }
  return c;
}

// The shipped fault campaigns (experiments/fault_matrix*.yaml, the README's fault matrix)
// run whole, in-process: every run completes and none falls; on flat ground the network
// recognises every fault of a sensor, a joint or a process (a partition too: the peers
// hear the leg no more), and each of those runs walks at least 0.3 of the fault-free
// distance (degraded, not stalled), as does bus loss. Bus loss and the faults on behaviour
// wires are inside what no agent senses: they are not recognised, and a ground contact
// stuck at 0 stalls the robot (the README's matrix). On the rough course the fault-free run crosses
// it. And the committed results the README's tables come from are what the campaigns measure now
// (run_campaign).
TEST(SweepCampaign, OnFlatGroundEveryFaultTheLegsSenseIsRecognisedAndNoRunFalls) {
  const Campaign c = run_campaign("fault_matrix");
  ASSERT_EQ(c.runs.size(), 59u);
  ASSERT_EQ(c.text(0, "faults"), "[]") << "the first run is the fault-free one";
  const double free = c.value(0, "distance_m");
  EXPECT_GT(free, 1.4);
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    const std::string faults = c.text(i, "faults");
    SCOPED_TRACE(faults);
    EXPECT_EQ(c.value(i, "complete"), 1.0);
    EXPECT_EQ(c.value(i, "fell"), 0.0);
    const bool wire = faults.find("wire:") != std::string::npos;
    const bool unseen = wire || faults.find("bus:") != std::string::npos;
    if (!wire) {
      EXPECT_GE(c.value(i, "distance_m"), 0.3 * free);
    }
    if (i > 0) {
      EXPECT_EQ(std::isfinite(c.value(i, "fault_latency_s")), !unseen);
    }
  }
}

// Three shipped experiments cheap enough to run whole here (about 10, 30 and 20 s on 2
// cores, no wall-time column): their committed results, which the README quotes, are what
// they measure now (run_campaign). The other experiments take minutes each and are not run.
TEST(SweepCampaign, BusLoadResultsAreCurrent) {
  EXPECT_EQ(run_campaign("bus_load").runs.size(), 16u);
}

TEST(SweepCampaign, BurstLossResultsAreCurrent) {
  EXPECT_EQ(run_campaign("burst_loss").runs.size(), 36u);
}

// And on the obstacle course, with the holds resent (README, random frame loss on rough
// ground): every run up to 40 % loss crosses it.
TEST(SweepCampaign, LossRoughResultsAreCurrent) {
  const Campaign c = run_campaign("loss_rough");
  ASSERT_EQ(c.runs.size(), 12u);
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    SCOPED_TRACE("loss " + c.text(i, "bus.loss") + ", seed " + c.text(i, "seed"));
    EXPECT_EQ(c.value(i, "complete"), 1.0);
    if (c.value(i, "bus.loss") <= 0.4 + 1e-9) {
      EXPECT_EQ(c.value(i, "passed"), 1.0) << "the course is crossed";
    }
  }
}

TEST(SweepCampaign, OnTheRoughCourseNoRunFalls) {
  const Campaign c = run_campaign("fault_matrix_rough");
  ASSERT_EQ(c.runs.size(), 59u);
  ASSERT_EQ(c.text(0, "faults"), "[]") << "the first run is the fault-free one";
  EXPECT_EQ(c.value(0, "passed"), 1.0) << "the fault-free run crosses";
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    SCOPED_TRACE(c.text(i, "faults"));
    EXPECT_EQ(c.value(i, "complete"), 1.0);
    EXPECT_EQ(c.value(i, "fell"), 0.0);
  }
}
