// The telemetry rows wait for the controllers' reports their commands name, and show each
// node's report as of its last counted command, whatever the order reports arrive in: the
// property that keeps a cluster run's telemetry byte-identical to the in-process run.
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/model/node.hpp"
#include "hannibal/physics_server/telemetry_rows.hpp"

namespace hm = hannibal::model;
namespace hp = hannibal::physics;

namespace {

struct Written {
  double t;
  hp::ControllerState c;
};

class Recorder final : public hp::RowSink {
 public:
  void write(double t, const hp::Telemetry& /*tel*/,
             const hp::ControllerState& c) noexcept override {
    rows.push_back({t, c});
  }
  std::vector<Written> rows;
};

constexpr hm::NodeId kL1 = hm::leg_node(0);
constexpr hm::NodeId kR3 = hm::leg_node(5);

hp::ControllerReport leg_report(std::uint32_t tick, int clock, unsigned behaviours = 0) {
  return {.tick = tick, .clock = clock, .recovery = clock == 1, .behaviours = behaviours};
}

// One tick: the nodes' commands (each naming a report tick), then the physics row.
void tick(hp::TelemetryRows& rows, std::uint32_t k,
          std::initializer_list<std::pair<hm::NodeId, std::uint32_t>> commands) {
  for (const auto& [node, report_tick] : commands) rows.command(node, report_tick);
  rows.row(k * 0.01, hp::Telemetry{}, 0x7F);
}

}  // namespace

TEST(TelemetryRows, ARowWaitsForTheReportItsCommandNamed) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  tick(rows, 0, {{kL1, 0}});
  EXPECT_EQ(out.rows.size(), 0u);
  EXPECT_EQ(rows.waiting(), 1u);
  tick(rows, 1, {{kL1, 0}});
  EXPECT_EQ(out.rows.size(), 0u);  // still the report of tick 0
  rows.report(kL1, leg_report(0, 2, 0b101));
  ASSERT_EQ(out.rows.size(), 2u);
  for (const Written& w : out.rows) {
    EXPECT_EQ(w.c.clock[0], 2);
    EXPECT_EQ(w.c.behaviours[0], 0b101u);
    EXPECT_EQ(w.c.present_mask, 0x7Fu);
  }
  EXPECT_DOUBLE_EQ(out.rows[1].t, 0.01);
  EXPECT_EQ(rows.waiting(), 0u);
  EXPECT_EQ(rows.incomplete_rows(), 0u);
}

TEST(TelemetryRows, AReportAheadOfItsRowDoesNotShowEarly) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  rows.report(kL1, leg_report(0, 1));
  rows.report(kL1, leg_report(1, 2));  // tick 1's report, before row 0 is recorded
  tick(rows, 0, {{kL1, 0}});
  tick(rows, 1, {{kL1, 1}});
  tick(rows, 2, {{kL1, 1}});  // no change at tick 2: the command still names tick 1
  ASSERT_EQ(out.rows.size(), 3u);
  EXPECT_EQ(out.rows[0].c.clock[0], 1);
  EXPECT_TRUE(out.rows[0].c.recovery[0]);
  EXPECT_EQ(out.rows[1].c.clock[0], 2);
  EXPECT_FALSE(out.rows[1].c.recovery[0]);
  EXPECT_EQ(out.rows[2].c.clock[0], 2);
}

TEST(TelemetryRows, EachNodeHoldsOnlyItsOwnRows) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  // The body has not commanded yet: nothing of it is awaited, its columns are zero.
  tick(rows, 0, {{kL1, 0}, {kR3, 0}});
  rows.report(kR3, leg_report(0, 3));
  EXPECT_EQ(out.rows.size(), 0u);  // L1's report is missing
  rows.report(kL1, leg_report(0, 4));
  ASSERT_EQ(out.rows.size(), 1u);
  EXPECT_EQ(out.rows[0].c.clock[0], 4);
  EXPECT_EQ(out.rows[0].c.clock[5], 3);
  EXPECT_EQ(out.rows[0].c.stages, 0);
  tick(rows, 1, {{hm::kBodyNode, 1}});
  rows.report(hm::kBodyNode, {.tick = 1, .stages = 6, .behaviours = 0b10});
  ASSERT_EQ(out.rows.size(), 2u);
  EXPECT_EQ(out.rows[1].c.stages, 6);
  EXPECT_EQ(out.rows[1].c.body_behaviours, 0b10u);
  EXPECT_EQ(out.rows[1].c.clock[0], 4);  // L1 absent at tick 1: its last report stays
}

TEST(TelemetryRows, AReportAfterTheNodesLastCountedCommandNeverShows) {
  // A node killed at tick 2 may still get its report of tick 2 out; its command of tick 2 is
  // not counted, so the rows keep the report its tick-1 command named (as in-process).
  Recorder out;
  hp::TelemetryRows rows(&out);
  rows.report(kL1, leg_report(1, 1));
  tick(rows, 1, {{kL1, 1}});
  rows.report(kL1, leg_report(2, 2));
  tick(rows, 2, {});
  tick(rows, 3, {});
  ASSERT_EQ(out.rows.size(), 3u);
  for (const Written& w : out.rows) EXPECT_EQ(w.c.clock[0], 1);
}

TEST(TelemetryRows, ARestartedNodeRejoinsWithItsNewReports) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  rows.report(kL1, leg_report(0, 2));
  tick(rows, 0, {{kL1, 0}});
  tick(rows, 1, {});          // killed
  tick(rows, 2, {{kL1, 2}});  // the restarted process's first report is of tick 2
  EXPECT_EQ(out.rows.size(), 2u);
  rows.report(kL1, leg_report(2, 1));
  ASSERT_EQ(out.rows.size(), 3u);
  EXPECT_EQ(out.rows[1].c.clock[0], 2);
  EXPECT_EQ(out.rows[2].c.clock[0], 1);
}

TEST(TelemetryRows, AMissingReportNeitherBlocksForeverNorLosesRows) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  const auto n = static_cast<std::uint32_t>(hp::TelemetryRows::kMaxWaitingRows);
  for (std::uint32_t k = 0; k < n + 10; ++k) tick(rows, k, {{kL1, 0}});  // report 0 never comes
  EXPECT_EQ(out.rows.size(), 10u);  // the oldest rows, written with what was at hand
  EXPECT_EQ(rows.incomplete_rows(), 10u);
  EXPECT_EQ(rows.flush_all(), n);
  EXPECT_EQ(out.rows.size(), n + 10);
  EXPECT_EQ(rows.incomplete_rows(), n + 10);
  for (std::size_t i = 1; i < out.rows.size(); ++i) EXPECT_GT(out.rows[i].t, out.rows[i - 1].t);
}

TEST(TelemetryRows, AReportThatNeverCameIsCountedOnceALaterOneDid) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  rows.report(kL1, leg_report(0, 1));
  tick(rows, 0, {{kL1, 0}});
  tick(rows, 1, {{kL1, 1}});  // its report of tick 1 is lost
  EXPECT_EQ(out.rows.size(), 1u);
  rows.report(kL1, leg_report(2, 3));
  tick(rows, 2, {{kL1, 2}});
  ASSERT_EQ(out.rows.size(), 3u) << "a later report: the lost one will never come";
  EXPECT_EQ(out.rows[1].c.clock[0], 1) << "the last report at or before the one named";
  EXPECT_EQ(out.rows[2].c.clock[0], 3);
  EXPECT_EQ(rows.incomplete_rows(), 1u) << "row 1 went out without its report";
}

TEST(TelemetryRows, AFullReportQueueAppliesTheOldestAndCountsIt) {
  Recorder out;
  hp::TelemetryRows rows(&out);
  const auto n = static_cast<std::uint32_t>(hp::TelemetryRows::kMaxWaitingRows);
  for (std::uint32_t k = 0; k < n + 5; ++k)
    rows.report(kL1, leg_report(k, static_cast<int>(k % 7)));
  EXPECT_EQ(rows.overflowed_reports(), 5u);
  tick(rows, n + 4, {{kL1, n + 4}});
  ASSERT_EQ(out.rows.size(), 1u);
  EXPECT_EQ(out.rows[0].c.clock[0], static_cast<int>((n + 4) % 7));
  EXPECT_EQ(rows.incomplete_rows(), 0u);
}
