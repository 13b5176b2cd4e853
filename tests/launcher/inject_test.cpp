// Run-time fault injection: `hannibal inject` sends a fault over the control topic to a
// running cluster; physics and the bus apply it at its sim time, exactly.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "hannibal/launcher/analysis.hpp"
#include "hannibal/transport/config.hpp"

namespace {

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (freopen(log.c_str(), "w", stdout) == nullptr) _exit(127);
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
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
  const std::uint32_t domain = hannibal::transport::choose_free_domain_id(static_cast<std::uint64_t>(getpid()) * 31u);
  const std::filesystem::path run_dir = base / "run";
  const pid_t launcher = spawn({HANNIBAL_BIN, "launch", std::string(HANNIBAL_SCENARIOS) + "/flat_tripod.yaml", "--duration",
                                "40", "--domain", std::to_string(domain), "--out", run_dir.string(), "--no-plots"},
                               (base / "launch.log").string());
  // No wait: inject itself waits until the cluster's control readers have matched.
  const int rc1 = wait_exit(spawn({HANNIBAL_BIN, "inject", "--domain", std::to_string(domain), "{t: 20, bus: {loss: 1.0}}"},
                                  (base / "inject1.log").string()));
  const int rc2 = wait_exit(spawn({HANNIBAL_BIN, "inject", "--domain", std::to_string(domain),
                                   "{t: 20, joint: {leg: R2, joint: lift, kind: limp}}"},
                                  (base / "inject2.log").string()));
  const int rc = wait_exit(launcher);
  ASSERT_EQ(rc1, 0) << read_file(base / "inject1.log");
  ASSERT_EQ(rc2, 0) << read_file(base / "inject2.log");
  EXPECT_NE(rc, 2);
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
  EXPECT_NE(physics_log.find("t=20.000: run-time joint fault on R2 applied"), std::string::npos) << physics_log;
}
