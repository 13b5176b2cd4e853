// Run-time fault injection: `hannibal inject` sends a fault over the control topic to a
// running cluster; physics and the bus apply it at its sim time, exactly.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/launcher/analysis.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/transport/config.hpp"

namespace {

// `hannibal ARGS...` with stdout and stderr in `log`; stopped with this test (ctest timeout).
pid_t spawn_hannibal(const std::vector<std::string>& args, const std::filesystem::path& log) {
  hannibal::cluster::SpawnOptions options;
  options.stdout_file = options.stderr_file = log;
  options.parent_death_signal = SIGTERM;
  return hannibal::cluster::spawn(HANNIBAL_BIN, args, options);
}

// The exit code, or -1 if it had to be killed after `limit`.
int wait_exit(pid_t pid, std::chrono::seconds limit) {
  const auto status = hannibal::cluster::wait_exit_for(pid, limit);
  return status ? status->code() : -1;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST(Inject, BusAndJointFaultsReachARunningClusterAndApplyAtTheirSimTime) {
  const std::filesystem::path base = std::filesystem::path(HANNIBAL_TEST_OUT) / "inject";
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  // The test holds the domain's lease for the whole run: the launcher, given --domain,
  // takes none itself, and inject must know the domain beforehand.
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 31u);
  const std::uint32_t domain = lease.id();
  const std::filesystem::path run_dir = base / "run";
  const pid_t launcher = spawn_hannibal(
      {"launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--duration", "25",
       "--domain", std::to_string(domain), "--out", run_dir.string(), "--no-plots"},
      base / "launch.log");
  // No wait: inject itself waits until the cluster's control readers have matched.
  const int rc1 = wait_exit(
      spawn_hannibal({"inject", "--domain", std::to_string(domain), "{t: 20, bus: {loss: 1.0}}"},
                     base / "inject1.log"),
      std::chrono::seconds(60));
  const int rc2 = wait_exit(spawn_hannibal({"inject", "--domain", std::to_string(domain),
                                            "{t: 20, joint: {leg: R2, joint: lift, kind: limp}}"},
                                           base / "inject2.log"),
                            std::chrono::seconds(60));
  // A wire fault goes to the controller that runs the wire (L2's process), which applies it
  // at t: a hold on every tick stops L2's oscillator at once.
  const int rc3 =
      wait_exit(spawn_hannibal({"inject", "--domain", std::to_string(domain),
                                "{t: 20, wire: {name: L2.step.hold, kind: stuck, value: 1}}"},
                               base / "inject3.log"),
                std::chrono::seconds(60));
  const int rc = wait_exit(launcher, std::chrono::seconds(240));
  ASSERT_EQ(rc1, 0) << read_file(base / "inject1.log");
  ASSERT_EQ(rc2, 0) << read_file(base / "inject2.log");
  ASSERT_EQ(rc3, 0) << read_file(base / "inject3.log");
  EXPECT_TRUE(rc == 0 || rc == 1) << "launcher: " << rc << " (-1: killed after 240 s)";
  // The bus lost nothing before t = 20 and everything after.
  const hannibal::launcher::Table trace = hannibal::launcher::read_csv(run_dir / "bus.csv");
  ASSERT_GT(trace.size(), 0u);
  std::ifstream in(run_dir / "bus.csv");
  std::string line;
  std::getline(in, line);
  int lost_before = 0, lost_after = 0, delivered_after = 0;
  while (std::getline(in, line)) {
    const double t_queued = std::stod(line.substr(0, line.find(',')));
    const bool lost = line.find(",lost") != std::string::npos;
    const bool delivered = line.find(",delivered") != std::string::npos;
    if (t_queued < 19.999) lost_before += lost ? 1 : 0;
    if (t_queued > 20.001) {
      lost_after += lost ? 1 : 0;
      delivered_after += delivered ? 1 : 0;
    }
  }
  EXPECT_EQ(lost_before, 0);
  EXPECT_GT(lost_after, 0);
  EXPECT_EQ(delivered_after, 0);
  const std::string physics_log = read_file(run_dir / "logs" / "physics.log");
  EXPECT_NE(physics_log.find("t=20.000: run-time joint fault on R2 applied"), std::string::npos)
      << physics_log;
  const std::string l2_log = read_file(run_dir / "logs" / "leg_L2.log");
  EXPECT_NE(l2_log.find("t=20.000000: wire fault stuck on L2.step.hold (value 1) applied"),
            std::string::npos)
      << l2_log;
  EXPECT_EQ(read_file(run_dir / "logs" / "leg_L1.log").find("wire fault stuck"), std::string::npos);
  const hannibal::launcher::Table tel = hannibal::launcher::read_csv(run_dir / "telemetry.csv");
  int l2_changes_before = 0, l2_changes_after = 0;
  for (std::size_t i = 1; i < tel.size(); ++i) {
    if (tel.rows[i][tel.index("L2_phase")] == tel.rows[i - 1][tel.index("L2_phase")]) continue;
    (tel.rows[i][tel.index("t")] <= 20.0 + 1e-9 ? l2_changes_before : l2_changes_after) += 1;
  }
  EXPECT_GT(l2_changes_before, 10);
  EXPECT_EQ(l2_changes_after, 0) << "L2's clock held from t = 20 s";
}

// Faults injected "at once" (t: 0) land on whatever tick the run has reached: physics, the
// bus and the controller that runs a faulted wire record the tick, the run's scenario.yaml
// gets them there, and launching that file (in-process here) gives the run's telemetry and
// bus trace to the byte.
TEST(Inject, InjectedFaultsAreRecordedAndTheRunsScenarioReplaysThem) {
  const std::filesystem::path base = std::filesystem::path(HANNIBAL_TEST_OUT) / "inject_replay";
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 43u);
  const std::uint32_t domain = lease.id();
  const std::filesystem::path run_dir = base / "run";
  const pid_t launcher = spawn_hannibal(
      {"launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--duration", "20",
       "--domain", std::to_string(domain), "--out", run_dir.string(), "--no-plots"},
      base / "launch.log");
  const int rc1 = wait_exit(
      spawn_hannibal({"inject", "--domain", std::to_string(domain), "{t: 0, bus: {loss: 0.4}}"},
                     base / "inject1.log"),
      std::chrono::seconds(60));
  // The second once the run is 3 s in (telemetry is flushed every 0.25 s of wall time).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < until) {
    const std::string tel = read_file(run_dir / "telemetry.csv");
    if (std::count(tel.begin(), tel.end(), '\n') > 300) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const int rc2 = wait_exit(spawn_hannibal({"inject", "--domain", std::to_string(domain),
                                            "{t: 0, joint: {leg: R2, joint: lift, kind: limp}}"},
                                           base / "inject2.log"),
                            std::chrono::seconds(60));
  // A wire fault, applied by L2's controller: its clock is held from then on, so a replay
  // that applied it at another tick would differ.
  const int rc3 =
      wait_exit(spawn_hannibal({"inject", "--domain", std::to_string(domain),
                                "{t: 0, wire: {name: L2.step.hold, kind: stuck, value: 1}}"},
                               base / "inject3.log"),
                std::chrono::seconds(60));
  const int rc = wait_exit(launcher, std::chrono::seconds(240));
  ASSERT_EQ(rc1, 0) << read_file(base / "inject1.log");
  ASSERT_EQ(rc2, 0) << read_file(base / "inject2.log");
  ASSERT_EQ(rc3, 0) << read_file(base / "inject3.log");
  ASSERT_TRUE(rc == 0 || rc == 1) << read_file(base / "launch.log");

  const nlohmann::json summary = nlohmann::json::parse(read_file(run_dir / "summary.json"));
  const nlohmann::json& injected = summary["injected_faults"];
  ASSERT_TRUE(injected.is_array()) << summary.dump(2);
  ASSERT_EQ(injected.size(), 3U) << injected.dump(2);
  std::map<std::string, nlohmann::json> by_stage;
  for (const nlohmann::json& f : injected) by_stage[f.value("stage", "")] = f;
  ASSERT_EQ(by_stage.count("bus"), 1U) << injected.dump(2);
  ASSERT_EQ(by_stage.count("physics"), 1U) << injected.dump(2);
  ASSERT_EQ(by_stage.count("leg_L2"), 1U) << injected.dump(2);
  EXPECT_GE(by_stage["leg_L2"].value("tick", 0), by_stage["physics"].value("tick", 0))
      << injected.dump(2);
  for (const auto& [stage, f] : by_stage) {
    EXPECT_TRUE(f.value("applied", false)) << f.dump();
    EXPECT_NEAR(f.value("t", -1.0), 0.01 * f.value("tick", 0), 1e-9) << f.dump();
  }
  // "At once": on the tick the run had reached.
  EXPECT_GE(by_stage["physics"].value("tick", 0), 300) << injected.dump(2);
  const std::string scenario_yaml = read_file(run_dir / "scenario.yaml");
  EXPECT_NE(scenario_yaml.find("bus: {loss: 0.4}"), std::string::npos) << scenario_yaml;
  EXPECT_NE(scenario_yaml.find("joint: {leg: R2, joint: lift, kind: limp}"), std::string::npos)
      << scenario_yaml;
  EXPECT_NE(scenario_yaml.find("wire: {name: L2.step.hold, kind: stuck, value: 1}"),
            std::string::npos)
      << scenario_yaml;

  const std::filesystem::path replay = base / "replay";
  const int replay_rc =
      wait_exit(spawn_hannibal({"launch", (run_dir / "scenario.yaml").string(), "--in-process",
                                "--no-plots", "--no-progress", "--out", replay.string()},
                               base / "replay.log"),
                std::chrono::seconds(120));
  ASSERT_TRUE(replay_rc == 0 || replay_rc == 1) << read_file(base / "replay.log");
  for (const char* file : {"telemetry.csv", "bus.csv"}) {
    const std::string original = read_file(run_dir / file);
    ASSERT_FALSE(original.empty()) << file;
    EXPECT_TRUE(original == read_file(replay / file)) << file << " differs in the replay";
  }
}

namespace {

// A run directory given again with --out keeps no record of its last run: a controller's
// stats file and a commands.csv it left are not taken for this run's (in-process, which
// writes neither).
TEST(Inject, AReusedRunDirectoryKeepsNoRecordOfItsLastRun) {
  const std::filesystem::path base = std::filesystem::path(HANNIBAL_TEST_OUT) / "inject_reused";
  std::filesystem::remove_all(base);
  const std::filesystem::path run_dir = base / "run";
  std::filesystem::create_directories(run_dir);
  std::ofstream(run_dir / "leg_L2_stats.json")
      << R"({"injected_faults": [{"tick": 50, "t": 0.5, "applied": true,)"
      << R"( "fault": "{t: 0, wire: {name: L2.step.hold, kind: stuck, value: 1}}"}]})";
  hannibal::scenario::Command ripple;
  ripple.gait = hannibal::scenario::Gait::ripple;
  std::array<char, 256> row{};
  const std::size_t n =
      hannibal::scenario::format_commands_row(row.data(), row.size(), 50, 0.5, ripple, "drive");
  ASSERT_GT(n, 0U);
  std::ofstream(run_dir / "commands.csv")
      << hannibal::scenario::kCommandsCsvHeader << std::string_view(row.data(), n);
  ASSERT_EQ(hannibal::scenario::read_commands_csv(run_dir / "commands.csv").size(), 1U)
      << "the premise: the stale row is one the launcher would replay";

  const int rc =
      wait_exit(spawn_hannibal(
                    {"launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--duration",
                     "1", "--in-process", "--no-plots", "--no-progress", "--out", run_dir.string()},
                    base / "launch.log"),
                std::chrono::seconds(120));
  ASSERT_TRUE(rc == 0 || rc == 1) << read_file(base / "launch.log");
  const nlohmann::json summary = nlohmann::json::parse(read_file(run_dir / "summary.json"));
  EXPECT_TRUE(summary["injected_faults"].empty()) << summary["injected_faults"].dump(2);
  EXPECT_EQ(read_file(run_dir / "commands.csv"), hannibal::scenario::kCommandsCsvHeader);
  const std::string scenario_yaml = read_file(run_dir / "scenario.yaml");
  EXPECT_EQ(scenario_yaml.find("wire:"), std::string::npos) << scenario_yaml;
  EXPECT_EQ(scenario_yaml.find("ripple"), std::string::npos) << scenario_yaml;
}

}  // namespace
