// The viewer's data model, endpoints and security, on small run directories written here.
#include <httplib.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/viewer/run_data.hpp"
#include "hannibal/viewer/server.hpp"
#include "hannibal/viewer/static_files.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace hannibal::viewer;

namespace {

void write(const fs::path& p, const std::string& text, bool append = false) {
  std::ofstream(p, append ? std::ios::app : std::ios::trunc) << text;
}

// A run directory of `ticks` telemetry rows (t = 0.01 k, x = k) and four bus frames.
struct RunDir {
  fs::path dir;
  explicit RunDir(const std::string& name, int ticks = 50, bool telemetry = true) {
    dir = fs::temp_directory_path() / ("viewer_test_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    write(dir / "scenario.yaml",
          "name: tiny\nduration_s: 1\nterrain:\n  - {type: box, x: 0.5, y: 0, "
          "length: 0.2, width: 0.3, height: 0.02}\n");
    if (telemetry) {
      std::string t = "t,x,L1_contact\n";
      for (int k = 0; k < ticks; ++k)
        t += std::to_string(k / 100.0) + "," + std::to_string(k) + "," + (k % 2 ? "1" : "0") + "\n";
      write(dir / "telemetry.csv", t);
    }
    write(dir / "bus.csv",
          "t_queued,t_start,t_end,src,dst,wire,value,status\n"
          "0.000000000,0.000000000,0.000470000,body,all,84,1,delivered\n"
          "0.100000000,0.100000000,0.100470000,L1,L2,3,7,nacked\n"
          "0.200000000,,,L2,L3,4,9,dropped_queue\n"
          "0.300000000,0.300000000,0.300470000,R3,body,5,2,lost\n");
  }
  ~RunDir() { fs::remove_all(dir); }
  RunDir(const RunDir&) = delete;
  RunDir& operator=(const RunDir&) = delete;
};

fs::path web_root() {
  return HANNIBAL_VIEWER_WEB_DIR;
}

ViewServerOptions options_for(const RunDir& run) {
  ViewServerOptions o;
  o.run_dir = run.dir;
  o.web_root = web_root();
  return o;
}

httplib::Headers with_token(const ViewServer& s) {
  return {{"X-Hannibal-Token", s.token()}};
}

}  // namespace

TEST(CsvLine, NumbersStayNumbersAndTheRestIsNullOrAName) {
  EXPECT_EQ(csv_line_to_json("0.010,1e-05,-3,nan,", false), "[0.010,1e-05,-3,null,null]");
  EXPECT_EQ(csv_line_to_json("0.1,body,all,x\"y", true), "[0.1,\"body\",\"all\",null]");
  EXPECT_EQ(csv_line_to_json("01,.5,5.,+1", false), "[null,null,null,null]");
}

TEST(RunData, IndexesTelemetryAndServesTickRanges) {
  const RunDir run("ranges");
  const RunData data(run.dir);
  EXPECT_EQ(data.ticks(), 50U);
  const json rows = json::parse(data.telemetry_json(10, 13));
  ASSERT_EQ(rows["rows"].size(), 3U);
  EXPECT_DOUBLE_EQ(rows["rows"][0][1].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(rows["rows"][2][1].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(rows["rows"][2][0].get<double>(), 0.12);
  EXPECT_EQ(json::parse(data.telemetry_json(49, 50))["rows"][0][1], 49);
  EXPECT_TRUE(json::parse(data.telemetry_json(50, 50))["rows"].empty());
  const json meta = json::parse(data.meta_json());
  EXPECT_EQ(meta["ticks"], 50);
  EXPECT_EQ(meta["columns"], json::array({"t", "x", "L1_contact"}));
  EXPECT_DOUBLE_EQ(meta["dt"].get<double>(), 0.01);
  EXPECT_EQ(meta["behaviours"][1], "find_foothold");
  EXPECT_EQ(meta["robot"]["hips"].size(), 6U);
  EXPECT_FALSE(meta["complete"].get<bool>());
}

TEST(RunData, OutOfRangeRequestsNameTheBound) {
  const RunDir run("out_of_range");
  const RunData data(run.dir);
  try {
    (void)data.telemetry_json(0, 51);
    FAIL() << "to past the end was served";
  } catch (const RangeError& e) {
    EXPECT_NE(std::string(e.what()).find("to=51 is past the last row (50 ticks)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW((void)data.telemetry_json(20, 10), RangeError);
  EXPECT_THROW((void)data.bus_json(1.0, 0.5), RangeError);
  EXPECT_THROW((void)data.bus_json(0.0, kMaxBusWindowS + 1), RangeError);
}

TEST(RunData, BusWindowHoldsTheFramesOnTheBusThen) {
  const RunDir run("bus");
  const RunData data(run.dir);
  EXPECT_EQ(data.bus_frames(), 4U);
  const json all = json::parse(data.bus_json(0.0, 1.0))["frames"];
  ASSERT_EQ(all.size(), 4U);
  EXPECT_EQ(all[2][1], nullptr);  // never on the bus: no t_start
  EXPECT_EQ(all[2][7], "dropped_queue");
  // A window inside the second frame's transfer holds it alone.
  const json one = json::parse(data.bus_json(0.1002, 0.1003))["frames"];
  ASSERT_EQ(one.size(), 1U);
  EXPECT_EQ(one[0][3], "L1");
  EXPECT_EQ(one[0][7], "nacked");
  EXPECT_TRUE(json::parse(data.bus_json(0.5, 0.6))["frames"].empty());
  // Without bus_utilization.csv the utilisation is measured from the frames.
  const json u = json::parse(data.utilization_json());
  EXPECT_EQ(u["source"], "bus.csv");
  ASSERT_EQ(u["rows"].size(), 1U);
  EXPECT_NEAR(u["rows"][0][1].get<double>(), 3 * 0.00047, 1e-12);
}

TEST(RunData, BadRunDirectoriesSayWhatIsMissing) {
  try {
    const RunData data("/nonexistent/run");
    FAIL();
  } catch (const RunDirError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run"), std::string::npos) << e.what();
  }
  const RunDir run("no_telemetry", 0, false);
  try {
    const RunData data(run.dir);
    FAIL();
  } catch (const RunDirError& e) {
    EXPECT_NE(std::string(e.what()).find("telemetry.csv is missing"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find(run.dir.string()), std::string::npos);
  }
  EXPECT_NO_THROW(RunData(run.dir, true));  // live: the files come later
}

TEST(RunData, GrowingFilesCountCompleteRowsOnly) {
  const RunDir run("growing", 3);
  RunData data(run.dir, true);
  EXPECT_EQ(data.ticks(), 3U);
  write(run.dir / "telemetry.csv", "0.03,3,1\n0.04,4", true);  // the last row still open
  data.refresh();
  EXPECT_EQ(data.ticks(), 4U);
  write(run.dir / "telemetry.csv", ",0\n", true);
  data.refresh();
  ASSERT_EQ(data.ticks(), 5U);
  EXPECT_EQ(json::parse(data.telemetry_json(4, 5))["rows"][0], json::parse("[0.04,4,0]"));
}

TEST(StaticFiles, StayInsideTheirRoot) {
  const RunDir run("static");
  const fs::path root = run.dir / "web";
  fs::create_directories(root / "sub");
  write(root / "index.html", "<html></html>");
  write(root / "sub" / "a.js", "1");
  write(run.dir / "secret.txt", "secret");
  fs::create_symlink(run.dir / "secret.txt", root / "out.txt");
  fs::create_symlink(run.dir, root / "updir");
  EXPECT_EQ(resolve_static(root, ""), fs::canonical(root / "index.html"));
  EXPECT_EQ(resolve_static(root, "sub/a.js"), fs::canonical(root / "sub" / "a.js"));
  for (const char* bad :
       {"../secret.txt", "sub/../../secret.txt", "./index.html", "/etc/passwd", "sub//a.js",
        "out.txt", "updir/secret.txt", "sub\\a.js", "missing.js", "sub"}) {
    EXPECT_EQ(resolve_static(root, bad), std::nullopt) << bad;
  }
}

TEST(ViewServer, EveryApiRequestNeedsTheToken) {
  const RunDir run("token");
  ViewServer server(options_for(run));
  EXPECT_EQ(server.token().size(), 32U);
  EXPECT_NE(server.token(), random_token());
  EXPECT_NE(server.url().find("http://127.0.0.1:" + std::to_string(server.port()) +
                              "/?token=" + server.token()),
            std::string::npos);
  httplib::Client c("127.0.0.1", server.port());
  auto missing = c.Get("/api/meta");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 401);
  auto wrong = c.Get("/api/meta", {{"X-Hannibal-Token", std::string(32, '0')}});
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  auto ok = c.Get("/api/meta", with_token(server));
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  EXPECT_EQ(json::parse(ok->body)["ticks"], 50);
  auto query = c.Get("/api/meta?token=" + server.token());
  ASSERT_TRUE(query);
  EXPECT_EQ(query->status, 200);
  // Control: no token 401, a wrong one 403, then (a replay) 409.
  auto post_missing = c.Post("/api/control", "gait=ripple\n", "text/plain");
  ASSERT_TRUE(post_missing);
  EXPECT_EQ(post_missing->status, 401);
  auto post_wrong =
      c.Post("/api/control", {{"X-Hannibal-Token", "x"}}, "gait=ripple\n", "text/plain");
  ASSERT_TRUE(post_wrong);
  EXPECT_EQ(post_wrong->status, 403);
  auto replay = c.Post("/api/control", with_token(server), "gait=ripple\n", "text/plain");
  ASSERT_TRUE(replay);
  EXPECT_EQ(replay->status, 409);
  EXPECT_EQ(json::parse(replay->body)["error"], "replay: no live run to drive");
}

TEST(ViewServer, ControlGoesToTheSinkWhichMayRefuse) {
  const RunDir run("control");
  std::vector<std::string> received;
  ViewServerOptions o = options_for(run);
  o.control = [&](std::string_view request) -> std::string {
    received.emplace_back(request);
    return request.find("gait=trot") != std::string_view::npos ? "unknown gait 'trot'" : "";
  };
  ViewServer server(o);
  httplib::Client c("127.0.0.1", server.port());
  auto ok = c.Post("/api/control", with_token(server), "gait=ripple\nturn=0.5\n", "text/plain");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  auto refused = c.Post("/api/control", with_token(server), "gait=trot\n", "text/plain");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 400);
  EXPECT_EQ(json::parse(refused->body)["error"], "unknown gait 'trot'");
  auto unauthorised = c.Post("/api/control", "gait=stand\n", "text/plain");
  ASSERT_TRUE(unauthorised);
  EXPECT_EQ(unauthorised->status, 401);
  EXPECT_EQ(received, (std::vector<std::string>{"gait=ripple\nturn=0.5\n", "gait=trot\n"}));
}

TEST(ViewServer, DataEndpointsAnswerRangesAndRefuseBadOnes) {
  const RunDir run("endpoints");
  ViewServer server(options_for(run));
  httplib::Client c("127.0.0.1", server.port());
  const auto h = with_token(server);
  auto rows = c.Get("/api/telemetry?from=5&to=8", h);
  ASSERT_TRUE(rows);
  ASSERT_EQ(rows->status, 200);
  EXPECT_EQ(json::parse(rows->body)["rows"].size(), 3U);
  for (const char* bad : {"/api/telemetry?from=0&to=51", "/api/telemetry?from=9&to=3",
                          "/api/telemetry?from=-1&to=3", "/api/telemetry?to=3",
                          "/api/bus?t0=1&t1=0", "/api/bus?t0=x&t1=1", "/api/bus?t0=0&t1=1e9"}) {
    auto r = c.Get(bad, h);
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_FALSE(json::parse(r->body)["error"].get<std::string>().empty()) << bad;
  }
  auto bus = c.Get("/api/bus?t0=0&t1=0.15", h);
  ASSERT_TRUE(bus);
  EXPECT_EQ(json::parse(bus->body)["frames"].size(), 2U);
  auto terrain = c.Get("/api/terrain", h);
  ASSERT_TRUE(terrain);
  const json t = json::parse(terrain->body);
  EXPECT_EQ(t["features"][0]["type"], "box");
  // The box of the scenario is among the physics world's boxes, its top 0.02 m up.
  bool found = false;
  for (const json& b : t["boxes"]) {
    found = found || (b["feature"] == 0 && std::abs(b["center"][2].get<double>() +
                                                    b["half"][2].get<double>() - 0.02) < 1e-9);
  }
  EXPECT_TRUE(found) << t.dump();
  auto summary = c.Get("/api/summary", h);
  ASSERT_TRUE(summary);
  EXPECT_EQ(summary->body, "null");
  write(run.dir / "summary.json", R"({"complete": true, "passed": true})");
  EXPECT_EQ(json::parse(c.Get("/api/summary", h)->body)["passed"], true);
  EXPECT_EQ(json::parse(c.Get("/api/meta", h)->body)["complete"], true);
  EXPECT_EQ(c.Get("/api/nothing", h)->status, 404);
}

TEST(ViewServer, StaticFilesCannotBeReachedOutsideTheirRoots) {
  const RunDir run("traversal");
  ViewServer server(options_for(run));
  httplib::Client c("127.0.0.1", server.port());
  auto page = c.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<html"), std::string::npos);
  auto three = c.Get("/three/three.min.js");
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  for (const char* bad :
       {"/..%2f..%2f..%2f..%2fetc%2fpasswd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
        "/three/..%2f..%2f..%2f..%2fetc/passwd", "/three/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
        "//etc/passwd", "/%2fetc%2fpasswd", "/three//etc/passwd", "/../../../../etc/passwd",
        "/three/../../../../../etc/passwd", "/index.html%00.js", "/..%5c..%5cetc%5cpasswd"}) {
    auto r = c.Get(bad);
    ASSERT_TRUE(r) << bad;
    EXPECT_NE(r->status, 200) << bad;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << bad;
  }
}

TEST(ViewServer, LiveStreamSendsNewRowsAndEndsWithTheRun) {
  const RunDir run("live", 0, false);
  write(run.dir / "telemetry.csv", "t,x,L1_contact\n");
  ViewServerOptions o = options_for(run);
  o.live = true;
  ViewServer server(o);
  std::thread writer([&] {
    for (int k = 0; k < 30; ++k) {
      write(run.dir / "telemetry.csv", std::to_string(k / 100.0) + "," + std::to_string(k) + ",1\n",
            true);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    write(run.dir / "summary.json", R"({"complete": true})");
  });
  httplib::Client c("127.0.0.1", server.port());
  c.set_read_timeout(std::chrono::seconds(10));
  std::string events;
  const auto start = std::chrono::steady_clock::now();
  auto r = c.Get("/api/stream?token=" + server.token(), [&](const char* data, std::size_t n) {
    events.append(data, n);
    return std::chrono::steady_clock::now() - start < std::chrono::seconds(10);
  });
  writer.join();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(events.find("event: rows"), std::string::npos) << events;
  EXPECT_NE(events.find("event: end"), std::string::npos) << events;
  EXPECT_NE(events.find("\"ticks\":30"), std::string::npos) << events;
  // Every row arrived once, in order: x = 0..29 across the rows events.
  int expected = 0;
  std::size_t pos = 0;
  while ((pos = events.find("event: rows\ndata: ", pos)) != std::string::npos) {
    pos += 18;
    const json e = json::parse(events.substr(pos, events.find('\n', pos) - pos));
    for (const json& row : e["rows"]) EXPECT_EQ(row[1].get<int>(), expected++);
  }
  EXPECT_EQ(expected, 30);
}

TEST(ViewServer, BindFailureNamesTheAddress) {
  const RunDir run("bind");
  ViewServer first(options_for(run));
  ViewServerOptions o = options_for(run);
  o.port = first.port();
  try {
    const ViewServer second(o);
    FAIL() << "two servers on one port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(first.port())),
              std::string::npos)
        << e.what();
  }
}
