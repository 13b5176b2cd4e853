// Bad input: exit 2, a message naming the file, the line and the key, and nothing started.
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

// Runs `hannibal launch FILE` both with --out and without it (from an empty directory), and
// checks that neither run created a run directory or left a process.
void expect_rejected(const fs::path& dir, const fs::path& file,
                     const std::vector<std::string>& wanted_in_stderr) {
  const fs::path out = dir / "out";
  const Result r = run_hannibal({"launch", file.string(), "--out", out.string(), "--no-plots"},
                                dir / "with_out", 20s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(r.exit_code, 2) << r.transcript();
  for (const std::string& w : wanted_in_stderr) {
    EXPECT_NE(r.err.find(w), std::string::npos) << "stderr lacks '" << w << "'\n" << r.transcript();
  }
  EXPECT_FALSE(fs::exists(out)) << "a run directory was created for bad input";
  EXPECT_EQ(r.out.find("run directory"), std::string::npos) << r.transcript();
  EXPECT_EQ(r.out.find("DDS domain"), std::string::npos) << "the cluster was started\n"
                                                         << r.transcript();
  EXPECT_TRUE(processes_using(out).empty()) << describe(processes_using(out));

  const fs::path cwd = dir / "cwd";
  fs::create_directories(cwd);
  const Result r2 =
      run_hannibal({"launch", file.string(), "--no-plots"}, dir / "without_out", 20s, cwd);
  ASSERT_FALSE(r2.timed_out) << r2.transcript();
  EXPECT_EQ(r2.exit_code, 2) << r2.transcript();
  EXPECT_FALSE(fs::exists(cwd / "runs")) << "runs/ was created for bad input";
  EXPECT_TRUE(fs::is_empty(cwd));
}

TEST(LaunchBadInput, UnknownKeyExits2NamingFileLineAndKey) {
  const fs::path dir = test_dir();
  const fs::path file = dir / "unknown_key.yaml";
  write_file(file,
             "name: unknown_key\n"
             "duration_s: 5\n"
             "gait: tripod\n"
             "wobble: 3\n");
  expect_rejected(dir, file, {file.string() + ":4:", "wobble"});
}

TEST(LaunchBadInput, UnknownNestedKeyExits2NamingFileLineAndKey) {
  const fs::path dir = test_dir();
  const fs::path file = dir / "unknown_nested_key.yaml";
  write_file(file,
             "name: unknown_nested_key\n"
             "duration_s: 5\n"
             "bus:\n"
             "  bitrate_bps: 100000\n"
             "  speed_of_light: 3\n");
  expect_rejected(dir, file, {file.string() + ":5:", "speed_of_light"});
}

TEST(LaunchBadInput, OutOfRangeValueExits2NamingFileLineAndKey) {
  const fs::path dir = test_dir();
  const fs::path file = dir / "out_of_range.yaml";
  write_file(file,
             "name: out_of_range\n"
             "duration_s: 5\n"
             "gait: tripod\n"
             "bus: {bitrate_bps: 100000, loss: 1.5}\n");
  expect_rejected(dir, file, {file.string() + ":4:", "bus.loss"});
}

TEST(LaunchBadInput, FaultOnUnknownProcessExits2) {
  const fs::path dir = test_dir();
  const fs::path file = dir / "bad_fault.yaml";
  write_file(file,
             "name: bad_fault\n"
             "duration_s: 5\n"
             "faults:\n"
             "  - {t: 1, kill: leg_X9}\n");
  expect_rejected(dir, file, {file.string() + ":4:", "leg_X9"});
}

TEST(LaunchBadInput, BadCommandLineExits2) {
  const fs::path dir = test_dir();
  const fs::path out = dir / "out";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"launch", scenario("default.yaml").string(), "--out", out.string(),
                                 "--mode", "fast"},
        std::vector<std::string>{"launch", scenario("default.yaml").string(), "--out", out.string(),
                                 "--duration", "-1"},
        std::vector<std::string>{"launch", (dir / "no_such_file.yaml").string(), "--out",
                                 out.string()}}) {
    const Result r = run_hannibal(args, dir / "launch", 20s);
    ASSERT_FALSE(r.timed_out) << r.transcript();
    EXPECT_EQ(r.exit_code, 2) << args.back() << "\n" << r.transcript();
    EXPECT_FALSE(r.err.empty()) << "no message for bad input";
    EXPECT_FALSE(fs::exists(out));
  }
}

}  // namespace
}  // namespace hannibal::integration
