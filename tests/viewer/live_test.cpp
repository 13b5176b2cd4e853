// `hannibal launch --view`: the page's stream follows a running (in-process) run to its end,
// and the run's files are the bytes of the same run without the viewer.
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/transport/config.hpp"
#include "hannibal/viewer/run_data.hpp"

namespace fs = std::filesystem;
using hannibal::cluster::spawn;
using hannibal::cluster::wait_exit_for;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

hannibal::cluster::SpawnOptions to_log(const fs::path& log) {
  hannibal::cluster::SpawnOptions o;
  o.stdout_file = log;
  o.stderr_file = log;
  return o;
}

}  // namespace

TEST(LiveView, StreamFollowsTheRunAndTheFilesStayTheSame) {
  const fs::path work = fs::path(HANNIBAL_TEST_OUT) / ("live_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const std::string scenario = std::string(HANNIBAL_VIEWER_TESTS) + "/short_walk.yaml";
  const std::vector<std::string> common = {"launch", scenario,     "--in-process", "--duration",
                                           "20",     "--no-plots", "--no-progress"};
  std::vector<std::string> plain = common;
  plain.insert(plain.end(), {"--out", (work / "plain").string()});
  std::vector<std::string> viewed = common;
  viewed.insert(viewed.end(), {"--out", (work / "viewed").string(), "--view", "--port", "0"});

  const pid_t with_view = spawn(HANNIBAL_BIN, viewed, to_log(work / "viewed.log"));
  std::smatch m;
  const std::regex url_re(R"(http://127\.0\.0\.1:([0-9]+)/\?token=([0-9a-f]{32}))");
  std::string log;
  for (int i = 0; i < 200 && !std::regex_search(log, m, url_re); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    log = slurp(work / "viewed.log");
  }
  ASSERT_TRUE(std::regex_search(log, m, url_re)) << log;
  // The URL comes first, before the run's own first line.
  EXPECT_EQ(log.find("[hannibal] viewer: http://127.0.0.1:"), 0U) << log;
  httplib::Client client("127.0.0.1", std::stoi(m[1].str()));
  client.set_read_timeout(std::chrono::seconds(30));
  std::string events;
  auto res = client.Get("/api/stream?token=" + m[2].str(), [&](const char* data, std::size_t n) {
    events.append(data, n);
    return true;
  });
  const auto ended = wait_exit_for(with_view, std::chrono::seconds(60));
  ASSERT_TRUE(ended);
  ASSERT_TRUE(res) << "the stream broke off: " << events.substr(0, 500);
  EXPECT_EQ(res->status, 200);
  // Every row of the run came, in order, and then the end.
  std::size_t rows = 0;
  std::size_t pos = 0;
  while ((pos = events.find("event: rows\ndata: ", pos)) != std::string::npos) {
    pos += 18;
    const nlohmann::json e =
        nlohmann::json::parse(events.substr(pos, events.find('\n', pos) - pos));
    EXPECT_EQ(e["from"].get<std::size_t>(), rows);
    rows += e["rows"].size();
  }
  EXPECT_EQ(rows, 2001U);
  EXPECT_NE(events.find("event: end"), std::string::npos);
  EXPECT_NE(events.find("\"finished\":true"), std::string::npos);

  const pid_t without = spawn(HANNIBAL_BIN, plain, to_log(work / "plain.log"));
  ASSERT_TRUE(wait_exit_for(without, std::chrono::seconds(60)));
  for (const char* file : {"telemetry.csv", "bus.csv"}) {
    const std::string a = slurp(work / "plain" / file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_TRUE(a == slurp(work / "viewed" / file)) << file << " differs with --view";
  }
  if (!HasFailure()) fs::remove_all(work);
}

namespace {

// Waits for `hannibal launch --view`'s URL in its log; {port, token}, or empty on time-out.
std::optional<std::pair<int, std::string>> viewer_url(const fs::path& log_file) {
  const std::regex url_re(R"(http://127\.0\.0\.1:([0-9]+)/\?token=([0-9a-f]{32}))");
  for (int i = 0; i < 1000; ++i) {
    const std::string log = slurp(log_file);
    std::smatch m;
    if (std::regex_search(log, m, url_re)) return std::make_pair(std::stoi(m[1].str()), m[2].str());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return std::nullopt;
}

// The column `name` of the telemetry row at or after sim time t.
double telemetry_at(const fs::path& telemetry, const std::string& name, double t) {
  std::istringstream in(slurp(telemetry));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::istringstream h(line); std::getline(h, line, ',');) header.push_back(line);
  const auto col = std::find(header.begin(), header.end(), name) - header.begin();
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::istringstream r(line); std::getline(r, line, ',');) cells.push_back(line);
    if (std::stod(cells[0]) >= t - 1e-9) return std::stod(cells.at(static_cast<std::size_t>(col)));
  }
  return -1.0;
}

}  // namespace

// The live stream of a cluster run in realtime mode (nine processes over DDS): it follows
// the run to its `end`, its rows are telemetry.csv's rows and its frames bus.csv's, and
// the launcher's progress line shows the viewer's URL (the first line too).
TEST(LiveView, ClusterRealtimeStreamIsTheRunsTelemetry) {
  const fs::path work = fs::path(HANNIBAL_TEST_OUT) / ("live_rt_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const hannibal::transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) * 59U);
  const pid_t run =
      spawn(HANNIBAL_BIN,
            {"launch", std::string(HANNIBAL_SCENARIOS) + "/default.yaml", "--view", "--port", "0",
             "--mode", "realtime", "--duration", "3", "--no-plots", "--domain",
             std::to_string(lease.id()), "--out", (work / "run").string()},
            to_log(work / "run.log"));
  const auto url = viewer_url(work / "run.log");
  ASSERT_TRUE(url) << slurp(work / "run.log");
  const std::string page =
      "http://127.0.0.1:" + std::to_string(url->first) + "/?token=" + url->second;
  EXPECT_EQ(slurp(work / "run.log").find("[hannibal] viewer: " + page), 0U)
      << slurp(work / "run.log");
  httplib::Client client("127.0.0.1", url->first);
  client.set_read_timeout(std::chrono::seconds(30));
  std::string events;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  auto res = client.Get("/api/stream?token=" + url->second, [&](const char* data, std::size_t n) {
    events.append(data, n);
    return std::chrono::steady_clock::now() < give_up;  // heartbeats would keep it open
  });
  const auto ended = wait_exit_for(run, std::chrono::seconds(90));
  ASSERT_TRUE(ended) << slurp(work / "run.log");
  ASSERT_TRUE(res) << "the stream broke off: " << events.substr(0, 500);
  EXPECT_EQ(res->status, 200);
  const std::string log = slurp(work / "run.log");
  ASSERT_NE(events.find("event: end"), std::string::npos)
      << events.substr(events.size() > 500 ? events.size() - 500 : 0);
  EXPECT_NE(events.find("\"finished\":true"), std::string::npos);

  // The progress line: its figures, then the URL.
  std::size_t progress_lines = 0;
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("[hannibal] t=", 0) != 0) continue;
    ++progress_lines;
    EXPECT_NE(line.find(" %  view " + page), std::string::npos) << line;
  }
  EXPECT_GE(progress_lines, 1U) << log;

  // Every telemetry row, in order, as the file has it; every bus frame.
  const auto payloads = [&](const std::string& name) {
    std::vector<nlohmann::json> out;
    const std::string head = "event: " + name + "\ndata: ";
    for (std::size_t pos = 0; (pos = events.find(head, pos)) != std::string::npos;) {
      pos += head.size();
      out.push_back(nlohmann::json::parse(events.substr(pos, events.find('\n', pos) - pos)));
    }
    return out;
  };
  std::vector<nlohmann::json> rows;
  for (const nlohmann::json& e : payloads("rows")) {
    EXPECT_EQ(e["from"].get<std::size_t>(), rows.size());
    for (const nlohmann::json& r : e["rows"]) rows.push_back(r);
  }
  std::istringstream telemetry(slurp(work / "run" / "telemetry.csv"));
  std::string line;
  std::getline(telemetry, line);  // the header
  std::size_t n = 0;
  while (std::getline(telemetry, line)) {
    ASSERT_LT(n, rows.size()) << "the stream stopped at row " << n;
    ASSERT_EQ(rows[n], nlohmann::json::parse(hannibal::viewer::csv_line_to_json(line, false)))
        << "row " << n;
    ++n;
  }
  EXPECT_EQ(n, rows.size());
  EXPECT_GE(n, 290U);  // 3 s at 10 ms
  std::size_t frames = 0;
  for (const nlohmann::json& e : payloads("frames")) {
    EXPECT_EQ(e["from"].get<std::size_t>(), frames);
    frames += e["frames"].size();
  }
  const std::string bus = slurp(work / "run" / "bus.csv");
  EXPECT_EQ(frames + 1, static_cast<std::size_t>(std::count(bus.begin(), bus.end(), '\n')));
  EXPECT_GT(frames, 0U);
  if (!HasFailure()) fs::remove_all(work);
}

// The page's controls on a cluster run: POST /api/control reaches the body over DDS, which
// applies it at its next tick and records it (source "viewer"); bad requests and requests
// without the token are refused and never applied.
TEST(LiveDrive, TheViewersControlsDriveAClusterRun) {
  const fs::path work = fs::path(HANNIBAL_TEST_OUT) / ("live_drive_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const pid_t run = spawn(
      HANNIBAL_BIN,
      {"launch", std::string(HANNIBAL_SCENARIOS) + "/drive.yaml", "--duration", "8", "--no-plots",
       "--no-progress", "--out", (work / "run").string(), "--view", "--port", "0"},
      to_log(work / "run.log"));
  const auto url = viewer_url(work / "run.log");
  ASSERT_TRUE(url) << slurp(work / "run.log");
  httplib::Client client("127.0.0.1", url->first);
  client.set_read_timeout(std::chrono::seconds(30));
  // Wait for the run to start walking time (the body must be there to acknowledge).
  for (int i = 0; i < 300 && slurp(work / "run.log").find("starting") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto no_token = client.Post("/api/control", "gait=ripple", "text/plain");
  ASSERT_TRUE(no_token);
  EXPECT_EQ(no_token->status, 401);
  const std::string with_token = "/api/control?token=" + url->second;
  const auto bad = client.Post(with_token, "turn=3", "text/plain");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(bad->body.find("key 'turn'"), std::string::npos) << bad->body;
  const auto good = client.Post(with_token, "gait=ripple", "text/plain");
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, 200) << good->body;
  const auto ended = wait_exit_for(run, std::chrono::seconds(60));
  ASSERT_TRUE(ended) << slurp(work / "run.log");
  // One applied command, the viewer's, and M follows it within a stage (0.6 s).
  const std::string commands = slurp(work / "run" / "commands.csv");
  std::istringstream rows(commands);
  std::string header;
  std::string row;
  std::getline(rows, header);
  ASSERT_TRUE(std::getline(rows, row)) << commands;
  EXPECT_NE(row.find(",ripple,"), std::string::npos) << row;
  EXPECT_NE(row.find(",viewer"), std::string::npos) << row;
  EXPECT_FALSE(std::getline(rows, row)) << "the refused requests were not applied: " << commands;
  const double applied_t = std::stod(commands.substr(header.size() + 1));
  EXPECT_EQ(telemetry_at(work / "run" / "telemetry.csv", "M", applied_t + 0.6), 6.0);
  if (!HasFailure()) fs::remove_all(work);
}

// An in-process run has no body process to drive: the controls answer why.
TEST(LiveDrive, AnInProcessRunRefusesDriving) {
  const fs::path work = fs::path(HANNIBAL_TEST_OUT) / ("live_drive_ip_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const pid_t run = spawn(HANNIBAL_BIN,
                          {"launch", std::string(HANNIBAL_VIEWER_TESTS) + "/short_walk.yaml",
                           "--in-process", "--duration", "60", "--no-plots", "--no-progress",
                           "--out", (work / "run").string(), "--view", "--port", "0"},
                          to_log(work / "run.log"));
  const auto url = viewer_url(work / "run.log");
  ASSERT_TRUE(url) << slurp(work / "run.log");
  httplib::Client client("127.0.0.1", url->first);
  const auto res = client.Post("/api/control?token=" + url->second, "gait=ripple", "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_NE(res->body.find("in-process"), std::string::npos) << res->body;
  ASSERT_TRUE(wait_exit_for(run, std::chrono::seconds(60)));
  if (!HasFailure()) fs::remove_all(work);
}
