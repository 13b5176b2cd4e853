// SIGINT in the middle of a run: every child gone within 5 s, the launcher exits non-zero
// within 10 s, and the run directory is complete but marked incomplete.
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

TEST(LaunchInterrupt, SigintStopsEveryChildAndMarksRunIncomplete) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  Child launcher = spawn_hannibal({"launch", scenario("default.yaml").string(), "--out",
                                   run.string(), "--duration", "300", "--no-plots"},
                                  dir / "launch");

  // Mid-run: at least ~2 s after the start, with the cluster up and telemetry flowing.
  std::this_thread::sleep_for(2s);
  const bool walking = eventually(
      [&] {
        if (poll_child(launcher)) return true;  // ended early: reported below
        return read_csv(run / "telemetry.csv").rows.size() > 10 &&
               processes_using(run, launcher.pid).size() >= 9;
      },
      30s);
  ASSERT_NE(launcher.pid, -1) << "the launcher ended before it was interrupted:\n"
                              << read_file(launcher.stdout_path) << read_file(launcher.stderr_path);
  ASSERT_TRUE(walking) << "the cluster did not start within 30 s\n"
                       << read_file(launcher.stdout_path);
  const std::vector<pid_t> children = processes_using(run, launcher.pid);
  EXPECT_EQ(children.size(), 9u) << describe(children);

  ASSERT_EQ(::kill(launcher.pid, SIGINT), 0);
  const auto signalled = Clock::now();
  const pid_t launcher_pid = launcher.pid;
  std::optional<Result> result;
  const bool children_gone = eventually(
      [&] {
        if (!result) result = poll_child(launcher);
        return processes_using(run, launcher_pid).empty();
      },
      5s);
  const double gone_after = std::chrono::duration<double>(Clock::now() - signalled).count();
  EXPECT_TRUE(children_gone) << "still running 5 s after SIGINT:"
                             << describe(processes_using(run, launcher_pid));

  Result r = result ? *result
                    : wait_child(launcher,
                                 std::chrono::duration<double>(signalled - launcher.started) + 10s);
  const double exited_after = std::chrono::duration<double>(Clock::now() - signalled).count();
  ASSERT_FALSE(r.timed_out) << "the launcher did not exit within 10 s of SIGINT\n"
                            << r.transcript();
  EXPECT_TRUE(r.exited()) << "killed by a signal instead of exiting cleanly\n" << r.transcript();
  EXPECT_NE(r.exit_code, 0) << r.transcript();
  EXPECT_EQ(r.exit_code, 1) << "interrupted = failed/incomplete (1), not bad input (2)\n"
                            << r.transcript();
  EXPECT_LT(exited_after, 10.0);
  RecordProperty("children_gone_after_s", std::to_string(gone_after));

  // The run directory, complete and marked incomplete.
  for (const char* f : {"scenario.yaml", "summary.json", "telemetry.csv", "bus.csv"}) {
    EXPECT_TRUE(fs::is_regular_file(run / f)) << f;
  }
  for (const char* p : kProcesses) {
    const fs::path log = run / "logs" / (std::string(p) + ".log");
    EXPECT_TRUE(fs::is_regular_file(log)) << log;
    EXPECT_GT(fs::exists(log) ? fs::file_size(log) : 0, 0u) << log << " is empty";
  }
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << "summary.json missing or not JSON\n" << r.transcript();
  ASSERT_TRUE(s.contains("complete") && s["complete"].is_boolean()) << s.dump(2);
  EXPECT_FALSE(s["complete"].get<bool>());
  ASSERT_TRUE(s.contains("passed") && s["passed"].is_boolean()) << s.dump(2);
  EXPECT_FALSE(s["passed"].get<bool>());
  EXPECT_NE(s.value("incomplete_reason", "").find("interrupt"), std::string::npos) << s.dump(2);
  bool run_complete_failed = false;
  for (const json& c : s["checks"]) {
    if (c.value("name", "") == "run_complete") run_complete_failed = !c.value("passed", true);
  }
  EXPECT_TRUE(run_complete_failed) << s["checks"].dump(2);
  const double sim = s.value("sim_time_s", -1.0);
  EXPECT_GT(sim, 0.1);
  EXPECT_LT(sim, 300.0);
  // Every process was reaped and recorded.
  ASSERT_TRUE(s["processes"].is_array());
  EXPECT_EQ(s["processes"].size(), 9u);
  for (const json& p : s["processes"]) EXPECT_TRUE(p["exit_code"].is_number_integer()) << p.dump();

  // Telemetry flushed up to the interruption: a header and rows, the last at sim_time_s.
  const Csv tel = read_csv(run / "telemetry.csv");
  ASSERT_FALSE(tel.header.empty());
  EXPECT_EQ(tel.header[0], "t");
  ASSERT_GT(tel.rows.size(), 10u);
  EXPECT_NEAR(tel.number(tel.rows.size() - 1, "t"), sim, 1e-9);
  EXPECT_NEAR(tel.number(tel.rows.size() - 1, "t"), static_cast<double>(tel.rows.size() - 1) * 0.01,
              1e-6);
  EXPECT_EQ(read_csv(run / "bus.csv").header.size(), 8u);
}

}  // namespace
}  // namespace hannibal::integration
