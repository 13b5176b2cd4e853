// A leg process killed mid-walk (scenarios/kill_leg.yaml: SIGKILL leg_R2 at t=5, restart at
// t=10): the kill and its exit status are recorded, the run goes on, nothing is left behind.
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

TEST(LaunchFaults, KilledLegIsRecordedAndRunGoesOn) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const Result r = run_hannibal({"launch", scenario("kill_leg.yaml").string(), "--out",
                                 run.string(), "--no-plots", "--no-progress"},
                                dir / "launch", 90s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(r.exit_code, 0) << r.transcript();
  EXPECT_NE(r.out.find("kill leg_R2"), std::string::npos) << r.transcript();
  EXPECT_NE(r.out.find("restart leg_R2"), std::string::npos) << r.transcript();
  // Lockstep with a 2 s deadline: the whole 16 s should take a few seconds, not stall.
  EXPECT_LT(r.wall_s, 25.0) << "the restart stalled the lockstep barrier\n" << r.transcript();

  // No process of this run survives the launcher (the restarted leg included).
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));

  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_EQ(s.value("complete", false), true) << s.dump(2);
  EXPECT_NEAR(s.value("sim_time_s", 0.0), 16.0, 1e-9);
  EXPECT_EQ(s.value("deadline_misses", -1), 0)
      << "the restarted leg should rejoin at its tick, not time out";

  const json r2 = process_entry(s, "leg_R2");
  ASSERT_TRUE(r2.is_object()) << s["processes"].dump(2);
  EXPECT_EQ(r2.value("restarts", -1), 1) << r2.dump(2);
  const std::string events = joined_events(r2);
  EXPECT_NE(events.find("sent signal 9"), std::string::npos) << events;
  EXPECT_NE(events.find("killed by signal 9"), std::string::npos)
      << "the kill's exit status: " << events;
  EXPECT_LT(events.find("killed by signal 9"), events.rfind("started pid"))
      << "restarted after the kill: " << events;
  // The restarted process ran to the end and stopped cleanly.
  ASSERT_TRUE(r2.contains("exit_code") && r2["exit_code"].is_number_integer()) << r2.dump(2);
  EXPECT_EQ(r2["exit_code"].get<int>(), 0) << r2.dump(2);
  for (const char* p : kProcesses) {
    if (std::string(p) == "leg_R2") continue;
    const json e = process_entry(s, p);
    ASSERT_TRUE(e.is_object()) << p;
    EXPECT_EQ(e.value("restarts", -1), 0) << e.dump();
    EXPECT_EQ(e.value("exit_code", -1), 0) << e.dump();
  }
  // The restarted leg logged its rejoin tick (t = 10 s).
  EXPECT_NE(read_file(run / "logs" / "leg_R2.log").find("start tick 1000"), std::string::npos)
      << read_file(run / "logs" / "leg_R2.log");

  // Telemetry advances over the whole run and the robot keeps walking after the kill.
  const Csv tel = read_csv(run / "telemetry.csv");
  ASSERT_EQ(tel.rows.size(), 1601u);
  for (std::size_t i = 0; i < tel.rows.size(); ++i) {
    ASSERT_NEAR(tel.number(i, "t"), static_cast<double>(i) * 0.01, 1e-6) << "row " << i;
  }
  const double x_at_kill = tel.number(500, "x");
  const double x_at_restart = tel.number(1000, "x");
  const double x_end = tel.number(1600, "x");
  EXPECT_GT(x_at_restart, x_at_kill + 0.05) << "five legs walk on while R2 is gone";
  EXPECT_GT(x_end, x_at_restart + 0.05) << "six legs walk on after the restart";

  // present_mask (bit n = IDL node n; R2 is node 5): absent while killed, back from t = 10.
  ASSERT_GE(tel.index("present_mask"), 0);
  const auto r2_present = [&](std::size_t row) {
    return (static_cast<long>(tel.number(row, "present_mask")) >> 5) & 1;
  };
  EXPECT_EQ(r2_present(400), 1);
  for (std::size_t i = 550; i < 1000; ++i)
    ASSERT_EQ(r2_present(i), 0) << "t=" << tel.number(i, "t");
  for (std::size_t i = 1000; i < tel.rows.size(); ++i)
    ASSERT_EQ(r2_present(i), 1) << "t=" << tel.number(i, "t");
}

}  // namespace
}  // namespace hannibal::integration
