// Reliability: each of the nine processes SIGKILLed from outside (the scenario knows
// nothing of it) during start-up, mid-run and near the end. The launcher always returns in
// bounded time, nothing of the run is left running, the run directory is complete up to the
// failure (summary, logs, whole telemetry and bus rows) and the verdict names the process.
// A controller stopped for 3 s (SIGSTOP, SIGCONT) is absent, then rejoins; the run completes.
// In realtime, one stopped for 1 s is late, not absent.
#include <cerrno>
#include <ctime>
#include <regex>

#include "hannibal/transport/config.hpp"
#include "integration_util.hpp"

namespace hannibal::integration {
namespace {

using namespace std::chrono_literals;

enum class When { startup, mid_run, near_end };

struct KillCase {
  std::string process;
  When when;
};

std::string when_name(When w) {
  switch (w) {
    case When::startup: return "startup";
    case When::mid_run: return "mid_run";
    case When::near_end: return "near_end";
  }
  return "?";
}

// gtest prints a parameter in the test's description (and ctest's name): readably.
void PrintTo(const KillCase& c, std::ostream* os) {
  *os << c.process << " " << when_name(c.when);
}

std::string case_name(const ::testing::TestParamInfo<KillCase>& info) {
  return info.param.process + "_" + when_name(info.param.when);
}

// The pid of a run's process by its contract name (its executable, and --leg for a leg).
std::optional<pid_t> pid_of(const fs::path& run, const std::string& process) {
  const std::string program = process == "physics" ? "physics_server"
                              : process == "bus"   ? "bus_emulator"
                              : process == "body"  ? "body_process"
                                                   : "leg_process";
  for (pid_t pid : processes_using(run)) {
    const std::vector<std::string> args = cmdline_of(pid);
    if (args.empty() || fs::path(args[0]).filename() != program) continue;
    if (program != "leg_process") return pid;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] == "--leg" && "leg_" + args[i + 1] == process) return pid;
    }
  }
  return std::nullopt;
}

// Lines in a file that only grows (the telemetry as physics flushes it), read on from the
// last call's offset.
class LineCounter {
 public:
  explicit LineCounter(fs::path path) : path_(std::move(path)) {}
  std::size_t count() {
    std::ifstream in(path_, std::ios::binary);
    if (!in) return 0;
    in.seekg(static_cast<std::streamoff>(offset_));
    char buf[65536];
    while (in.read(buf, sizeof buf) || in.gcount() > 0) {
      const auto n = static_cast<std::size_t>(in.gcount());
      lines_ += static_cast<std::size_t>(std::count(buf, buf + n, '\n'));
      offset_ += n;
    }
    return lines_;
  }

 private:
  fs::path path_;
  std::size_t offset_ = 0;
  std::size_t lines_ = 0;
};

double epoch_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Every row has the header's columns, the file ends with a whole row, and (with column `t`
// at step `dt`) the rows are consecutive from 0. Returns the rows. (An empty file is the
// launcher's: the process never wrote it.)
Csv whole_rows(const fs::path& path, const std::string& t_column, double dt) {
  const std::string text = read_file(path);
  if (text.empty()) return {};
  EXPECT_EQ(text.back(), '\n') << path << " ends in a partial row";
  Csv csv = read_csv(path);
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    EXPECT_EQ(csv.rows[i].size(), csv.header.size()) << path << " row " << i;
    if (dt > 0) {
      EXPECT_NEAR(csv.number(i, t_column), static_cast<double>(i) * dt, 1e-6)
          << path << " row " << i;
    }
  }
  return csv;
}

bool is_controller(const std::string& p) {
  return p != "physics" && p != "bus";
}

class KillMatrix : public ::testing::TestWithParam<KillCase> {};

TEST_P(KillMatrix, LauncherReturnsCleanAndSaysWhy) {
  const KillCase& c = GetParam();
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  Child launcher = spawn_hannibal({"launch", test_scenario("kill_matrix.yaml").string(), "--out",
                                   run.string(), "--no-plots", "--no-progress"},
                                  dir / "launch");

  // Kill when the moment comes: the process exists (start-up), or physics has flushed the
  // telemetry rows of [0, 1 s) (mid-run) or of [0, 4 s) of 5 (near the end); it flushes
  // every 100 rows.
  const std::size_t rows_before = c.when == When::mid_run    ? 100
                                  : c.when == When::near_end ? 400
                                                             : 0;
  LineCounter telemetry(run / "telemetry.csv");
  std::optional<pid_t> target;
  double killed_at = 0;
  const bool killed = eventually(
      [&] {
        if (c.when != When::startup && telemetry.count() < rows_before + 1) return false;
        target = pid_of(run, c.process);
        if (!target) return false;
        killed_at = epoch_now();
        return ::kill(*target, SIGKILL) == 0;
      },
      30s);
  const Result r = wait_child(launcher, 60s);
  ASSERT_TRUE(killed) << c.process << " was never found to kill\n" << r.transcript();

  // The launcher returned, in bounded time, with the failure's exit code.
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(r.exit_code, 1) << r.transcript();

  // Nothing of the run is left: by command line, and every pid the launcher started.
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << "summary.json missing or malformed\n" << r.transcript();
  for (const char* p : kProcesses) {
    const json e = process_entry(s, p);
    ASSERT_TRUE(e.is_object()) << p << " not in the summary";
    EXPECT_FALSE(e["exit_code"].is_null()) << p << " not reaped: " << e.dump();
    for (const json& ev : e["events"]) {
      const std::string text = ev.get<std::string>();
      if (text.rfind("started pid ", 0) != 0) continue;
      const pid_t pid = std::stoi(text.substr(12));
      errno = 0;
      EXPECT_TRUE(::kill(pid, 0) != 0 && errno == ESRCH) << p << " pid " << pid << " still exists";
    }
  }
  const json killed_entry = process_entry(s, c.process);
  EXPECT_EQ(killed_entry.value("signal", 0), SIGKILL) << killed_entry.dump();

  // The verdict: incomplete, and why, naming the process.
  EXPECT_FALSE(s.value("complete", true)) << s.dump(2);
  EXPECT_FALSE(s.value("passed", true));
  const std::string reason = s.value("incomplete_reason", std::string());
  EXPECT_NE(reason.find(c.process), std::string::npos) << "reason: " << reason;
  ASSERT_TRUE(s["checks"].is_array() && !s["checks"].empty());
  EXPECT_EQ(s["checks"][0].value("name", std::string()), "run_complete");
  EXPECT_NE(s["checks"][0].value("detail", std::string()).find(c.process), std::string::npos)
      << s["checks"][0].dump();

  // The files: the resolved scenario, a log per process, whole rows up to the failure.
  EXPECT_TRUE(fs::exists(run / "scenario.yaml"));
  for (const char* p : kProcesses) {
    const fs::path log = run / "logs" / (std::string(p) + ".log");
    EXPECT_TRUE(fs::exists(log)) << log;
    if (c.when != When::startup) {
      EXPECT_GT(fs::file_size(log), 0U) << log;
    }
  }
  if (fs::exists(run / "bus.csv")) whole_rows(run / "bus.csv", "", 0);
  if (c.when == When::startup) {
    if (fs::exists(run / "telemetry.csv")) whole_rows(run / "telemetry.csv", "t", 0.01);
    return;
  }
  const Csv tel = whole_rows(run / "telemetry.csv", "t", 0.01);
  EXPECT_GE(tel.rows.size(), rows_before) << "rows written before the kill were lost";
  if (!is_controller(c.process)) return;

  // A controller: the run went on to the end without it; physics stopped waiting for it at
  // once (the launcher's announcement), long before the 2 s deadline.
  EXPECT_EQ(tel.rows.size(), 501U);
  const auto node = model::node_from_name(c.process);
  ASSERT_TRUE(node.has_value());
  const auto present = [&](std::size_t row) {
    return (static_cast<long>(tel.number(row, "present_mask")) >> *node) & 1;
  };
  EXPECT_EQ(present(rows_before - 1), 1);
  EXPECT_EQ(present(tel.rows.size() - 1), 0);
  ASSERT_TRUE(s["departures"].is_array() && s["departures"].size() == 1) << s["departures"].dump();
  const json& d = s["departures"][0];
  EXPECT_EQ(d.value("process", std::string()), c.process);
  EXPECT_EQ(d.value("how", std::string()), "process exited: killed by signal 9");
  const auto tick = d.value("tick", 0U);
  ASSERT_LT(tick, tel.rows.size());
  EXPECT_EQ(present(tick), 0) << "absent from its departure tick";
  EXPECT_EQ(present(tick - 1), 1) << "present until its departure tick";
  EXPECT_EQ(s.value("deadline_misses", -1), 0);
  const double latency_ms = 1000.0 * (d.value("wall_time", 0.0) - killed_at);
  std::cout << c.process << " killed " << when_name(c.when)
            << ": absent from t=" << d.value("t", 0.0) << " s, " << latency_ms
            << " ms after the kill (the launcher announced it "
            << d.value("announce_latency_ms", -1.0) << " ms before)\n";
  RecordProperty("detection_latency_ms", std::to_string(latency_ms));
  EXPECT_LT(latency_ms, 1000.0) << "detected by the deadline, not by the announcement";
}

std::vector<KillCase> all_cases() {
  std::vector<KillCase> cases;
  for (const char* p : kProcesses) {
    for (When w : {When::startup, When::mid_run, When::near_end}) cases.push_back({p, w});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(All, KillMatrix, ::testing::ValuesIn(all_cases()), case_name);

TEST(StoppedController, IsAbsentThenRejoinsAndTheRunCompletes) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  // 40 sim s: stopped at t = 2 for 3 s of wall time, of which physics waits 2 s; the other
  // 1 s at full speed without L2 must leave the run time to hear L2 again, however fast
  // the machine (20 s were done 0.6 s after the SIGCONT on an idle CI machine).
  Child launcher = spawn_hannibal({"launch", test_scenario("kill_matrix.yaml").string(), "--out",
                                   run.string(), "--duration", "40", "--no-plots", "--no-progress"},
                                  dir / "launch");
  LineCounter telemetry(run / "telemetry.csv");
  std::optional<pid_t> target;
  const bool stopped = eventually(
      [&] {
        if (telemetry.count() < 202) return false;
        target = pid_of(run, "leg_L2");
        return target && ::kill(*target, SIGSTOP) == 0;
      },
      30s);
  if (stopped) {
    std::this_thread::sleep_for(3s);
    ::kill(*target, SIGCONT);
  }
  const Result r = wait_child(launcher, 60s);
  ASSERT_TRUE(stopped) << r.transcript();
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(r.exit_code, 0) << r.transcript();
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_TRUE(s.value("complete", false)) << s.dump(2);
  EXPECT_GE(s.value("deadline_misses", 0), 1);
  ASSERT_TRUE(s["departures"].is_array() && !s["departures"].empty()) << s.dump(2);
  EXPECT_EQ(s["departures"][0].value("process", std::string()), "leg_L2");
  EXPECT_EQ(s["departures"][0].value("how", std::string()), "deadline");

  const Csv tel = whole_rows(run / "telemetry.csv", "t", 0.01);
  ASSERT_EQ(tel.rows.size(), 4001U);
  const auto l2 = [&](std::size_t row) {
    return (static_cast<long>(tel.number(row, "present_mask")) >> 2) & 1;
  };
  EXPECT_EQ(l2(100), 1);
  const auto absent_from = static_cast<std::size_t>(s["departures"][0].value("tick", 0U));
  ASSERT_LT(absent_from, tel.rows.size());
  EXPECT_EQ(l2(absent_from), 0);
  std::size_t back = absent_from;
  while (back < tel.rows.size() && l2(back) == 0) ++back;
  ASSERT_LT(back, tel.rows.size()) << "L2 never rejoined";
  for (std::size_t i = back; i < tel.rows.size(); ++i) ASSERT_EQ(l2(i), 1) << "row " << i;
  std::cout << "leg_L2 stopped: absent from t=" << tel.number(absent_from, "t")
            << " s, back at t=" << tel.number(back, "t") << " s\n";
}

// Realtime: a controller that is late (stopped from outside for 0.5 s, inside the 2 s
// deadline, and inside the 64 ticks its DDS readers keep) is late, not absent. Its leg holds its
// last command, it stays on the bus, and what the bus delivered to it meanwhile is handed to its
// next step: here, among others, the body's one broadcast of a new gait, sent while it was stopped.
TEST(StoppedController, LateInRealtimeStaysPresentAndGetsWhatTheBusDeliveredMeanwhile) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  const transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 59U);
  const std::string domain = std::to_string(lease.id());
  Child launcher = spawn_hannibal(
      {"launch", test_scenario("tripod_6s.yaml").string(), "--mode", "realtime", "--duration", "7",
       "--domain", domain, "--out", run.string(), "--no-plots", "--no-progress"},
      dir / "launch");
  LineCounter telemetry(run / "telemetry.csv");
  std::optional<pid_t> target;
  const bool stopped = eventually(
      [&] {
        if (telemetry.count() < 201) return false;  // t = 2 s
        target = pid_of(run, "leg_L2");
        return target && ::kill(*target, SIGSTOP) == 0;
      },
      30s);
  Result drive;
  if (stopped) {
    const auto stopped_at = Clock::now();
    drive =
        run_hannibal({"drive", "--domain", domain, "--send", "gait=ripple"}, dir / "drive", 20s);
    std::this_thread::sleep_until(stopped_at + 500ms);
    ::kill(*target, SIGCONT);
  }
  const Result r = wait_child(launcher, 60s);
  ASSERT_TRUE(stopped) << r.transcript();
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(drive.exit_code, 0) << drive.transcript();
  // 0, or 1 if the stall and the slower gait cost the 6 s walk's distance (its verdict).
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.transcript();
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_TRUE(s.value("complete", false)) << s.dump(2);
  EXPECT_GE(s.value("deadline_misses", 0), 25) << "L2 was late for about 50 ticks";
  EXPECT_TRUE(s["departures"].is_array() && s["departures"].empty()) << s["departures"].dump(2);

  const Csv tel = whole_rows(run / "telemetry.csv", "t", 0.01);
  ASSERT_EQ(tel.rows.size(), 701U);
  const std::size_t l2_bit = 2;
  for (std::size_t i = 0; i < tel.rows.size(); ++i) {
    ASSERT_EQ((static_cast<long>(tel.number(i, "present_mask")) >> l2_bit) & 1, 1)
        << "late is not absent; t=" << tel.number(i, "t");
  }
  // The ripple's M (6) reached L2: its clock counts past the tripod's 4.
  double l2_max_phase = 0.0;
  for (std::size_t i = 300; i < tel.rows.size(); ++i)
    l2_max_phase = std::max(l2_max_phase, tel.number(i, "L2_phase"));
  EXPECT_GE(l2_max_phase, 5.0) << "L2 never heard the new gait";
  EXPECT_FALSE(s.value("fell", true));
  EXPECT_GT(tel.number(tel.rows.size() - 1, "x"), tel.number(400, "x") + 0.05)
      << "the robot walks on after L2's stall";
  const std::string log = read_file(run / "logs" / "leg_L2.log");
  std::smatch handed;
  ASSERT_TRUE(std::regex_search(log, handed, std::regex("(\\d+) frames of skipped ticks handed")))
      << log;
  EXPECT_GE(std::stoi(handed[1].str()), 1) << "what the bus delivered while it was stopped";
}

// Killed from outside while the scenario has it paused: at the resume nothing answers, and
// physics must not wait the 30 s a rejoining node gets.
TEST(StoppedController, KilledWhilePausedIsNotWaitedForAtTheResume) {
  const fs::path dir = test_dir();
  const fs::path run = dir / "run";
  Child launcher = spawn_hannibal({"launch", test_scenario("pause_leg.yaml").string(), "--out",
                                   run.string(), "--no-plots", "--no-progress"},
                                  dir / "launch");
  LineCounter telemetry(run / "telemetry.csv");
  std::optional<pid_t> target;
  const bool killed = eventually(
      [&] {
        if (telemetry.count() < 201) return false;  // t = 2 s: paused since t = 1 s
        target = pid_of(run, "leg_L3");
        return target && ::kill(*target, SIGKILL) == 0;
      },
      30s);
  const Result r = wait_child(launcher, 60s);
  ASSERT_TRUE(killed) << r.transcript();
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_LT(r.wall_s, 15.0) << "waited for the dead leg at its resume\n" << r.transcript();
  EXPECT_EQ(r.exit_code, 1) << r.transcript();
  EXPECT_TRUE(processes_using(run).empty()) << describe(processes_using(run));
  const json s = read_json(run / "summary.json");
  ASSERT_TRUE(s.is_object()) << r.transcript();
  EXPECT_FALSE(s.value("complete", true));
  EXPECT_NE(s.value("incomplete_reason", std::string()).find("leg_L3"), std::string::npos);
  EXPECT_EQ(s.value("deadline_misses", -1), 0) << s["departures"].dump();
  const Csv tel = whole_rows(run / "telemetry.csv", "t", 0.01);
  ASSERT_EQ(tel.rows.size(), 501U);
  const auto l3 = [&](std::size_t row) {
    return (static_cast<long>(tel.number(row, "present_mask")) >> 3) & 1;
  };
  EXPECT_EQ(l3(50), 1);
  for (std::size_t i = 100; i < tel.rows.size(); ++i) ASSERT_EQ(l3(i), 0) << "row " << i;
}

}  // namespace
}  // namespace hannibal::integration
