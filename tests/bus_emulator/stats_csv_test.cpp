// Statistics, JSON and bus.csv.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"
#include "hannibal/bus_emulator/stats_json.hpp"
#include "hannibal/bus_emulator/trace_csv.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

TEST(BusStats, UtilisationBitsAndLatency) {
  BusModel bus;
  // 10 frames per second from L1 and 20 from R2 for 3 s, one at a time (no queueing).
  for (int i = 0; i < 60; ++i) {
    const Nanos t = static_cast<Nanos>(i) * 50 * kMs;
    bus.submit_ns(i % 3 == 0 ? kL1 : kR2, t, std::array{Message{kBody, 1, 1}});
    bus.advance_to_ns(t + 50 * kMs);
  }
  const auto& st = bus.stats();
  EXPECT_DOUBLE_EQ(st.sim_time_s, 3.0);
  EXPECT_EQ(st.frames, 60u);
  EXPECT_EQ(st.bits, 60u * 47);
  EXPECT_EQ(st.nodes[kL1].frames, 20u);
  EXPECT_EQ(st.nodes[kR2].bits, 40u * 47);
  EXPECT_NEAR(st.utilization, 60 * 470e-6 / 3.0, 1e-12);
  EXPECT_NEAR(st.nodes[kL1].utilization + st.nodes[kR2].utilization, st.utilization, 1e-12);
  EXPECT_EQ(st.nodes[kBody].received, 60u);
  EXPECT_EQ(st.latency.count, 60u);
  EXPECT_NEAR(st.latency.p50_us, 470.0, 470.0 / 256);
  EXPECT_NEAR(st.latency.p99_us, 470.0, 470.0 / 256);
  EXPECT_DOUBLE_EQ(st.latency.max_us, 470.0);
  ASSERT_EQ(st.per_second.size(), 3u);
  for (const auto& s : st.per_second) {
    EXPECT_NEAR(s.total, 20 * 470e-6, 1e-12);
    EXPECT_NEAR(s.per_node[kL1] + s.per_node[kR2], s.total, 1e-12);
  }
}

TEST(BusStats, QueueingShowsInLatencyPercentiles) {
  BusModel bus(open_bus());
  send_and_drain(bus, kL1, kL2, 100);  // all queued at 0: latencies 470 us .. 47 ms
  const auto& st = bus.stats();
  EXPECT_NEAR(st.latency.p50_us, 50 * 470.0, 50 * 470.0 / 200);
  EXPECT_NEAR(st.latency.p99_us, 99 * 470.0, 99 * 470.0 / 200);
  EXPECT_DOUBLE_EQ(st.latency.max_us, 100 * 470.0);
  EXPECT_EQ(st.max_queue_depth, 100u);
}

TEST(BusStats, InFlightFrameCountsOnlyUpToNow) {
  BusModel bus;
  bus.submit(kL1, 0.0, Message{kL2, 1, 1});
  bus.advance_to(0.0002);  // 200 us of a 470 us frame
  EXPECT_NEAR(bus.stats().busy_s, 200e-6, 1e-12);
  EXPECT_NEAR(bus.stats().utilization, 1.0, 1e-12);
  ASSERT_EQ(bus.stats().per_second.size(), 1u);
  EXPECT_NEAR(bus.stats().per_second[0].total, 1.0, 1e-12);
}

TEST(BusStats, JsonHasTheSummaryKeys) {
  BusModel bus;
  bus.set_present(kR1, false);
  bus.submit(kL1, 0.0, Message{kR1, 1, 1});
  bus.submit(kL1, 0.0, Message{kR2, 1, 1});
  bus.advance_to(1.5);
  const nlohmann::json j = bus.stats();
  for (const char* k :
       {"utilization", "frames", "dropped", "nacked", "latency_us", "nodes", "per_second"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  for (const char* k : {"p50", "p99", "max"}) EXPECT_TRUE(j["latency_us"].contains(k)) << k;
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["nacked"], 1);
  EXPECT_EQ(j["nodes"]["L1"]["frames"], 2);
  EXPECT_EQ(j["per_second"].size(), 2u);
}

TEST(BusTraceCsv, RowsAndExactTimes) {
  EXPECT_EQ(format_time(0), "0.000000000");
  EXPECT_EQ(format_time(12'345'678'901), "12.345678901");
  EXPECT_EQ(format_time(kNoTime), "");
  scenario::BusConfig cfg;
  cfg.queue_limit = 1;
  BusModel bus(cfg);
  bus.submit(kBody, 0.25, std::array{Message{kBroadcast, 12, 65535}, Message{kL1, 3, 4}});
  bus.advance_to(1.0);
  std::ostringstream os;
  write_trace_csv(os, bus.trace());
  EXPECT_EQ(os.str(),
            "t_queued,t_start,t_end,src,dst,wire,value,status\n"
            "0.250000000,,,body,L1,3,4,dropped_queue\n"
            "0.250000000,0.250000000,0.250470000,body,all,12,65535,delivered\n");
  const std::string path = ::testing::TempDir() + "bus_trace_test.csv";
  ASSERT_TRUE(write_trace_csv_file(path, bus.trace()));
  ASSERT_TRUE(write_trace_csv_file(path, bus.trace(), /*append=*/true));
  std::ifstream f(path);
  int lines = 0;
  for (std::string line; std::getline(f, line);) ++lines;
  EXPECT_EQ(lines, 1 + 2 + 2);
}

TEST(BusTraceCsv, TraceCanBeDisabledOrCapped) {
  BusModel off({}, {.seed = 1, .trace = false});
  off.submit(kL1, 0.0, Message{kL2, 1, 1});
  off.advance_to(0.01);
  EXPECT_TRUE(off.trace().empty());
  BusModel capped(open_bus(),
                  {.seed = 1, .trace = true, .trace_reserve = 0, .max_trace_records = 5});
  send_and_drain(capped, kL1, kL2, 20);
  EXPECT_EQ(capped.trace().size(), 5u);
  EXPECT_EQ(capped.stats().trace_truncated, 15u);
  capped.clear_trace();
  EXPECT_TRUE(capped.trace().empty());
}

}  // namespace
}  // namespace hannibal::bus
