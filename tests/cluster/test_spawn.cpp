// cluster/spawn.hpp: starting a child, seeing its end without polling, reaping it.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "hannibal/cluster/spawn.hpp"

namespace cl = hannibal::cluster;
using Clock = std::chrono::steady_clock;

namespace {
// A shell that runs `script`.
pid_t shell(const std::string& script, const cl::SpawnOptions& options = {}) {
  return cl::spawn("/bin/sh", {"-c", script}, options);
}
}  // namespace

TEST(Spawn, TheEndOfAChildWakesTheWaitAndItsStatusIsReaped) {
  const pid_t pid = shell("sleep 0.1; exit 3");
  const int pidfd = cl::open_pidfd(pid);
  const auto t0 = Clock::now();
  const std::array fds{pidfd};
  EXPECT_TRUE(cl::wait_for_any_exit(fds, std::chrono::seconds(10)));
  const auto waited = Clock::now() - t0;
  ::close(pidfd);
  EXPECT_GE(waited, std::chrono::milliseconds(90));
  EXPECT_LT(waited, std::chrono::seconds(5));
  const std::optional<cl::ExitStatus> status = cl::poll_exit(pid);
  ASSERT_TRUE(status.has_value()) << "readable pidfd, yet the child could not be reaped";
  EXPECT_EQ(status->exit_code, 3);
  EXPECT_EQ(status->term_signal, 0);
}

TEST(Spawn, WaitForAnyExitTimesOutWhileEveryChildRuns) {
  const pid_t a = shell("exec sleep 10");
  const pid_t b = shell("exec sleep 10");
  const std::array fds{cl::open_pidfd(a), cl::open_pidfd(b)};
  const auto t0 = Clock::now();
  EXPECT_FALSE(cl::wait_for_any_exit(fds, std::chrono::milliseconds(100)));
  EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(100));
  ::kill(b, SIGKILL);
  EXPECT_TRUE(cl::wait_for_any_exit(fds, std::chrono::seconds(10)));
  EXPECT_EQ(cl::wait_exit(b).term_signal, SIGKILL);
  for (const int fd : fds) ::close(fd);
  ::kill(a, SIGKILL);
  cl::wait_exit(a);
}

TEST(Spawn, WaitExitForKillsAChildPastItsLimit) {
  const pid_t pid = shell("exec sleep 10");
  const auto t0 = Clock::now();
  EXPECT_FALSE(cl::wait_exit_for(pid, std::chrono::milliseconds(100)).has_value());
  EXPECT_LT(Clock::now() - t0, std::chrono::seconds(5));
  // Killed and reaped: the pid is no child of ours any more.
  errno = 0;
  EXPECT_EQ(::waitpid(pid, nullptr, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD) << "the child was not reaped";
}

TEST(Spawn, AFailedExecIsReportedWithItsCause) {
  try {
    cl::spawn("/nonexistent/program", {});
    FAIL() << "spawn of a missing program did not throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exec for /nonexistent/program"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
}

TEST(Spawn, OwnProcessGroupAndOutputFile) {
  const std::string out = testing::TempDir() + "/spawn_test_output.txt";
  cl::SpawnOptions options;
  options.own_process_group = true;
  options.parent_death_signal = SIGKILL;
  options.stdout_file = options.stderr_file = out;
  const pid_t pid = shell("echo out; echo err >&2; exit 0", options);
  EXPECT_EQ(::getpgid(pid), pid);
  EXPECT_EQ(cl::wait_exit(pid).exit_code, 0);
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "out\nerr\n");
}
