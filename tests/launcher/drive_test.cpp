// Driving a running cluster: `hannibal drive --domain N --send ...` reaches the body, which
// applies the command at its next tick and records it in commands.csv; the run's
// scenario.yaml then replays the driven run to the same telemetry bytes.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/launcher/analysis.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/config.hpp"

namespace {

namespace fs = std::filesystem;
namespace sc = hannibal::scenario;
using namespace std::chrono_literals;

pid_t spawn_hannibal(const std::vector<std::string>& args, const fs::path& log) {
  hannibal::cluster::SpawnOptions options;
  options.stdout_file = options.stderr_file = log;
  options.parent_death_signal = SIGTERM;
  return hannibal::cluster::spawn(HANNIBAL_BIN, args, options);
}

int wait_exit(pid_t pid, std::chrono::seconds limit) {
  const auto status = hannibal::cluster::wait_exit_for(pid, limit);
  return status ? status->code() : -1;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The sim time of the last whole telemetry row written so far (-1: none yet).
double telemetry_time(const fs::path& run_dir) {
  const std::string text = read_file(run_dir / "telemetry.csv");
  const std::size_t end = text.rfind('\n');
  if (end == std::string::npos || end == 0) return -1.0;
  const std::size_t begin = text.rfind('\n', end - 1);
  if (begin == std::string::npos) return -1.0;  // the header only
  return std::strtod(text.c_str() + begin + 1, nullptr);
}

// Waits until the run's telemetry reaches sim time `t`; false after `limit` of wall time.
bool wait_for_sim_time(const fs::path& run_dir, double t, std::chrono::seconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (telemetry_time(run_dir) >= t) return true;
    std::this_thread::sleep_for(100ms);
  }
  return false;
}

struct Drive {
  int rc;
  std::string log;
};
Drive drive(std::uint32_t domain, const std::vector<std::string>& sends, const fs::path& log,
            const std::vector<std::string>& network = {}) {
  std::vector<std::string> args{"drive", "--domain", std::to_string(domain)};
  args.insert(args.end(), network.begin(), network.end());
  for (const std::string& s : sends) {
    args.emplace_back("--send");
    args.push_back(s);
  }
  const int rc = wait_exit(spawn_hannibal(args, log), 60s);
  return {rc, read_file(log)};
}

fs::path fresh(const std::string& name) {
  fs::path base = fs::path(HANNIBAL_TEST_OUT) / name;
  fs::remove_all(base);
  fs::create_directories(base);
  return base;
}

// The row of telemetry at or after sim time t.
std::size_t row_at(const hannibal::launcher::Table& tel, double t) {
  const std::size_t ti = tel.index("t");
  for (std::size_t i = 0; i < tel.size(); ++i) {
    if (tel.rows[i][ti] >= t - 1e-9) return i;
  }
  return tel.size();
}

TEST(Drive, RealtimeGaitAndTurnReachTheBodyAndShowInTelemetry) {
  const fs::path base = fresh("realtime");
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 37u);
  const std::uint32_t domain = lease.id();
  const fs::path run_dir = base / "run";
  const pid_t launcher =
      spawn_hannibal({"launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--mode",
                      "realtime", "--duration", "14", "--domain", std::to_string(domain), "--out",
                      run_dir.string(), "--no-plots", "--no-progress"},
                     base / "launch.log");
  ASSERT_TRUE(wait_for_sim_time(run_dir, 2.5, 60s)) << read_file(base / "launch.log");
  const Drive gait = drive(domain, {"gait=ripple"}, base / "drive_gait.log");
  ASSERT_TRUE(wait_for_sim_time(run_dir, 5.5, 60s)) << read_file(base / "launch.log");
  // The network options of a multi-host run, here naming loopback itself.
  const Drive turn = drive(domain, {"turn=0.5"}, base / "drive_turn.log",
                           {"--interface", "lo", "--peers", "127.0.0.1"});
  const int rc = wait_exit(launcher, 120s);
  ASSERT_EQ(gait.rc, 0) << gait.log;
  ASSERT_EQ(turn.rc, 0) << turn.log;
  EXPECT_TRUE(rc == 0 || rc == 1) << read_file(base / "launch.log");

  const auto commands = sc::read_commands_csv(run_dir / "commands.csv");
  ASSERT_EQ(commands.size(), 2u) << read_file(run_dir / "commands.csv");
  EXPECT_EQ(commands[0].change.gait, sc::Gait::ripple);
  EXPECT_EQ(commands[0].source, "drive");
  EXPECT_EQ(commands[1].change.turn, 0.5);
  const double t_gait = commands[0].t;
  const double t_turn = commands[1].t;
  EXPECT_GE(t_gait, 2.0);
  EXPECT_GE(t_turn, 5.0);
  EXPECT_NEAR(t_gait, commands[0].tick * 0.01, 1e-9);

  const hannibal::launcher::Table tel = hannibal::launcher::read_csv(run_dir / "telemetry.csv");
  const std::size_t mi = tel.index("M");
  const std::size_t applied = row_at(tel, t_gait);
  ASSERT_LT(applied, tel.size());
  for (std::size_t i = row_at(tel, 1.0); i < applied; ++i)
    ASSERT_EQ(tel.rows[i][mi], 4) << "tripod until the command, t=" << tel.rows[i][0];
  std::size_t ripple = applied;
  while (ripple < tel.size() && tel.rows[ripple][mi] != 6) ++ripple;
  ASSERT_LT(ripple, tel.size()) << "M never became 6";
  EXPECT_LE(tel.rows[ripple][0] - t_gait, 0.6 + 1e-9) << "M = 6 within one stage of the command";

  // The heading: straight before the turn, turning left (yaw increasing) after it.
  const std::size_t yi = tel.index("yaw");
  const std::size_t at_turn = row_at(tel, t_turn);
  ASSERT_LT(at_turn + 100, tel.size());
  const double yaw_at_turn = tel.rows[at_turn][yi];
  const double yaw_end = tel.rows.back()[yi];
  EXPECT_GT(yaw_end - yaw_at_turn, 0.15) << "yaw " << yaw_at_turn << " -> " << yaw_end;
  // Before it the robot did not turn left. The change of gait yaws it too: in-process, with
  // this scenario and the ripple commanded at 2.50 / 2.57 / 2.60 s, by 0.118 / 0.100 / 0.086
  // rad at 5.5 s (0.137 at 2.04 s); the turn of 0.5 takes it 0.76 rad round in the 8.4 s after.
  EXPECT_LT(yaw_at_turn - tel.rows[row_at(tel, 1.0)][yi], 0.2);

  // scenario.yaml now has the two commands at the ticks they took effect
  const sc::Scenario replay = sc::load_scenario(run_dir / "scenario.yaml");
  ASSERT_EQ(replay.commands.size(), 2u);
  EXPECT_NEAR(replay.commands[0].t, t_gait, 1e-9);
  EXPECT_EQ(replay.commands[0].gait, sc::Gait::ripple);
  EXPECT_NEAR(replay.commands[1].t, t_turn, 1e-9);
}

TEST(Drive, ADrivenLockstepRunReplaysFromItsScenarioToTheSameBytes) {
  const fs::path base = fresh("lockstep");
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 41u);
  const std::uint32_t domain = lease.id();
  const fs::path run_dir = base / "run";
  const pid_t launcher =
      spawn_hannibal({"launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--duration",
                      "12", "--domain", std::to_string(domain), "--out", run_dir.string(),
                      "--no-plots", "--no-progress"},
                     base / "launch.log");
  ASSERT_TRUE(wait_for_sim_time(run_dir, 2.0, 60s)) << read_file(base / "launch.log");
  const Drive first = drive(domain, {"gait=ripple", "turn=0.3"}, base / "drive1.log");
  ASSERT_TRUE(wait_for_sim_time(run_dir, 5.0, 60s)) << read_file(base / "launch.log");
  const Drive second = drive(domain, {"direction=backward", "turn=-0.4"}, base / "drive2.log");
  const int rc = wait_exit(launcher, 120s);
  ASSERT_EQ(first.rc, 0) << first.log;
  ASSERT_EQ(second.rc, 0) << second.log;
  ASSERT_TRUE(rc == 0 || rc == 1) << read_file(base / "launch.log");
  const auto commands = sc::read_commands_csv(run_dir / "commands.csv");
  ASSERT_GE(commands.size(), 2u) << read_file(run_dir / "commands.csv");
  EXPECT_GT(commands.front().tick, 0u);
  EXPECT_LT(commands.back().tick, 1200u) << "the second command came before the end";
  const std::string telemetry = read_file(run_dir / "telemetry.csv");
  ASSERT_GT(telemetry.size(), 1000u);

  // The replay on the cluster (lockstep) and in-process: the same telemetry and bus bytes.
  const fs::path scenario = run_dir / "scenario.yaml";
  const hannibal::transport::DomainLease replay_lease(static_cast<std::uint64_t>(getpid()) * 43u);
  for (const bool in_process : {false, true}) {
    const fs::path replay = base / (in_process ? "replay_inprocess" : "replay_cluster");
    std::vector<std::string> args{"launch",        scenario.string(), "--out",
                                  replay.string(), "--no-plots",      "--no-progress"};
    if (in_process)
      args.emplace_back("--in-process");
    else
      args.insert(args.end(), {"--domain", std::to_string(replay_lease.id())});
    const int replay_rc = wait_exit(spawn_hannibal(args, base / "replay.log"), 120s);
    ASSERT_TRUE(replay_rc == 0 || replay_rc == 1) << read_file(base / "replay.log");
    EXPECT_TRUE(read_file(replay / "telemetry.csv") == telemetry)
        << (in_process ? "in-process" : "cluster") << " replay differs from the driven run";
    // The bus trace too (the launcher's STOP waits for the bus's DONE, so the driven run's
    // bus has traced its last tick).
    EXPECT_NE(read_file(run_dir / "bus_stats.json").find("\"complete\": true"), std::string::npos);
    EXPECT_TRUE(read_file(replay / "bus.csv") == read_file(run_dir / "bus.csv"))
        << (in_process ? "in-process" : "cluster") << " replay's bus trace differs";
    EXPECT_TRUE(sc::read_commands_csv(replay / "commands.csv").empty());
    EXPECT_EQ(read_file(replay / "scenario.yaml"), read_file(scenario));
  }
}

// A body killed and restarted by the scenario comes back with the gait that was driven
// before (it plays commands.csv into its timeline), and the run still replays.
TEST(Drive, ARestartedBodyKeepsWhatWasDrivenAndTheRunReplays) {
  const fs::path base = fresh("restart");
  const fs::path scenario = base / "drive_restart.yaml";
  std::ofstream(scenario) << "name: drive_restart\nduration_s: 11\ngait: tripod\n"
                             "faults: [{t: 6, kill: body}, {t: 7, restart: body}]\n";
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 53u);
  const fs::path run_dir = base / "run";
  const pid_t launcher =
      spawn_hannibal({"launch", scenario.string(), "--domain", std::to_string(lease.id()), "--out",
                      run_dir.string(), "--no-plots", "--no-progress"},
                     base / "launch.log");
  ASSERT_TRUE(wait_for_sim_time(run_dir, 1.5, 60s)) << read_file(base / "launch.log");
  const Drive d = drive(lease.id(), {"gait=ripple"}, base / "drive.log");
  const int rc = wait_exit(launcher, 120s);
  ASSERT_EQ(d.rc, 0) << d.log;
  ASSERT_TRUE(rc == 0 || rc == 1) << read_file(base / "launch.log");
  const auto commands = sc::read_commands_csv(run_dir / "commands.csv");
  ASSERT_EQ(commands.size(), 1u) << read_file(run_dir / "commands.csv");
  ASSERT_LT(commands[0].t, 6.0) << "driven before the kill";
  const hannibal::launcher::Table tel = hannibal::launcher::read_csv(run_dir / "telemetry.csv");
  ASSERT_GT(tel.size(), 1000u);
  EXPECT_EQ(tel.rows[row_at(tel, 5.5)][tel.index("M")], 6);
  EXPECT_EQ(tel.rows[row_at(tel, 10.0)][tel.index("M")], 6) << "ripple after the restart too";
  EXPECT_NE(read_file(run_dir / "logs" / "body.log").find("drive command applied"),
            std::string::npos);

  const fs::path replay = base / "replay";
  const int replay_rc = wait_exit(
      spawn_hannibal({"launch", (run_dir / "scenario.yaml").string(), "--out", replay.string(),
                      "--domain", std::to_string(lease.id()), "--no-plots", "--no-progress"},
                     base / "replay.log"),
      120s);
  ASSERT_TRUE(replay_rc == 0 || replay_rc == 1) << read_file(base / "replay.log");
  EXPECT_TRUE(read_file(replay / "telemetry.csv") == read_file(run_dir / "telemetry.csv"));
}

TEST(Drive, NoRunOnTheDomainIsAClearError) {
  const fs::path base = fresh("no_run");
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 47u);
  const int rc = wait_exit(spawn_hannibal({"drive", "--domain", std::to_string(lease.id()),
                                           "--send", "gait=ripple", "--wait", "1"},
                                          base / "drive.log"),
                           30s);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(
      read_file(base / "drive.log").find("no run on DDS domain " + std::to_string(lease.id())),
      std::string::npos)
      << read_file(base / "drive.log");
}

}  // namespace
