// The viewer's data model, endpoints and security, on small run directories written here.
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/parse.hpp"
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
}

// The utilisation bar: per bus duty window (bus.duty_window_ms, aligned to t = 0), from
// bus.csv's frames; a frame across a boundary counts in both windows by its part in each.
TEST(RunData, UtilisationIsPerDutyWindow) {
  const RunDir run("utilisation");
  write(run.dir / "bus.csv",
        "t_queued,t_start,t_end,src,dst,wire,value,status\n"
        "0.000000000,0.000000000,0.000470000,body,all,84,1,delivered\n"
        "0.010000000,0.010000000,0.010470000,L1,body,3,7,delivered\n"
        "0.100000000,0.100000000,0.100470000,L1,L2,3,7,nacked\n"
        "0.199000000,0.199900000,0.200100000,L2,L3,4,9,delivered\n"
        "0.250000000,,,L2,L3,4,9,dropped_queue\n"
        "0.300000000,0.300000000,0.300470000,R3,body,5,2,lost\n");
  {
    const RunData data(run.dir);
    const json u = json::parse(data.utilization_json());
    EXPECT_EQ(u["source"], "bus.csv");
    EXPECT_DOUBLE_EQ(u["window_s"].get<double>(), 0.1);  // the default duty window, 100 ms
    EXPECT_DOUBLE_EQ(u["duty_window_s"].get<double>(), 0.1);
    EXPECT_DOUBLE_EQ(u["duty_cap"].get<double>(), 0.3);
    EXPECT_EQ(u["max_window_duty"], nullptr);  // no summary.json yet
    EXPECT_EQ(u["columns"][0], "t");
    EXPECT_EQ(u["columns"][2], "body");
    EXPECT_EQ(u["columns"][3], "L1");
    const json& rows = u["rows"];
    ASSERT_EQ(rows.size(), 4U) << rows;
    const std::size_t body = 2, l1 = 3, l2 = 4, r3 = 8;
    EXPECT_EQ(u["columns"][r3], "R3");
    // [0, 0.1): the body's frame and L1's, 0.47 ms each
    EXPECT_DOUBLE_EQ(rows[0][0].get<double>(), 0.0);
    EXPECT_NEAR(rows[0][1].get<double>(), 2 * 0.00047 / 0.1, 1e-9);
    EXPECT_NEAR(rows[0][body].get<double>(), 0.00047 / 0.1, 1e-9);
    EXPECT_NEAR(rows[0][l1].get<double>(), 0.00047 / 0.1, 1e-9);
    // [0.1, 0.2): L1's NACKed frame and the first 0.1 ms of L2's
    EXPECT_DOUBLE_EQ(rows[1][0].get<double>(), 0.1);
    EXPECT_NEAR(rows[1][1].get<double>(), (0.00047 + 0.0001) / 0.1, 1e-9);
    EXPECT_NEAR(rows[1][l2].get<double>(), 0.0001 / 0.1, 1e-9);
    // [0.2, 0.3): the rest of L2's frame; the dropped one never was on the bus
    EXPECT_NEAR(rows[2][1].get<double>(), 0.0001 / 0.1, 1e-9);
    EXPECT_NEAR(rows[2][l2].get<double>(), 0.0001 / 0.1, 1e-9);
    EXPECT_NEAR(rows[3][1].get<double>(), 0.00047 / 0.1, 1e-9);
    EXPECT_NEAR(rows[3][r3].get<double>(), 0.00047 / 0.1, 1e-9);
    EXPECT_NEAR(rows[3][body].get<double>(), 0.0, 1e-12);
  }
  // The scenario's window decides, and the bus's own peak comes from summary.json.
  write(run.dir / "scenario.yaml", "name: tiny\nduration_s: 1\nbus: {duty_window_ms: 50}\n");
  write(run.dir / "summary.json", R"({"complete": true, "bus": {"max_window_duty": 0.125}})");
  const RunData data(run.dir);
  const json u = json::parse(data.utilization_json());
  EXPECT_DOUBLE_EQ(u["window_s"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(u["max_window_duty"].get<double>(), 0.125);
  const json& rows = u["rows"];
  ASSERT_EQ(rows.size(), 7U) << rows;  // [0.3, 0.35) is the last window with bus time
  EXPECT_NEAR(rows[0][1].get<double>(), 2 * 0.00047 / 0.05, 1e-9);
  EXPECT_NEAR(rows[1][1].get<double>(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(rows[2][0].get<double>(), 0.1);
  EXPECT_NEAR(rows[3][1].get<double>(), 0.0001 / 0.05, 1e-9);
  EXPECT_NEAR(rows[4][1].get<double>(), 0.0001 / 0.05, 1e-9);
  EXPECT_NEAR(rows[6][1].get<double>(), 0.00047 / 0.05, 1e-9);
}

// A live run's utilisation counts each frame once as bus.csv grows: after every refresh it
// equals a fresh reading of the file so far.
TEST(RunData, LiveUtilisationFollowsTheGrowingBusFile) {
  const RunDir run("utilisation_live");
  write(run.dir / "bus.csv", "t_queued,t_start,t_end,src,dst,wire,value,status\n");
  RunData live(run.dir, true);
  const char* lines[] = {"0.000000000,0.000000000,0.000470000,body,all,84,1,delivered\n",
                         "0.099800000,0.099800000,0.100270000,L1,body,3,7,delivered\n",
                         "0.150000000,0.150000000,0.150470000,L2,L3,4,9,delivered\n",
                         "0.420000000,0.420000000,0.420470000,R3,body,5,2,delivered\n"};
  for (const char* line : lines) {
    write(run.dir / "bus.csv", line, true);
    live.refresh();
    const json now = json::parse(live.utilization_json());
    const json fresh = json::parse(RunData(run.dir).utilization_json());
    EXPECT_EQ(now["rows"], fresh["rows"]) << line;
  }
  // The frame across 0.1 s counts in both windows, once.
  const json u = json::parse(live.utilization_json());
  const json& rows = u["rows"];
  ASSERT_EQ(rows.size(), 5U) << rows;
  EXPECT_NEAR(rows[0][1].get<double>(), (0.00047 + 0.0002) / 0.1, 1e-9);
  EXPECT_NEAR(rows[1][1].get<double>(), (0.00027 + 0.00047) / 0.1, 1e-9);
}

// The timeline's markers: commands (the scenario's, and the drive commands of commands.csv,
// once each whether or not the launcher has folded them into scenario.yaml yet), faults,
// and the behaviour bits the page finds its events in.
TEST(RunData, MetaCarriesTheCommandFaultAndBehaviourMarkers) {
  namespace sc = hannibal::scenario;
  const RunDir run("markers", 80);
  const sc::Scenario original = sc::parse_scenario(
      "name: tiny\nduration_s: 1\ncommands:\n  - {t: 0.2, gait: ripple}\n"
      "faults:\n  - {t: 0.3, sensor: {leg: L1, kind: dead, channel: ankle}}\n",
      "tiny.yaml");
  // The body's record of two drive commands: a turn from `hannibal drive` at tick 50 and a
  // gait from the viewer at tick 70.
  sc::RecordedCommand turn;
  turn.tick = 50;
  turn.t = 0.5;
  turn.change.turn = 0.5;
  turn.source = "drive";
  sc::RecordedCommand gait;
  gait.tick = 70;
  gait.t = 0.7;
  gait.change.gait = sc::Gait::tripod;
  gait.source = "viewer";
  std::string csv(sc::kCommandsCsvHeader);
  for (const sc::RecordedCommand& r : {turn, gait}) {
    std::array<char, 128> row{};
    const std::size_t n =
        sc::format_commands_row(row.data(), row.size(), r.tick, r.t, r.change, r.source);
    ASSERT_GT(n, 0U);
    csv.append(row.data(), n);
  }
  write(run.dir / "commands.csv", csv);
  std::string telemetry = "t,x,L1_contact,L1_behaviours,body_behaviours\n";
  for (int k = 0; k < 80; ++k)
    telemetry += std::to_string(k / 100.0) + "," + std::to_string(k) + ",1," +
                 (k >= 40 ? "2" : "0") + "," + (k >= 60 ? "1" : "0") + "\n";
  write(run.dir / "telemetry.csv", telemetry);

  const auto check = [&](const char* when) {
    SCOPED_TRACE(when);
    const RunData data(run.dir, true);
    const json meta = json::parse(data.meta_json());
    const json& commands = meta["commands"];
    ASSERT_EQ(commands.size(), 3U) << commands;
    EXPECT_DOUBLE_EQ(commands[0]["t"].get<double>(), 0.2);
    EXPECT_EQ(commands[0]["gait"], "ripple");
    EXPECT_EQ(commands[0]["source"], "scenario");
    EXPECT_FALSE(commands[0].contains("tick"));
    EXPECT_DOUBLE_EQ(commands[1]["t"].get<double>(), 0.5);
    EXPECT_DOUBLE_EQ(commands[1]["turn"].get<double>(), 0.5);
    EXPECT_FALSE(commands[1].contains("gait"));
    EXPECT_EQ(commands[1]["source"], "drive");
    EXPECT_EQ(commands[1]["tick"], 50);
    EXPECT_DOUBLE_EQ(commands[2]["t"].get<double>(), 0.7);
    EXPECT_EQ(commands[2]["gait"], "tripod");
    EXPECT_EQ(commands[2]["source"], "viewer");
    EXPECT_EQ(commands[2]["tick"], 70);
    const json& faults = meta["faults"];
    ASSERT_EQ(faults.size(), 1U) << faults;
    EXPECT_DOUBLE_EQ(faults[0]["t"].get<double>(), 0.3);
    EXPECT_EQ(faults[0]["action"], "sensor");
    EXPECT_NE(faults[0]["target"].get<std::string>().find("L1"), std::string::npos) << faults[0];
    EXPECT_NE(faults[0]["text"].get<std::string>().find("ankle dead"), std::string::npos)
        << faults[0];
    // Behaviour events are the rising edges of the *_behaviours bits (bit i is
    // meta.behaviours[i]): find_foothold on L1 at tick 40, bit 0 on the body at tick 60.
    EXPECT_EQ(meta["behaviours"][1], "find_foothold");
    const auto col = [&](const std::string& name) {
      const auto& c = meta["columns"];
      return static_cast<std::size_t>(std::find(c.begin(), c.end(), name) - c.begin());
    };
    const json rows = json::parse(data.telemetry_json(39, 61))["rows"];
    EXPECT_EQ(rows[0][col("L1_behaviours")], 0);
    EXPECT_EQ(rows[1][col("L1_behaviours")], 2);
    EXPECT_EQ(rows[20][col("body_behaviours")], 0);
    EXPECT_EQ(rows[21][col("body_behaviours")], 1);
  };
  // A live run: scenario.yaml as launched, the drive commands in commands.csv only.
  write(run.dir / "scenario.yaml", sc::to_yaml(original));
  check("live: scenario.yaml as launched");
  // The run is over: the launcher folded them into scenario.yaml (run_dir.cpp).
  write(run.dir / "scenario.yaml", sc::to_yaml(sc::with_recorded_commands(original, {turn, gait})));
  check("over: scenario.yaml replays the drive commands");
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
