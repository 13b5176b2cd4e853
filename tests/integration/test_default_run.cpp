// The default scenario end to end: exit 0, every file and summary key of docs/contracts.md §6,
// telemetry and bus traces in the contract format; and runs/latest without --out.
#include <regex>
#include <set>

#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

void expect_number(const json& j, const char* key, const std::string& where) {
  ASSERT_TRUE(j.contains(key)) << where << " has no '" << key << "'";
  EXPECT_TRUE(j[key].is_number()) << where << "." << key << " = " << j[key].dump();
}

void expect_count(const json& j, const char* key, const std::string& where) {
  ASSERT_TRUE(j.contains(key)) << where << " has no '" << key << "'";
  EXPECT_TRUE(j[key].is_number_integer()) << where << "." << key << " = " << j[key].dump();
  if (j[key].is_number_integer()) {
    EXPECT_GE(j[key].get<long long>(), 0) << where << "." << key;
  }
}

TEST(LaunchDefault, PassesAndWritesEveryFileAndSummaryKey) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const Result r = run_hannibal(
      {"launch", scenario("default.yaml").string(), "--out", run.string(), "--no-progress"},
      dir / "launch", 120s);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  ASSERT_EQ(r.exit_code, 0) << r.transcript();
  EXPECT_NE(r.out.find("PASSED"), std::string::npos) << r.transcript();

  // Every file of the run directory.
  for (const char* f : {"scenario.yaml", "summary.json", "telemetry.csv", "bus.csv",
                        "bus_stats.json", "bus_utilization.csv", "physics_stats.json"}) {
    EXPECT_TRUE(fs::is_regular_file(run / f)) << f;
    EXPECT_GT(fs::exists(run / f) ? fs::file_size(run / f) : 0, 0u) << f << " is empty";
  }
  for (const char* p : kProcesses) {
    const fs::path log = run / "logs" / (std::string(p) + ".log");
    ASSERT_TRUE(fs::is_regular_file(log)) << log;
    EXPECT_GT(fs::file_size(log), 0u) << log << " is empty";
  }
  const std::string png = read_file(run / "plots" / "gait.png");
  ASSERT_GT(png.size(), 1000u) << "plots/gait.png missing or tiny";
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << "plots/gait.png is not a PNG";

  // The resolved scenario: defaults filled in.
  const std::string yaml = read_file(run / "scenario.yaml");
  for (const char* line : {"name: default", "duration_s: 20", "seed: 1", "mode: lockstep",
                           "gait: tripod", "deadline_ms:", "tick_ms: 10"}) {
    EXPECT_NE(yaml.find(line), std::string::npos) << "scenario.yaml lacks '" << line << "':\n"
                                                  << yaml;
  }

  // summary.json: every key of §7, with sensible values.
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << "summary.json missing or not JSON";
  EXPECT_EQ(s.value("scenario", ""), "default");
  ASSERT_TRUE(s.contains("seed") && s["seed"].is_number_integer()) << s.dump(2);
  EXPECT_EQ(s["seed"].get<int>(), 1);
  EXPECT_EQ(s.value("mode", ""), "lockstep");
  EXPECT_EQ(s.value("complete", false), true);
  for (const char* k : {"sim_time_s", "wall_time_s", "real_time_factor", "distance_m",
                        "max_abs_roll_deg", "max_abs_pitch_deg"}) {
    expect_number(s, k, "summary");
  }
  if (HasFatalFailure()) return;
  EXPECT_NEAR(s["sim_time_s"].get<double>(), 20.0, 1e-9);
  EXPECT_GT(s["wall_time_s"].get<double>(), 0.0);
  EXPECT_LT(s["wall_time_s"].get<double>(), r.wall_s + 0.1)
      << "the run took longer than the launcher lived";
  EXPECT_NEAR(s["real_time_factor"].get<double>(), 20.0 / s["wall_time_s"].get<double>(), 1e-3);
  EXPECT_GE(s["distance_m"].get<double>(), 1.0);
  ASSERT_TRUE(s.contains("fell") && s["fell"].is_boolean());
  EXPECT_FALSE(s["fell"].get<bool>());
  EXPECT_LT(s["max_abs_roll_deg"].get<double>(), 10.0);
  EXPECT_LT(s["max_abs_pitch_deg"].get<double>(), 10.0);
  EXPECT_GE(s["max_abs_roll_deg"].get<double>(), 0.0);

  ASSERT_TRUE(s.contains("duty_factor") && s["duty_factor"].is_object()) << s.dump(2);
  EXPECT_EQ(s["duty_factor"].size(), 6u) << s["duty_factor"].dump();
  for (std::string_view leg : kLegs) {
    ASSERT_TRUE(s["duty_factor"].contains(leg)) << leg;
    ASSERT_TRUE(s["duty_factor"][leg].is_number()) << leg << ": " << s["duty_factor"][leg].dump();
    EXPECT_NEAR(s["duty_factor"][leg].get<double>(), 0.5, 0.05) << "tripod duty factor of " << leg;
  }

  ASSERT_TRUE(s.contains("bus") && s["bus"].is_object());
  const json& bus = s["bus"];
  expect_number(bus, "utilization", "bus");
  expect_count(bus, "frames", "bus");
  expect_count(bus, "dropped", "bus");
  expect_count(bus, "nacked", "bus");
  ASSERT_TRUE(bus.contains("latency_us") && bus["latency_us"].is_object()) << bus.dump(2);
  for (const char* k : {"p50", "p99", "max"}) expect_number(bus["latency_us"], k, "bus.latency_us");
  if (HasFatalFailure() || HasFailure()) return;
  EXPECT_GT(bus["utilization"].get<double>(), 0.0);
  EXPECT_LE(bus["utilization"].get<double>(), 0.30) << "duty cap is 0.30";
  EXPECT_GT(bus["frames"].get<long long>(), 0);
  EXPECT_EQ(bus["dropped"].get<long long>(), 0);
  EXPECT_EQ(bus["nacked"].get<long long>(), 0);
  const double p50 = bus["latency_us"]["p50"].get<double>();
  const double p99 = bus["latency_us"]["p99"].get<double>();
  const double pmax = bus["latency_us"]["max"].get<double>();
  EXPECT_GT(p50, 0.0);
  EXPECT_LE(p50, p99);
  EXPECT_LE(p99, pmax);

  ASSERT_TRUE(s.contains("processes") && s["processes"].is_array());
  std::set<std::string> names;
  long long processes_rss_kb = 0;
  for (const json& p : s["processes"]) {
    ASSERT_TRUE(p.contains("name") && p["name"].is_string()) << p.dump();
    names.insert(p["name"].get<std::string>());
    ASSERT_TRUE(p.contains("exit_code") && p["exit_code"].is_number_integer()) << p.dump();
    EXPECT_EQ(p["exit_code"].get<int>(), 0) << p.dump();
    ASSERT_TRUE(p.contains("restarts") && p["restarts"].is_number_integer()) << p.dump();
    EXPECT_EQ(p["restarts"].get<int>(), 0) << p.dump();
    // Peak RSS from wait4: a process linking Cyclone and spdlog holds more than 2 MiB; none
    // of them near 1 GiB.
    ASSERT_TRUE(p.contains("peak_rss_kb") && p["peak_rss_kb"].is_number_integer()) << p.dump();
    EXPECT_GT(p["peak_rss_kb"].get<long long>(), 2048) << p.dump();
    EXPECT_LT(p["peak_rss_kb"].get<long long>(), 1024 * 1024) << p.dump();
    processes_rss_kb += p["peak_rss_kb"].get<long long>();
  }
  EXPECT_EQ(names, std::set<std::string>(std::begin(kProcesses), std::end(kProcesses)));
  EXPECT_EQ(s["processes"].size(), 9u);
  // The run's peak RSS: the launcher's own, the sum of the processes' and the total.
  ASSERT_TRUE(s.contains("peak_rss_kb") && s["peak_rss_kb"].is_object()) << s.dump(2);
  const json& rss = s["peak_rss_kb"];
  expect_count(rss, "launcher", "peak_rss_kb");
  expect_count(rss, "processes", "peak_rss_kb");
  expect_count(rss, "total", "peak_rss_kb");
  if (HasFatalFailure()) return;
  EXPECT_GT(rss["launcher"].get<long long>(), 2048) << rss.dump();
  EXPECT_EQ(rss["processes"].get<long long>(), processes_rss_kb) << rss.dump();
  EXPECT_EQ(rss["total"].get<long long>(),
            rss["launcher"].get<long long>() + rss["processes"].get<long long>())
      << rss.dump();

  // Lockstep does not pace: no tick lateness.
  EXPECT_FALSE(s.value("physics", json::object()).contains("tick_lateness_us")) << s.dump(2);
  EXPECT_FALSE(s.value("physics", json::object()).contains("wake_lateness_us")) << s.dump(2);

  expect_count(s, "deadline_misses", "summary");
  if (s["deadline_misses"].is_number_integer()) {
    EXPECT_EQ(s["deadline_misses"].get<long long>(), 0);
  }

  ASSERT_TRUE(s.contains("afsm_count") && s["afsm_count"].is_object()) << s.dump(2);
  for (const char* p : {"body", "leg_L1", "leg_L2", "leg_L3", "leg_R1", "leg_R2", "leg_R3"}) {
    ASSERT_TRUE(s["afsm_count"].contains(p))
        << "afsm_count lacks " << p << ": " << s["afsm_count"].dump();
    ASSERT_TRUE(s["afsm_count"][p].is_number_integer());
    EXPECT_GT(s["afsm_count"][p].get<int>(), 0) << p;
  }

  ASSERT_TRUE(s.contains("passed") && s["passed"].is_boolean());
  EXPECT_TRUE(s["passed"].get<bool>());
  ASSERT_TRUE(s.contains("checks") && s["checks"].is_array());
  std::set<std::string> checks;
  for (const json& c : s["checks"]) {
    ASSERT_TRUE(c.contains("name") && c["name"].is_string()) << c.dump();
    ASSERT_TRUE(c.contains("passed") && c["passed"].is_boolean()) << c.dump();
    ASSERT_TRUE(c.contains("detail") && c["detail"].is_string()) << c.dump();
    EXPECT_TRUE(c["passed"].get<bool>()) << c.dump();
    EXPECT_FALSE(c["detail"].get<std::string>().empty()) << c.dump();
    checks.insert(c["name"].get<std::string>());
  }
  // default.yaml's expect block, one check per key, plus run_complete.
  for (const char* c : {"run_complete", "min_distance_m", "no_fall", "max_abs_roll_deg",
                        "max_abs_pitch_deg", "duty_factor"}) {
    EXPECT_EQ(checks.count(c), 1u) << "no check " << c;
  }

  // telemetry.csv: contract columns, one row per tick.
  const Csv tel = read_csv(run / "telemetry.csv");
  const std::vector<std::string> first = {"t", "x", "y", "z", "roll", "pitch", "yaw"};
  ASSERT_GE(tel.header.size(), first.size() + 18);
  EXPECT_EQ(std::vector<std::string>(tel.header.begin(), tel.header.begin() + 7), first);
  for (std::string_view leg : kLegs) {
    for (const char* suffix : {"_phase", "_recovery", "_contact"}) {
      EXPECT_GE(tel.index(std::string(leg) + suffix), 0) << "telemetry.csv lacks " << leg << suffix;
    }
  }
  ASSERT_EQ(tel.rows.size(), 2001u) << "20 s / 0.01 s + 1 rows";
  for (std::size_t i = 0; i < tel.rows.size(); ++i) {
    ASSERT_EQ(tel.rows[i].size(), tel.header.size()) << "row " << i;
    ASSERT_NEAR(tel.number(i, "t"), static_cast<double>(i) * 0.01, 1e-6) << "row " << i;
    for (std::string_view leg : kLegs) {
      for (const char* suffix : {"_recovery", "_contact"}) {
        const double v = tel.number(i, std::string(leg) + suffix);
        ASSERT_TRUE(v == 0.0 || v == 1.0) << "row " << i << " " << leg << suffix << " = " << v;
      }
      ASSERT_TRUE(std::isfinite(tel.number(i, std::string(leg) + "_phase"))) << "row " << i;
    }
  }
  // Every leg recovers (swings) and touches down during the walk.
  for (std::string_view leg : kLegs) {
    double recovery = 0;
    double contact = 0;
    for (std::size_t i = 0; i < tel.rows.size(); ++i) {
      recovery += tel.number(i, std::string(leg) + "_recovery");
      contact += tel.number(i, std::string(leg) + "_contact");
    }
    EXPECT_GT(recovery, 200) << leg;
    EXPECT_GT(contact, 200) << leg;
  }
  // distance_m is the body displacement along +x (the start heading), from the same rows.
  EXPECT_NEAR(tel.number(0, "x"), 0.0, 1e-3);
  EXPECT_NEAR(tel.number(tel.rows.size() - 1, "x"), s["distance_m"].get<double>(), 1e-6);

  // bus.csv: the contract header, one row per frame.
  const Csv bcsv = read_csv(run / "bus.csv");
  EXPECT_EQ(bcsv.header, (std::vector<std::string>{"t_queued", "t_start", "t_end", "src", "dst",
                                                   "wire", "value", "status"}));
  ASSERT_GE(bcsv.rows.size(), 1u);
  EXPECT_EQ(static_cast<long long>(bcsv.rows.size()), bus["frames"].get<long long>())
      << "one row per frame (nothing was dropped)";
  const std::set<std::string> nodes = {"body", "L1", "L2", "L3", "R1", "R2", "R3"};
  for (std::size_t i = 0; i < bcsv.rows.size(); ++i) {
    ASSERT_EQ(bcsv.rows[i].size(), 8u) << "bus.csv row " << i;
    const double q = bcsv.number(i, "t_queued");
    const double a = bcsv.number(i, "t_start");
    const double b = bcsv.number(i, "t_end");
    EXPECT_LE(q, a) << "row " << i;
    EXPECT_LT(a, b) << "row " << i;
    EXPECT_LE(b, 20.01) << "row " << i;
    EXPECT_EQ(nodes.count(bcsv.rows[i][3]), 1u) << "src " << bcsv.rows[i][3];
    EXPECT_EQ(bcsv.rows[i][7], "delivered") << "row " << i;
  }

  // Nothing outlives the launcher.
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
}

TEST(LaunchDefault, WithoutOutMakesTimestampedRunAndLatestLink) {
  const fs::path dir = test_dir();
  const fs::path cwd = dir / "cwd";
  fs::create_directories(cwd);
  const Result r = run_hannibal({"launch", scenario("default.yaml").string(), "--duration", "1",
                                 "--no-plots", "--no-progress"},
                                dir / "launch", 60s, cwd);
  ASSERT_FALSE(r.timed_out) << r.transcript();
  // 1 s is too short for default's 1 m: expectations fail, but the run is complete.
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.transcript();

  const fs::path latest = cwd / "runs" / "latest";
  ASSERT_TRUE(fs::is_symlink(latest)) << "runs/latest is not a symlink";
  const fs::path target = fs::read_symlink(latest);
  EXPECT_TRUE(target.is_relative()) << "runs/latest -> " << target << " (should be relative)";
  EXPECT_TRUE(
      std::regex_match(target.filename().string(), std::regex(R"(default-\d{8}-\d{6}(-\d+)?)")))
      << "runs/latest -> " << target;
  const fs::path real = fs::canonical(latest);
  EXPECT_EQ(real.parent_path(), fs::canonical(cwd / "runs"));
  EXPECT_NE(r.out.find(real.string()), std::string::npos) << "the console names the run directory\n"
                                                          << r.transcript();

  // Exactly one run directory besides the link, and it is the full record.
  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(cwd / "runs"))
    entries.push_back(e.path().filename().string());
  EXPECT_EQ(entries.size(), 2u);
  for (const char* f : {"scenario.yaml", "summary.json", "telemetry.csv", "bus.csv"}) {
    EXPECT_TRUE(fs::is_regular_file(latest / f)) << f;
  }
  const json s = read_json(latest / "summary.json");
  ASSERT_TRUE(s.is_object());
  EXPECT_EQ(s.value("scenario", ""), "default");
  EXPECT_EQ(s.value("complete", false), true) << s.dump(2);
  EXPECT_NEAR(s.value("sim_time_s", 0.0), 1.0, 1e-9);
  EXPECT_EQ(fs::path(s.value("run_dir", "")), real);
  EXPECT_EQ(read_csv(latest / "telemetry.csv").rows.size(), 101u);
  EXPECT_TRUE(processes_using(real).empty()) << describe(processes_using(real));
}

}  // namespace
}  // namespace hannibal::integration
