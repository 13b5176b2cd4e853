// Seeded link faults: loss, burst loss, corruption, duplication, NACK, partition, absence.
#include <algorithm>
#include <bit>
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

// |x - n p| <= z sigma for a binomial(n, p).
void expect_binomial(std::uint64_t x, std::uint64_t n, double p, const char* what) {
  const double mean = static_cast<double>(n) * p;
  const double sigma = std::sqrt(static_cast<double>(n) * p * (1 - p));
  EXPECT_NEAR(static_cast<double>(x), mean, 4.5 * sigma + 1e-9)
      << what << ": " << x << " of " << n << " at p = " << p;
}

TEST(BusLoss, RandomLossWithinBinomialBounds) {
  for (double p : {0.0, 0.05, 0.3, 1.0}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      auto cfg = open_bus();
      cfg.loss = p;
      BusModel bus(cfg, {.seed = seed});
      const int n = 4000;
      const auto d = send_and_drain(bus, kL1, kR1, n);
      const auto& st = bus.stats();
      EXPECT_EQ(st.frames, static_cast<std::uint64_t>(n));  // lost frames still use the bus
      // Each lost frame goes back to its sender as a NACK (nobody acknowledged the data).
      const auto nacks = static_cast<std::uint64_t>(std::count_if(
          d.begin(), d.end(), [](const Delivery& x) { return x.status == FrameStatus::nacked; }));
      EXPECT_EQ(nacks, st.lost);
      EXPECT_EQ(st.lost + (d.size() - nacks), static_cast<std::uint64_t>(n));
      EXPECT_EQ(st.nodes[kL1].nacked, st.lost);
      EXPECT_EQ(st.nacked, 0u);  // every address was there
      expect_binomial(st.lost, n, p, "lost");
      EXPECT_EQ(st.lost_burst, 0u);
    }
  }
}

// Mean length of runs of consecutive lost frames, in bus order.
double mean_burst(const std::vector<FrameRecord>& frames, std::uint64_t* bursts) {
  std::uint64_t runs = 0, lost = 0;
  bool in_run = false;
  for (const auto& f : frames) {
    const bool l = f.status == FrameStatus::lost;
    lost += l;
    if (l && !in_run) ++runs;
    in_run = l;
  }
  *bursts = runs;
  return runs ? static_cast<double>(lost) / static_cast<double>(runs) : 0.0;
}

TEST(BusLoss, BurstLossShowsConfiguredMeanBurstLength) {
  for (double p_exit : {0.25, 0.5}) {
    auto cfg = open_bus();
    cfg.burst = {0.02, p_exit, 1.0};
    BusModel bus(cfg, {.seed = 9, .trace = true, .trace_reserve = 100000});
    const int n = 100000;
    send_and_drain(bus, kBody, kL1, n);
    std::uint64_t bursts = 0;
    const double mean = mean_burst(bus_frames(bus), &bursts);
    EXPECT_GT(bursts, 500u);
    EXPECT_NEAR(mean, 1.0 / p_exit, 0.1 / p_exit) << "p_exit " << p_exit;
    // Stationary share of the bad state: p_enter / (p_enter + p_exit).
    const double share = 0.02 / (0.02 + p_exit);
    EXPECT_NEAR(static_cast<double>(bus.stats().lost) / n, share, 0.15 * share);
    EXPECT_EQ(bus.stats().lost_burst, bus.stats().lost);
  }
  // Independent loss at a similar rate does not make bursts of that length.
  auto cfg = open_bus();
  cfg.loss = 0.074;
  BusModel bus(cfg, {.seed = 9});
  send_and_drain(bus, kBody, kL1, 50000);
  std::uint64_t bursts = 0;
  EXPECT_LT(mean_burst(bus_frames(bus), &bursts), 1.2);
}

TEST(BusCorruption, OneFlippedBitDeliveredUnlessDetected) {
  auto cfg = open_bus();
  cfg.corruption = 0.2;
  BusModel bus(cfg, {.seed = 4});
  const int n = 5000;
  const auto d = send_and_drain(bus, kL2, kR3, n);
  const auto& st = bus.stats();
  expect_binomial(st.corrupted + st.corrupt_detected, n, 0.2, "corrupted");
  EXPECT_GT(st.corrupt_detected, 0u);
  EXPECT_EQ(d.size() + st.corrupt_detected, static_cast<std::size_t>(n));
  std::map<std::uint64_t, FrameRecord> rec;
  for (const auto& r : bus.trace()) rec[r.frame] = r;
  std::uint64_t corrupted = 0;
  for (const auto& x : d) {
    const auto& r = rec.at(x.frame);
    const std::uint32_t sent =
        (std::uint32_t{address_of(kL2)} << 24) | (std::uint32_t{r.wire} << 16) | r.value;
    const std::uint32_t got =
        (std::uint32_t{address_of(x.src)} << 24) | (std::uint32_t{x.wire} << 16) | x.value;
    if (x.corrupted) {
      ++corrupted;
      EXPECT_EQ(x.status, FrameStatus::corrupted);
      EXPECT_EQ(r.status, FrameStatus::corrupted);
      ASSERT_GE(r.flipped_bit, 0);
      EXPECT_EQ(std::popcount(sent ^ got), 1);
      EXPECT_EQ(sent ^ got, 0x80000000u >> r.flipped_bit);
    } else {
      EXPECT_EQ(sent, got);
      EXPECT_EQ(r.flipped_bit, -1);
    }
  }
  EXPECT_EQ(corrupted, st.corrupted);
  for (const auto& [frame, r] : rec) {
    if (r.status == FrameStatus::corrupt_detected) {
      EXPECT_LT(r.flipped_bit, 8);  // only the source byte can be seen to be wrong
    }
  }
}

TEST(BusDuplication, DuplicatedFramesArriveTwiceAtEveryReceiver) {
  auto cfg = open_bus();
  cfg.duplication = 0.25;
  BusModel bus(cfg, {.seed = 5});
  const int n = 2000;
  const auto d = send_and_drain(bus, kBody, kBroadcast, n);
  const auto& st = bus.stats();
  expect_binomial(st.duplicated, n, 0.25, "duplicated");
  EXPECT_EQ(d.size(), 6u * (n + st.duplicated));
  EXPECT_EQ(st.frames, static_cast<std::uint64_t>(n));  // duplicates cost no bus time
  std::map<std::uint64_t, int> copies;
  for (const auto& x : d) copies[x.frame] += 1;
  std::uint64_t dup_rows = 0;
  for (const auto& r : bus.trace()) {
    if (r.status == FrameStatus::duplicate) {
      ++dup_rows;
      EXPECT_EQ(copies[r.frame], 12);
    }
  }
  EXPECT_EQ(dup_rows, st.duplicated);
}

TEST(BusNack, AbsentNodeIsNackedAndSenderTold) {
  BusModel bus;
  bus.set_present(kL2, false);
  bus.submit(kBody, 0.001, Message{kL2, 3, 4});
  bus.submit(kR1, 0.001, Message{kL3, 3, 4});
  const auto d = collect(bus.advance_to(0.01));
  ASSERT_EQ(d.size(), 2u);
  const Delivery* nack = nullptr;
  for (const auto& x : d) {
    EXPECT_NE(x.to, kL2);
    if (x.status == FrameStatus::nacked) nack = &x;
  }
  ASSERT_NE(nack, nullptr);
  EXPECT_EQ(nack->to, kBody);
  EXPECT_EQ(nack->dst, kL2);
  EXPECT_EQ(nack->t_deliver, nack->t_end);
  EXPECT_EQ(nack->t_end - nack->t_start, 110 * kUs);
  EXPECT_EQ(bus.stats().nacked, 1u);
  EXPECT_EQ(bus.stats().nodes[kBody].nacked, 1u);
  // Back again: delivered.
  bus.set_present(kL2, true);
  bus.submit(kBody, 0.01, Message{kL2, 3, 4});
  const auto d2 = collect(bus.advance_to(0.02));
  ASSERT_EQ(d2.size(), 1u);
  EXPECT_EQ(d2[0].status, FrameStatus::delivered);
  EXPECT_EQ(d2[0].to, kL2);
}

// A frame the bus lost reached nobody, so nobody acknowledged its data: the sender is told
// at the frame's end, after the whole frame's time on the bus (not the address only).
TEST(BusNack, ALostFrameIsNackedToItsSenderAtItsEnd) {
  auto cfg = open_bus();
  cfg.loss = 1.0;
  BusModel bus(cfg, {.seed = 3});
  bus.submit(kL1, 0.001, Message{kBroadcast, 7, 9});
  const auto d = collect(bus.advance_to(0.01));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].status, FrameStatus::nacked);
  EXPECT_EQ(d[0].to, kL1);
  EXPECT_EQ(d[0].src, kL1);
  EXPECT_EQ(d[0].dst, kBroadcast);
  EXPECT_EQ(d[0].wire, 7);
  EXPECT_EQ(d[0].value, 9);
  EXPECT_EQ(d[0].t_deliver, d[0].t_end);
  EXPECT_EQ(d[0].t_end - d[0].t_start, bus.frame_duration_ns());
  EXPECT_EQ(bus.stats().lost, 1u);
  EXPECT_EQ(bus.stats().nacked, 0u);
  EXPECT_EQ(bus.stats().nodes[kL1].nacked, 1u);
}

TEST(BusNack, BroadcastReachesPresentNodesAndIsNackedOnlyIfNobodyListens) {
  BusModel bus;
  for (NodeId n = 1; n < kNodeCount; ++n) bus.set_present(n, n == kR2);
  bus.submit(kBody, 0.0, Message{kBroadcast, 1, 1});
  auto d = collect(bus.advance_to(0.01));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].to, kR2);
  EXPECT_EQ(d[0].dst, kBroadcast);
  bus.set_present(kR2, false);
  bus.submit(kBody, 0.01, Message{kBroadcast, 1, 1});
  d = collect(bus.advance_to(0.02));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].status, FrameStatus::nacked);
  EXPECT_EQ(d[0].to, kBody);
}

TEST(BusAbsence, AbsentSenderQueueIsFlushedAndItsSubmissionsDropped) {
  BusModel bus;
  std::vector<Message> batch(5, Message{kBody, 1, 1});
  bus.submit(kL3, 0.0, batch);
  bus.advance_to(0.0003);  // one frame on the bus, not finished
  bus.set_present(kL3, false);
  bus.submit(kL3, 0.001, batch);
  const auto d = collect(bus.advance_to(0.01));
  EXPECT_EQ(d.size(), 1u);  // the one already in transfer completes
  EXPECT_EQ(bus.stats().dropped_absent, 4u + 5u);
  EXPECT_EQ(bus.queue_depth(kL3), 0u);
}

TEST(BusPartition, CutOffNodeNeitherSendsNorReceivesAndHeals) {
  scenario::BusConfig cfg;
  cfg.partition = {"leg_R1"};
  BusModel bus(cfg);
  EXPECT_TRUE(bus.partitioned(kR1));
  bus.submit(kR1, 0.0, Message{kBody, 1, 1});
  bus.submit(kBody, 0.0, Message{kR1, 2, 2});
  bus.submit(kL1, 0.0, Message{kBroadcast, 3, 3});
  const auto d = collect(bus.advance_to(0.01));
  const auto& st = bus.stats();
  EXPECT_EQ(st.dropped_partition, 1u);
  EXPECT_EQ(st.nodes[kR1].frames, 0u);  // no bus time
  EXPECT_EQ(st.nacked, 1u);             // body -> R1
  EXPECT_EQ(st.frames, 2u);
  for (const auto& x : d) EXPECT_NE(x.to, kR1);
  EXPECT_EQ(d.size(), 1u + 5u);  // NACK to body, broadcast to the five others
  // Heal at run time through apply().
  cfg.partition.clear();
  ASSERT_TRUE(bus.apply(cfg));
  EXPECT_FALSE(bus.partitioned(kR1));
  bus.submit(kR1, 0.01, Message{kBody, 1, 1});
  const auto d2 = collect(bus.advance_to(0.02));
  ASSERT_EQ(d2.size(), 1u);
  EXPECT_EQ(d2[0].to, kBody);
  EXPECT_EQ(d2[0].src, kR1);
}

TEST(BusFaults, StreamsAreIndependent) {
  // Turning duplication and corruption on must not change which frames are lost.
  auto lost_set = [](bool extra) {
    auto cfg = open_bus();
    cfg.loss = 0.1;
    if (extra) {
      cfg.duplication = 0.3;
      cfg.corruption = 0.3;
      cfg.jitter_ms = 1.0;
    }
    BusModel bus(cfg, {.seed = 77});
    send_and_drain(bus, kL1, kBroadcast, 3000);
    std::vector<std::uint64_t> lost;
    for (const auto& r : bus.trace()) {
      if (r.status == FrameStatus::lost) lost.push_back(r.frame);
    }
    return lost;
  };
  EXPECT_EQ(lost_set(false), lost_set(true));
}

}  // namespace
}  // namespace hannibal::bus
