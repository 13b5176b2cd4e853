// Timing against the analytic model: frame bit count, durations, serialisation.
#include <map>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

TEST(BusTiming, FrameFormatBitCount) {
  // START + (7-bit address + R/W + ACK) + 4 x (byte + ACK) + STOP.
  EXPECT_EQ(kFrameBits, 1 + 9 + 4 * 9 + 1);
  EXPECT_EQ(kFrameBits, 47);
  EXPECT_EQ(kNackFrameBits, 11);  // START + address phase + STOP
}

TEST(BusTiming, OneFrameAt100kbpsLastsBitCountTimes10us) {
  BusModel bus;  // defaults: 100 kbit/s
  EXPECT_EQ(bus.frame_duration_ns(), 47 * (10 * kUs));
  bus.submit(kL1, 0.001, Message{kR2, 7, 0xBEEF});
  const auto d = collect(bus.advance_to(0.01));
  ASSERT_EQ(d.size(), 1u);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].t_start, 1 * kMs);
  EXPECT_EQ(frames[0].t_end - frames[0].t_start, kFrameBits * (10 * kUs));
  EXPECT_EQ(frames[0].bits, kFrameBits);
  EXPECT_EQ(d[0].t_deliver, frames[0].t_end);
  EXPECT_EQ(d[0].to, kR2);
  EXPECT_EQ(d[0].src, kL1);
  EXPECT_EQ(d[0].wire, 7);
  EXPECT_EQ(d[0].value, 0xBEEF);
  EXPECT_EQ(d[0].status, FrameStatus::delivered);
  EXPECT_EQ(bus.stats().bits, static_cast<std::uint64_t>(kFrameBits));
}

TEST(BusTiming, NackCostsTheAddressPhaseOnly) {
  BusModel bus;
  bus.set_present(kL3, false);
  bus.submit(kBody, 0.0, Message{kL3, 1, 2});
  const auto d = collect(bus.advance_to(0.01));
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].t_end - frames[0].t_start, kNackFrameBits * (10 * kUs));
  EXPECT_EQ(frames[0].bits, kNackFrameBits);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].status, FrameStatus::nacked);
}

// Random traffic from every node, with broadcasts, absent nodes and the duty cap on.
void random_traffic(BusModel& bus, std::uint64_t seed, int ticks) {
  Xoshiro256 rng(seed);
  for (int k = 0; k < ticks; ++k) {
    const Nanos t = k * (10 * kMs);
    for (int n = 0; n < kNodeCount; ++n) {
      const auto count = rng.below(4);
      for (std::uint32_t i = 0; i < count; ++i) {
        auto dst = static_cast<NodeId>(rng.below(8));
        if (dst == 7) dst = kBroadcast;
        if (dst == n) dst = kBroadcast;
        bus.submit_ns(static_cast<NodeId>(n), t + rng.below(10'000) * kUs / 1000,
                      std::span<const Message>(
                          std::array{Message{dst, static_cast<std::uint16_t>(rng.below(256)),
                                             static_cast<std::uint16_t>(rng.below(65536))}}));
      }
    }
    bus.advance_to_ns(t + 10 * kMs);
  }
}

TEST(BusTiming, BackToBackFramesNeverOverlap) {
  for (double cap : {1.0, 0.3}) {
    auto cfg = open_bus();
    cfg.duty_cap = cap;
    BusModel bus(cfg, {.seed = 11});
    bus.set_present(kR1, false);
    random_traffic(bus, 5, 300);
    const auto frames = bus_frames(bus);
    ASSERT_GT(frames.size(), 500u);
    for (std::size_t i = 1; i < frames.size(); ++i) {
      ASSERT_GE(frames[i].t_start, frames[i - 1].t_end) << "frame " << i << " cap " << cap;
      ASSERT_GT(frames[i].t_end, frames[i].t_start);
    }
  }
}

TEST(BusTiming, QueuedFramesGoBackToBackWithoutCap) {
  BusModel bus(open_bus());
  send_and_drain(bus, kL2, kR3, 100);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 100u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].t_start, static_cast<Nanos>(i) * 470 * kUs);
  }
}

TEST(BusTiming, HalvingBitrateDoublesEveryDuration) {
  auto run = [](double bitrate) {
    auto cfg = open_bus();
    cfg.bitrate_bps = bitrate;
    BusModel bus(cfg);
    bus.set_present(kL1, false);  // frames to L1 are NACKed: those durations double too
    for (int n = 0; n < kNodeCount; ++n) {
      std::vector<Message> batch;
      batch.reserve(20);
      for (int i = 0; i < 20; ++i)
        batch.push_back({static_cast<NodeId>((n + 1 + i % 6) % kNodeCount), 1, 2});
      bus.submit_ns(static_cast<NodeId>(n), 0, batch);
    }
    bus.advance_to(100.0);
    std::map<std::uint64_t, FrameRecord> by_frame;
    for (const auto& r : bus_frames(bus)) by_frame[r.frame] = r;
    return by_frame;
  };
  const auto fast = run(100000.0);
  const auto slow = run(50000.0);
  ASSERT_EQ(fast.size(), slow.size());
  ASSERT_EQ(fast.size(), 120u);  // L1, absent, sends nothing
  int nacks = 0;
  for (const auto& [frame, f] : fast) {
    const auto& s = slow.at(frame);
    EXPECT_EQ(s.t_end - s.t_start, 2 * (f.t_end - f.t_start)) << "frame " << frame;
    EXPECT_EQ(s.t_start, 2 * f.t_start) << "frame " << frame;  // all queued at 0, no cap
    EXPECT_EQ(s.status, f.status);
    nacks += f.status == FrameStatus::nacked;
  }
  EXPECT_GT(nacks, 0);
}

}  // namespace
}  // namespace hannibal::bus
