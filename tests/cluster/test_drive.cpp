// Driving (cluster/control.hpp, cluster/drive.hpp): what `hannibal drive` and the viewer
// accept, the samples they send, what the body accepts of them and how it applies and
// records them.
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/drive.hpp"
#include "hannibal/scenario/commands_csv.hpp"

namespace {

namespace cl = hannibal::cluster;
namespace sc = hannibal::scenario;
namespace fs = std::filesystem;

// The message of a refused request ("" if accepted).
std::string refusal(std::string_view request) {
  try {
    cl::parse_drive_request(request);
    return "";
  } catch (const cl::DriveRequestError& e) {
    return e.what();
  }
}

TEST(DriveRequest, KeysOneALineOrSpaceSeparated) {
  const sc::Command c = cl::parse_drive_request("gait=ripple\nturn=0.5\r\ndirection=backward\n");
  EXPECT_EQ(c.gait, sc::Gait::ripple);
  EXPECT_EQ(c.turn, 0.5);
  EXPECT_EQ(c.direction, sc::Direction::backward);
  const sc::Command d = cl::parse_drive_request("  gait=stand turn=-1 ");
  EXPECT_EQ(d.gait, sc::Gait::stand);
  EXPECT_EQ(d.turn, -1.0);
  EXPECT_FALSE(d.direction);
  // the viewer's slider may send binary noise; it is kept to scenario.yaml's digits
  EXPECT_EQ(cl::parse_drive_request("turn=0.30000000000000004").turn, 0.3);
}

TEST(DriveRequest, BadRequestsNameKeyValueAndWhatWasExpected) {
  EXPECT_NE(refusal("").find("empty request"), std::string::npos);
  EXPECT_NE(refusal(" \n ").find("empty request"), std::string::npos);
  EXPECT_EQ(refusal("speed=3"), "unknown key 'speed': expected gait, turn or direction");
  EXPECT_EQ(refusal("gait=gallop"),
            "key 'gait': expected stand, slow_wave, ripple or tripod, got 'gallop'");
  EXPECT_EQ(refusal("turn=1.5"),
            "key 'turn': expected a number in [-1, 1] (positive turns left), "
            "got '1.5'");
  EXPECT_NE(refusal("turn=nan").find("got 'nan'"), std::string::npos);
  EXPECT_NE(refusal("turn=1e999").find("got '1e999'"), std::string::npos);
  EXPECT_NE(refusal("turn=").find("key 'turn'"), std::string::npos);
  EXPECT_NE(refusal("turn=0.5x").find("got '0.5x'"), std::string::npos);
  EXPECT_EQ(refusal("direction=sideways"),
            "key 'direction': expected forward or backward, got 'sideways'");
  EXPECT_NE(refusal("gait=tripod gait=ripple").find("given twice"), std::string::npos);
  EXPECT_NE(refusal("ripple").find("is not key=value"), std::string::npos);
  EXPECT_NE(refusal(std::string(5000, 'a')).find("at most 4096"), std::string::npos);
  try {
    cl::parse_drive_request("gait=tripod\nturn=2");
    FAIL();
  } catch (const cl::DriveRequestError& e) {
    EXPECT_EQ(e.key(), "turn");
    EXPECT_EQ(e.value(), "2");
  }
}

TEST(DriveSamples, RoundTripToWhatTheBodyApplies) {
  const sc::Command c = cl::parse_drive_request("gait=slow_wave turn=-0.25 direction=backward");
  const auto samples = cl::to_control(c, "viewer");
  ASSERT_EQ(samples.size(), 3u);
  sc::Command back;
  for (const auto& s : samples) {
    cl::SampleFault why = cl::SampleFault::bad_kind;
    const auto d = cl::drive_setting(s, why);
    ASSERT_TRUE(d) << cl::to_string(why);
    EXPECT_EQ(why, cl::SampleFault::none);
    EXPECT_EQ(d->source_name(), "viewer");
    if (d->change.gait) back.gait = d->change.gait;
    if (d->change.turn) back.turn = d->change.turn;
    if (d->change.direction) back.direction = d->change.direction;
  }
  EXPECT_EQ(back.gait, sc::Gait::slow_wave);
  EXPECT_EQ(back.turn, -0.25);
  EXPECT_EQ(back.direction, sc::Direction::backward);
  EXPECT_THROW(cl::to_control(c, "Not A Name"), std::invalid_argument);
  EXPECT_THROW(cl::to_control(c, ""), std::invalid_argument);
}

hannibal_msg_RunControl good_gait() {
  return cl::to_control(cl::parse_drive_request("gait=ripple"), "drive").at(0);
}

cl::SampleFault refused_for(const hannibal_msg_RunControl& c) {
  cl::SampleFault why = cl::SampleFault::none;
  EXPECT_FALSE(cl::drive_setting(c, why));
  return why;
}

TEST(DriveSamples, TheBodyRefusesWhatNoSenderOfOursWrites) {
  auto c = good_gait();
  c.ivalue = 4;  // no gait
  EXPECT_EQ(refused_for(c), cl::SampleFault::out_of_range);
  c = good_gait();
  c.ivalue = -1;
  EXPECT_EQ(refused_for(c), cl::SampleFault::out_of_range);
  c = good_gait();
  c.kind = hannibal_msg_CONTROL_DIRECTION;
  c.ivalue = 2;  // no direction
  EXPECT_EQ(refused_for(c), cl::SampleFault::out_of_range);
  c = good_gait();
  c.kind = hannibal_msg_CONTROL_TURN;
  c.fvalue = 1.5;
  EXPECT_EQ(refused_for(c), cl::SampleFault::out_of_range);
  c.fvalue = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refused_for(c), cl::SampleFault::not_finite);
  c = good_gait();
  c.kind = hannibal_msg_CONTROL_WIRE_FAULT;
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_kind);
  c = good_gait();
  const std::int32_t no_kind = 1000;
  std::memcpy(&c.kind, &no_kind, sizeof no_kind);
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_kind);
  c = good_gait();
  c.target = 2;  // L2
  EXPECT_EQ(refused_for(c), cl::SampleFault::wrong_node);
  c = good_gait();
  c.t = 3.0;
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_time);
  c = good_gait();
  std::memset(c.text, 'a', sizeof c.text);  // unterminated
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_source);
  c = good_gait();
  std::strcpy(c.text, "Bad Name");
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_source);
  c = good_gait();
  c.text[0] = '\0';
  EXPECT_EQ(refused_for(c), cl::SampleFault::bad_source);
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path fresh_record(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("hannibal_drive_" + std::to_string(getpid()));
  fs::create_directories(dir);
  fs::remove(dir / name);
  return dir / name;
}

TEST(DriveInbox, AppliesAtTheNextTickOverTheTimelineAndRecordsIt) {
  const fs::path record = fresh_record("commands.csv");
  {
    cl::DriveInbox inbox(record);
    // nothing received: the timeline's step as it was, nothing recorded
    sc::TimelineStep due;
    due.stages = 4;
    EXPECT_FALSE(inbox.apply(7, 0.07, due));
    EXPECT_EQ(due.stages, 4);
    for (const auto& c : cl::to_control(cl::parse_drive_request("gait=ripple turn=0.5"), "drive"))
      EXPECT_TRUE(inbox.receive(c));
    for (const auto& c : cl::to_control(cl::parse_drive_request("gait=stand"), "viewer"))
      EXPECT_TRUE(inbox.receive(c));
    auto bad = good_gait();
    bad.ivalue = 9;
    EXPECT_FALSE(inbox.receive(bad));
    EXPECT_TRUE(inbox.apply(8, 0.08, due));
    EXPECT_EQ(due.stages, 0);  // the later gait wins, over the timeline's
    EXPECT_EQ(due.turn, 0.5);
    EXPECT_FALSE(due.direction);
    EXPECT_EQ(inbox.applied(), 3u);
    EXPECT_EQ(inbox.refused(), 1u);
    // applied once only
    sc::TimelineStep next;
    EXPECT_FALSE(inbox.apply(9, 0.09, next));
    EXPECT_FALSE(next.stages);
  }
  EXPECT_EQ(read_file(record),
            std::string(sc::kCommandsCsvHeader) + "0.08,8,stand,0.5,,drive+viewer\n");
  {
    // a restarted body appends, under the one header
    cl::DriveInbox inbox(record);
    for (const auto& c : cl::to_control(cl::parse_drive_request("direction=backward"), "drive"))
      inbox.receive(c);
    sc::TimelineStep due;
    EXPECT_TRUE(inbox.apply(120, 1.2, due));
    EXPECT_EQ(due.direction, -1);
  }
  const auto rows = sc::read_commands_csv(record);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].tick, 8u);
  EXPECT_EQ(rows[0].change.gait, sc::Gait::stand);
  EXPECT_EQ(rows[1].tick, 120u);
  EXPECT_EQ(rows[1].change.direction, sc::Direction::backward);
}

TEST(DriveInbox, MoreThanItHoldsInOneTickIsRefused) {
  cl::DriveInbox inbox(fresh_record("full.csv"));
  const auto c = good_gait();
  for (std::size_t i = 0; i < cl::DriveInbox::kCapacity; ++i) EXPECT_TRUE(inbox.receive(c));
  EXPECT_FALSE(inbox.receive(c));
  EXPECT_EQ(inbox.refused(), 1u);
  sc::TimelineStep due;
  EXPECT_TRUE(inbox.apply(1, 0.01, due));
  EXPECT_TRUE(inbox.receive(c));
}

TEST(DriveInbox, AnUnwritableRecordIsAnError) {
  EXPECT_THROW(cl::DriveInbox("/nonexistent/dir/commands.csv"), std::system_error);
}

}  // namespace
