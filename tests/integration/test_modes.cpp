// The other ways to run: in-process (distributed hosting must match the cluster byte for
// byte; centralised hosting must walk) and realtime (paced to the wall clock).
#include <map>
#include <vector>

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
// The centralised hosting too: the satellites' readings and the master's targets cross the
// bus model in both modes, and the master's reports of every leg reach the telemetry.
struct MatchCase {
  int delay;
  const char* scenario;
  int duration_s;
  const char* hosting = "distributed";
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
  const Result rc =
      run_hannibal({"launch", file, "--duration", duration, "--out", cluster.string(), "--no-plots",
                    "--no-progress", "--hosting", c.hosting, "--actuation-delay-ticks", delay},
                   dir / "cluster", 90s);
  const Result ri = run_hannibal(
      {"launch", file, "--duration", duration, "--out", inproc.string(), "--no-plots",
       "--no-progress", "--in-process", "--hosting", c.hosting, "--actuation-delay-ticks", delay},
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
  EXPECT_EQ(si["in_process"].value("hosting", ""), c.hosting);
  EXPECT_EQ(sc.value("hosting", ""), c.hosting);
  EXPECT_EQ(si.value("hosting", ""), c.hosting);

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
INSTANTIATE_TEST_SUITE_P(ActuationDelay, ClusterMatchesInProcess,
                         ::testing::Values(MatchCase{0, "flat_tripod", 6},
                                           MatchCase{1, "flat_tripod", 6},
                                           MatchCase{1, "incline_10", 10},
                                           MatchCase{1, "fig17_box_medium", 8},
                                           MatchCase{1, "flat_tripod", 6, "centralised"},
                                           MatchCase{0, "flat_tripod", 6, "centralised"},
                                           MatchCase{1, "wire_faults_6s", 6, "distributed", true}),
                         [](const auto& p) {
                           std::string name = "delay" + std::to_string(p.param.delay);
                           if (std::string(p.param.scenario) != "flat_tripod")
                             name += "_" + std::string(p.param.scenario);
                           if (std::string(p.param.hosting) != "distributed")
                             name += "_" + std::string(p.param.hosting);
                           return name;
                         });

// Hannibal's own topology on the cluster (paper §2.4): the network on the master (the body
// process), the legs satellites exchanging readings and targets with it every 100 ms over
// the bus. The paper's bus was busy 30 % of the time; ours carries 6 legs x (6 readings + 3
// targets) frames of 47 bits every 100 ms, 25.4 % at 100 kbit/s (docs/contracts.md §7.5).
TEST(LaunchCentralised, BusCarriesTheSatelliteTrafficAndTheRobotWalks) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const Result r =
      run_hannibal({"launch", scenario("flat_tripod.yaml").string(), "--hosting", "centralised",
                    "--out", run.string(), "--no-plots", "--no-progress"},
                   dir / "launch", 120s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_EQ(s.value("complete", false), true) << s.dump(2);
  EXPECT_EQ(s.value("hosting", ""), "centralised");
  // flat_tripod's distance, fall and tilt expectations hold (1.50 m of the distributed
  // 1.56). Its duty factor from contact is 0.50-0.55 (the middle legs, 0.01 over the check's
  // bound: the targets come two ticks after a stage starts, so the feet lift 20 ms late).
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.transcript();
  for (const json& check : s.at("checks")) {
    const std::string name = check.value("name", "");
    if (name == "min_distance_m" || name == "no_fall" || name == "max_abs_roll_deg" ||
        name == "max_abs_pitch_deg" || name == "run_complete") {
      EXPECT_TRUE(check.value("passed", false)) << check.dump();
    }
  }
  EXPECT_GE(s.value("distance_m", 0.0), 1.0);

  const json bus = read_json(run / "bus_stats.json");
  const double u = bus.value("utilization", 0.0);
  EXPECT_GE(u, 0.25) << bus.dump(2);
  EXPECT_LE(u, 0.35) << bus.dump(2);
  const json& classes = bus.at("classes");
  EXPECT_EQ(classes.at("inter_leg").value("frames", -1), 0) << classes.dump(2);
  EXPECT_GT(classes.at("sensor").value("frames", 0), 0);
  EXPECT_GT(classes.at("command").value("frames", 0), 0);
  EXPECT_NEAR(classes.at("sensor").value("utilization", 0.0) +
                  classes.at("command").value("utilization", 0.0),
              u, 1e-9);

  // Sensor frames at 10 Hz per satellite: per leg, six readings queued together every 0.1 s
  // (t = 0, 0.1, ..., 20.0; of the last tick's only those that ended within the run are
  // traced); between them, a touch-down's three (lift and extension pots, ankle), at most
  // one per period, one per step of the leg after start-up.
  const Csv trace = read_csv(run / "bus.csv");
  for (std::string_view leg : kLegs) {
    std::map<double, std::vector<int>> per_instant;
    for (std::size_t i = 0; i < trace.rows.size(); ++i) {
      if (trace.text(i, "src") != std::string(leg) || trace.text(i, "dst") != "body") continue;
      const int wire = std::stoi(trace.text(i, "wire"));
      if (wire < 0xE0 || wire >= 0xE6) continue;
      EXPECT_EQ(trace.text(i, "status"), "delivered");
      per_instant[trace.number(i, "t_queued")].push_back(wire);
    }
    double previous = -0.1;
    int periods = 0;
    int touchdowns = 0;
    double last_touchdown = -1.0;
    for (const auto& [t, wires] : per_instant) {
      const bool periodic = std::abs(t - previous - 0.1) < 1e-9;
      if (periodic) {
        if (t < 19.95) {
          EXPECT_EQ(wires.size(), 6u) << leg << " at " << t;
        }
        previous = t;
        ++periods;
        continue;
      }
      ++touchdowns;
      EXPECT_LT(t, previous + 0.1) << leg << " at " << t << ": a period was missed";
      EXPECT_EQ(wires, (std::vector<int>{0xE0, 0xE2, 0xE5})) << leg << " at " << t;
      EXPECT_GE(t - last_touchdown, 0.1 - 1e-9) << leg << " at " << t;
      last_touchdown = t;
    }
    EXPECT_GE(periods, 200) << leg;
    EXPECT_LE(periods, 201) << leg;
    // 20 s of tripod (a step every 2.4 s): 7 or 8 steps after the start-up's, and the front
    // legs' ankles leave the ground for over a period in some supports (8-9 middle and
    // rear, 14-15 front, measured).
    EXPECT_GE(touchdowns, 6) << leg;
    EXPECT_LE(touchdowns, 17) << leg;
  }
}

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
  // The satellites' 10 Hz loop walks about 2/3 of the distributed distance (0.29 m of
  // 0.43 m in these 6 s; gait_test Hosting.*): more than 0.2 m is walking, not standing.
  EXPECT_GT(s.value("distance_m", 0.0), 0.2) << s.dump(2);
  EXPECT_EQ(s.value("hosting", ""), "centralised");
  EXPECT_GT(s["bus"].value("utilization", 0.0), 0.25) << "readings and targets cross the bus";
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
  // Each controller's response time, physics' send to its command's arrival: most ticks
  // answered in time (a machine at load 9 answered 274 of 301), and a DDS round trip is
  // never free.
  const json response = s.value("physics", json::object()).value("response_us_by_process", json());
  ASSERT_TRUE(response.is_object()) << s.dump(2);
  for (const char* process : {"body", "leg_L1", "leg_R3"}) {
    const json l = response.value(process, json());
    ASSERT_TRUE(l.is_object()) << process << ": " << response.dump();
    EXPECT_GE(l.value("ticks", 0), 240) << process << ": " << l.dump();
    EXPECT_GT(l.value("p50", 0), 0) << process << ": " << l.dump();
    EXPECT_LE(l.value("p50", -1), l.value("p99", -2)) << process << ": " << l.dump();
    EXPECT_LE(l.value("p99", -1), l.value("max", -2)) << process << ": " << l.dump();
  }
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
}

}  // namespace
}  // namespace hannibal::integration
