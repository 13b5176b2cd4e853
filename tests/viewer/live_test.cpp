// `hannibal launch --view`: the page's stream follows a running (in-process) run to its end,
// and the run's files are the bytes of the same run without the viewer.
#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/cluster/spawn.hpp"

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
