// The other ways to run: in-process (distributed hosting must match the cluster byte for
// byte; centralised hosting must walk) and realtime (paced to the wall clock).
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

// Points at the first line where two run files differ.
void expect_same_file(const fs::path& cluster, const fs::path& inproc) {
  const std::string tc = read_file(cluster);
  const std::string ti = read_file(inproc);
  ASSERT_FALSE(tc.empty()) << cluster;
  if (tc == ti) return;
  std::istringstream a(tc), b(ti);
  std::string la, lb;
  int line = 1;
  while (std::getline(a, la) && std::getline(b, lb) && la == lb) ++line;
  ADD_FAILURE() << cluster.filename().string() << " differs at line " << line
                << ":\n  cluster:    " << la << "\n  in-process: " << lb;
}

// Cluster and in-process runs are the same bytes in both lockstep settings (the actuation
// delay of the pipelined lockstep lives in the shared tick loop and physics stage), and on
// a slope, where the spine agent acts on the spine pot that crosses DDS in the body's
// sensor frame, and at a figure-17 block, where step-high recruits the other legs' lift-body
// agents over the bus and every behaviour's state reaches the telemetry on its own report
// topic.
struct MatchCase {
  int delay;
  const char* scenario;
  int duration_s;
  bool test_scenario = false;  // in tests/integration/scenarios, not scenarios/
};
class ClusterMatchesInProcess : public ::testing::TestWithParam<MatchCase> {};

TEST_P(ClusterMatchesInProcess, TelemetryAndBusTrace) {
  const fs::path dir = test_dir();
  const fs::path cluster = dir / "cluster";
  const fs::path inproc = dir / "in_process";
  const MatchCase& c = GetParam();
  const std::string name = std::string(c.scenario) + ".yaml";
  const std::string file = (c.test_scenario ? test_scenario(name) : scenario(name)).string();
  const std::string delay = std::to_string(c.delay);
  const std::string duration = std::to_string(c.duration_s);
  const Result rc = run_hannibal({"launch", file, "--duration", duration, "--out", cluster.string(),
                                  "--no-plots", "--no-progress", "--actuation-delay-ticks", delay},
                                 dir / "cluster", 90s);
  const Result ri = run_hannibal({"launch", file, "--duration", duration, "--out", inproc.string(),
                                  "--no-plots", "--no-progress", "--in-process", "--hosting",
                                  "distributed", "--actuation-delay-ticks", delay},
                                 dir / "in_process", 90s);
  ASSERT_FALSE(rc.timed_out) << rc.transcript();
  ASSERT_FALSE(ri.timed_out) << ri.transcript();
  // Both scenarios expect more distance than these few seconds cover: exit 1 both ways.
  EXPECT_TRUE(rc.exit_code == 0 || rc.exit_code == 1) << rc.transcript();
  EXPECT_EQ(ri.exit_code, rc.exit_code) << ri.transcript();

  const json sc = read_json(cluster / "summary.json");
  const json si = read_json(inproc / "summary.json");
  ASSERT_TRUE(sc.is_object() && si.is_object());
  EXPECT_EQ(sc.value("complete", false), true) << sc.dump(2);
  EXPECT_EQ(si.value("complete", false), true) << si.dump(2);
  EXPECT_NEAR(si.value("sim_time_s", 0.0), c.duration_s, 1e-9);
  ASSERT_TRUE(si.contains("in_process")) << si.dump(2);
  EXPECT_EQ(si["in_process"].value("hosting", ""), "distributed");

  EXPECT_EQ(read_csv(cluster / "telemetry.csv").rows.size(),
            static_cast<std::size_t>(c.duration_s * 100 + 1));
  expect_same_file(cluster / "telemetry.csv", inproc / "telemetry.csv");
  expect_same_file(cluster / "bus.csv", inproc / "bus.csv");
  EXPECT_NEAR(si.value("distance_m", 0.0), sc.value("distance_m", 1.0), 1e-12);
  if (std::string(c.scenario).rfind("fig17_", 0) == 0) {
    const json& events = sc.at("behaviour_events");
    EXPECT_GT(events.at("step_high").at("activations").get<int>(), 0) << events.dump();
    EXPECT_GT(events.at("lift_body").at("activations").get<int>(), 0) << events.dump();
    EXPECT_EQ(events, si.at("behaviour_events"));
  }
  if (c.test_scenario) {
    // the faults were applied where they belong, at their ticks (the processes' logs)
    const std::string l1 = read_file(cluster / "logs" / "leg_L1.log");
    EXPECT_NE(l1.find("t=1.000000: wire fault noise on L1.servo.lift (value 300) applied"),
              std::string::npos)
        << l1;
    EXPECT_NE(read_file(cluster / "logs" / "leg_L2.log")
                  .find("t=4.200000: wire fault stuck on L2.step.hold (value 1) applied"),
              std::string::npos);
    EXPECT_EQ(read_file(cluster / "logs" / "leg_L3.log").find("wire fault"), std::string::npos);
    EXPECT_EQ(sc.at("wire_faults"), si.at("wire_faults"));
    EXPECT_EQ(sc.at("wire_faults").size(), 5U) << sc.dump(2);
  }
}

// incline_10: the front feet reach the slope after about 4 s, the body pitches from 5 s.
// fig17_box_medium: L1 hits the block at 5.2 s and recruits lift-body at 5.4 s.
INSTANTIATE_TEST_SUITE_P(
    ActuationDelay, ClusterMatchesInProcess,
    ::testing::Values(MatchCase{0, "flat_tripod", 6}, MatchCase{1, "flat_tripod", 6},
                      MatchCase{1, "incline_10", 10}, MatchCase{1, "fig17_box_medium", 8},
                      MatchCase{1, "wire_faults_6s", 6, true}),
    [](const auto& p) {
      const std::string name = "delay" + std::to_string(p.param.delay);
      return std::string(p.param.scenario) == "flat_tripod" ? name : name + "_" + p.param.scenario;
    });

TEST(LaunchModes, InProcessCentralisedWalks) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const Result r = run_hannibal(
      {"launch", scenario("flat_tripod.yaml").string(), "--duration", "6", "--out", run.string(),
       "--no-plots", "--no-progress", "--in-process", "--hosting", "centralised"},
      dir / "launch", 60s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.transcript();
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_EQ(s.value("complete", false), true) << s.dump(2);
  EXPECT_EQ(s["in_process"].value("hosting", ""), "centralised");
  // In-process, the launcher is the whole simulation: its own peak is the total.
  const json rss = s.value("peak_rss_kb", json::object());
  EXPECT_GT(rss.value("launcher", 0), 2048) << s.dump(2);
  EXPECT_EQ(rss.value("processes", -1), 0) << rss.dump();
  EXPECT_EQ(rss.value("total", 0), rss.value("launcher", -1)) << rss.dump();
  EXPECT_NEAR(s.value("sim_time_s", 0.0), 6.0, 1e-9);
  EXPECT_GT(s.value("distance_m", 0.0), 0.3) << s.dump(2);
  EXPECT_EQ(s.value("fell", true), false);
  const Csv tel = read_csv(run / "telemetry.csv");
  EXPECT_EQ(tel.rows.size(), 601u);
  EXPECT_NEAR(tel.number(tel.rows.size() - 1, "x"), s.value("distance_m", 0.0), 1e-6);
  // The legs really stepped: every leg has a recovery phase in the trace.
  for (std::string_view leg : kLegs) {
    double recovery = 0;
    for (std::size_t i = 0; i < tel.rows.size(); ++i)
      recovery += tel.number(i, std::string(leg) + "_recovery");
    EXPECT_GT(recovery, 50) << leg;
  }
}

TEST(LaunchModes, RealtimeIsPacedToWallClock) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const Result r =
      run_hannibal({"launch", scenario("flat_tripod.yaml").string(), "--mode", "realtime",
                    "--duration", "3", "--out", run.string(), "--no-plots", "--no-progress"},
                   dir / "launch", 60s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.transcript();
  EXPECT_GE(r.wall_s, 2.5) << "realtime finished faster than the wall clock\n" << r.transcript();
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_EQ(s.value("mode", ""), "realtime");
  EXPECT_EQ(s.value("complete", false), true) << s.dump(2);
  EXPECT_NEAR(s.value("sim_time_s", 0.0), 3.0, 1e-9);
  EXPECT_GE(s.value("wall_time_s", 0.0), 2.5);
  EXPECT_LE(s.value("real_time_factor", 99.0), 1.2) << "paced to real time";
  EXPECT_NE(read_file(run / "scenario.yaml").find("mode: realtime"), std::string::npos);
  EXPECT_EQ(read_csv(run / "telemetry.csv").rows.size(), 301u);
  // Lateness of ticks 0..300 against their scheduled wall time, p50 <= p99 <= max.
  for (const char* key : {"tick_lateness_us", "wake_lateness_us"}) {
    const json l = s.value("physics", json::object()).value(key, json());
    ASSERT_TRUE(l.is_object()) << key << ": " << s.dump(2);
    EXPECT_EQ(l.value("ticks", 0), 301) << key;
    EXPECT_LE(l.value("p50", -1), l.value("p99", -2)) << key << ": " << l.dump();
    EXPECT_LE(l.value("p99", -1), l.value("max", -2)) << key << ": " << l.dump();
  }
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
}

}  // namespace
}  // namespace hannibal::integration
