// Determinism, malformed input, flooding, runtime reconfiguration.
#include <chrono>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"
#include "hannibal/bus_emulator/stats_json.hpp"
#include "hannibal/bus_emulator/trace_csv.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

scenario::BusConfig all_faults() {
  scenario::BusConfig cfg;
  cfg.latency_ms = 1.5;
  cfg.jitter_ms = 3.0;
  cfg.loss = 0.05;
  cfg.burst = {0.03, 0.3, 0.8};
  cfg.corruption = 0.05;
  cfg.duplication = 0.05;
  cfg.queue_limit = 6;
  return cfg;
}

struct RunOutput {
  std::vector<FrameRecord> trace;
  std::vector<Delivery> deliveries;
  std::string csv;
  std::string json;
};

RunOutput lockstep_run(std::uint64_t seed) {
  BusModel bus(all_faults(), {.seed = seed});
  Xoshiro256 traffic(1234);  // the inputs stay the same whatever the bus seed
  RunOutput r;
  for (int k = 0; k < 500; ++k) {
    const Nanos t = Nanos{k} * 10 * kMs;
    if (k == 100) bus.set_present(kL2, false);
    if (k == 200) bus.set_present(kL2, true);
    if (k == 250) bus.set_partitioned(kR3, true);
    if (k == 300) {
      auto cfg = all_faults();
      cfg.bitrate_bps = 50000;
      EXPECT_TRUE(bus.apply(cfg)) << "k=300";
    }
    for (int n = 0; n < kNodeCount; ++n) {
      std::vector<Message> batch;
      for (std::uint32_t i = traffic.below(3); i > 0; --i) {
        auto dst = static_cast<NodeId>(traffic.below(8));
        if (dst == 7 || dst == n) dst = kBroadcast;
        batch.push_back({dst, static_cast<std::uint16_t>(traffic.below(256)),
                         static_cast<std::uint16_t>(traffic.next())});
      }
      bus.submit_ns(static_cast<NodeId>(n), t, batch);
    }
    for (const auto& d : bus.advance_to_ns(t + 10 * kMs)) r.deliveries.push_back(d);
  }
  r.trace.assign(bus.trace().begin(), bus.trace().end());
  std::ostringstream os;
  write_trace_csv(os, bus.trace());
  r.csv = os.str();
  r.json = nlohmann::json(bus.stats()).dump();
  return r;
}

bool same_deliveries(const std::vector<Delivery>& a, const std::vector<Delivery>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto& x = a[i];
    const auto& y = b[i];
    if (std::tie(x.t_deliver, x.to, x.src, x.dst, x.wire, x.value, x.status, x.corrupted,
                 x.t_queued, x.t_start, x.t_end,
                 x.frame) != std::tie(y.t_deliver, y.to, y.src, y.dst, y.wire, y.value, y.status,
                                      y.corrupted, y.t_queued, y.t_start, y.t_end, y.frame)) {
      return false;
    }
  }
  return true;
}

TEST(BusDeterminism, SameInputsAndSeedGiveABitIdenticalTrace) {
  const RunOutput a = lockstep_run(42);
  const RunOutput b = lockstep_run(42);
  ASSERT_GT(a.trace.size(), 2000u);
  EXPECT_EQ(a.trace, b.trace);
  EXPECT_TRUE(same_deliveries(a.deliveries, b.deliveries));
  EXPECT_EQ(a.csv, b.csv);
  EXPECT_EQ(a.json, b.json);
  const RunOutput c = lockstep_run(43);
  EXPECT_NE(a.csv, c.csv);  // the seed matters
}

TEST(BusRobustness, MalformedMessagesAreRejectedAndCounted) {
  BusModel bus;
  bus.submit(7, 0.0, Message{kBody, 1, 1});           // not a node
  bus.submit(kBroadcast, 0.0, Message{kBody, 1, 1});  // broadcast is not a sender
  bus.submit(kL1, 0.0, Message{7, 1, 1});             // bad destination
  bus.submit(kL1, 0.0, Message{100, 1, 1});
  bus.submit(kL1, 0.0, Message{kL1, 1, 1});           // to itself
  bus.submit(kL1, 0.0, Message{kL2, 256, 1});         // wire id does not fit a byte
  bus.submit(kL1, std::nan(""), Message{kL2, 1, 1});  // bad times
  bus.submit(kL1, std::numeric_limits<double>::infinity(), Message{kL2, 1, 1});
  bus.submit(kL1, 0.0, Message{kL2, 255, 0xFFFF});  // fine
  const auto d = collect(bus.advance_to(0.01));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].wire, 255);
  const auto& st = bus.stats();
  EXPECT_EQ(st.rejected, 8u);
  EXPECT_EQ(st.nodes[kL1].rejected, 6u);
  EXPECT_EQ(st.submitted, 9u);
  EXPECT_EQ(st.frames, 1u);
  std::size_t rows = 0;
  for (const auto& r : bus.trace()) rows += r.status == FrameStatus::rejected;
  EXPECT_EQ(rows, 8u);
  EXPECT_FALSE(bus.set_present(9, false));
  EXPECT_FALSE(bus.set_partitioned(kBroadcast, true));
  EXPECT_TRUE(bus.advance_to(std::nan("")).empty());
  EXPECT_EQ(bus.stats().bad_times, 1u);
}

struct FloodRun {
  std::unique_ptr<BusModel> bus;
  Nanos body_worst = 0;  // body -> L1, higher priority than the flood
  Nanos low_worst = 0;   // L1 -> R3, lower priority than the flood
  std::uint64_t max_frames_per_tick = 0;
};

FloodRun flood_run(bool flood) {
  // R3 floods R2 (destination 0x15) with 64 messages every tick. The body talks to L1
  // (0x11, higher priority) once a tick; L1 talks to R3 (0x16, lower priority) once a tick.
  FloodRun r;
  scenario::BusConfig guarded;  // defaults (30 % duty cap, queue 64) and the guardian at 0.5
  guarded.node_duty_share = 0.5;
  r.bus = std::make_unique<BusModel>(guarded);
  BusModel& bus = *r.bus;
  const std::vector<Message> storm(64, Message{kR2, 9, 9});
  std::uint64_t frames_before = 0;
  for (int k = 0; k < 300; ++k) {
    const Nanos t = Nanos{k} * 10 * kMs;
    if (flood) bus.submit_ns(kR3, t, storm);
    if (k < 290) {
      bus.submit_ns(kBody, t, std::array{Message{kL1, 1, static_cast<std::uint16_t>(k)}});
      bus.submit_ns(kL1, t, std::array{Message{kR3, 2, static_cast<std::uint16_t>(k)}});
    }
    for (const auto& d : bus.advance_to_ns(t + 10 * kMs)) {
      if (d.src == kBody) r.body_worst = std::max(r.body_worst, d.t_deliver - d.t_queued);
      if (d.src == kL1) r.low_worst = std::max(r.low_worst, d.t_deliver - d.t_queued);
    }
    const auto frames = bus.stats().frames;
    r.max_frames_per_tick = std::max(r.max_frames_per_tick, frames - frames_before);
    frames_before = frames;
  }
  return r;
}

TEST(BusRobustness, FloodDegradesOnlyItsOwnAndLowerPriorityTraffic) {
  const FloodRun calm = flood_run(false);
  const FloodRun storm = flood_run(true);
  const auto& sc = storm.bus->stats();
  // The flooder loses its own overflow...
  EXPECT_GT(sc.nodes[kR3].dropped_queue, 10000u);
  // ...the higher-priority sender loses nothing and waits at most one more frame (the
  // flood frame already on the bus when its message arrives).
  EXPECT_EQ(sc.nodes[kBody].dropped_queue, 0u);
  EXPECT_EQ(sc.nodes[kL1].received, 290u);
  EXPECT_LE(storm.body_worst, calm.body_worst + 470 * kUs);
  // Lower-priority traffic waits for the flood but still gets through.
  EXPECT_EQ(sc.nodes[kR3].received, 290u);
  EXPECT_GT(storm.low_worst, calm.low_worst);
  EXPECT_LE(sc.utilization, 0.30 + 1e-9);
  // Bounded work: never more frames per tick than fit in one.
  EXPECT_LE(storm.max_frames_per_tick,
            static_cast<std::uint64_t>(10 * kMs / storm.bus->frame_duration_ns() + 1));
}

TEST(BusRobustness, WithoutTheGuardianAFloodStallsHigherPriorityTraffic) {
  // The reason for the guardian: the flood burns the whole duty budget early in each window,
  // and the body's messages then wait for the window to slide.
  BusModel bus({}, {.seed = 1});  // the guardian is off by default
  const std::vector<Message> storm(64, Message{kR2, 9, 9});
  Nanos worst = 0;
  for (int k = 0; k < 100; ++k) {
    const Nanos t = Nanos{k} * 10 * kMs;
    bus.submit_ns(kR3, t, storm);
    bus.submit_ns(kBody, t, std::array{Message{kL1, 1, 1}});
    for (const auto& d : bus.advance_to_ns(t + 10 * kMs)) {
      if (d.src == kBody) worst = std::max(worst, d.t_deliver - d.t_queued);
    }
  }
  EXPECT_GT(worst, 20 * kMs);
}

TEST(BusRobustness, HugeBatchesAndJumpsStayBounded) {
  BusModel bus({}, {.seed = 1, .trace = false});
  std::vector<Message> huge(200000, Message{kL1, 1, 1});
  const auto t0 = std::chrono::steady_clock::now();
  bus.submit(kBody, 0.0, huge);  // 64 queued, the rest dropped
  EXPECT_EQ(bus.queue_depth(kBody), 64u);
  const auto d = collect(bus.advance_to(1e6));  // a jump of 11 days
  EXPECT_EQ(d.size(), 64u);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  EXPECT_EQ(bus.stats().dropped_queue, 200000u - 64u);
}

// Found by fuzz_bus (tests/fuzz/regressions/bus/clock_jump_stats_oom): a jump to the end
// of the 64-bit clock made stats() allocate one utilisation entry per sim second (~300 GB).
TEST(BusRobustness, ClockStopsAtItsLimitSoStatsStayBounded) {
  BusModel bus({}, {.seed = 1, .trace = false});
  bus.submit(kBody, 0.0, Message{kL1, 1, 1});
  EXPECT_TRUE(bus.advance_to_ns(std::numeric_limits<Nanos>::max()).empty());
  EXPECT_TRUE(bus.advance_to(9e9).empty());
  EXPECT_EQ(bus.now_ns(), 0);
  EXPECT_EQ(bus.stats().bad_times, 2u);
  EXPECT_EQ(bus.advance_to_ns(kMaxTimeNs).size(), 1u) << "the limit itself is a valid time";
  EXPECT_EQ(bus.stats().per_second.size(), static_cast<std::size_t>(kMaxTimeNs / kNanosPerSecond));
}

// Found by fuzz_bus (tests/fuzz/regressions/bus/tiny_duty_cap_window_overflow): a valid but
// vanishing duty cap widened the duty window beyond the 64-bit clock (undefined behaviour).
TEST(BusRobustness, AVanishingDutyCapClosesTheBusAfterOneFrame) {
  scenario::BusConfig c;
  c.duty_cap = 1e-300;
  ASSERT_EQ(BusModel::validate(c), "");
  BusModel bus(c, {.seed = 1});
  bus.submit(kBody, 0.0, std::array{Message{kL1, 1, 1}, Message{kL1, 2, 2}});
  const auto d = collect(bus.advance_to(1000.0));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].wire, 1);
  EXPECT_EQ(bus.queue_depth(kBody), 1u);
}

// Found by fuzz_bus (tests/fuzz/regressions/bus/submit_at_clock_end_overflow): a message
// queued for the end of the 64-bit clock overflowed next_event_ns() (undefined behaviour).
TEST(BusRobustness, MessagesQueuedPastTheClockEndAreRejected) {
  BusModel bus({}, {.seed = 1});
  bus.submit_ns(kBody, std::numeric_limits<Nanos>::max() - 73, std::array{Message{kL1, 1, 1}});
  bus.submit_ns(kBody, kMaxTimeNs + 1, std::array{Message{kL1, 2, 2}});
  EXPECT_FALSE(bus.next_event_ns());
  EXPECT_EQ(bus.stats().rejected, 2u);
  bus.submit_ns(kBody, kMaxTimeNs, std::array{Message{kL1, 3, 3}});
  EXPECT_EQ(bus.stats().rejected, 2u) << "the clock's last instant is still a time";
  EXPECT_TRUE(bus.next_event_ns());
}

TEST(BusConfigTest, ValidateAndApplyAtRunTime) {
  scenario::BusConfig bad;
  bad.loss = 1.5;
  EXPECT_NE(BusModel::validate(bad).find("loss"), std::string::npos);
  EXPECT_THROW(BusModel{bad}, std::invalid_argument);
  bad = {};
  bad.partition = {"physics"};
  EXPECT_FALSE(BusModel::validate(bad).empty());
  bad = {};
  bad.bitrate_bps = std::nan("");
  EXPECT_FALSE(BusModel::validate(bad).empty());
  bad = {};
  bad.queue_limit = 0;
  EXPECT_FALSE(BusModel::validate(bad).empty());
  EXPECT_TRUE(BusModel::validate({}).empty());

  BusModel bus;
  scenario::BusConfig slow;
  slow.bitrate_bps = 20000;
  bus.submit(kL1, 0.0, Message{kL2, 1, 1});
  bus.advance_to(0.0001);  // the first frame is on the bus at 100 kbit/s
  ASSERT_TRUE(bus.apply(slow));
  EXPECT_EQ(bus.config().bitrate_bps, 20000.0);
  bus.submit(kL1, 0.001, Message{kL2, 1, 1});
  bus.advance_to(1.0);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].t_end - frames[0].t_start, 470 * kUs);   // kept its bitrate
  EXPECT_EQ(frames[1].t_end - frames[1].t_start, 2350 * kUs);  // 47 bits at 20 kbit/s
  EXPECT_FALSE(bus.apply(bad));
  EXPECT_EQ(bus.config().bitrate_bps, 20000.0);  // unchanged
  EXPECT_EQ(bus.stats().rejected_configs, 1u);
}

}  // namespace
}  // namespace hannibal::bus
