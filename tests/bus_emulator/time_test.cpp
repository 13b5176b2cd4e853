// Lockstep tick intervals, added latency and jitter, realtime-style advancing.
#include <algorithm>
#include <tuple>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

TEST(BusTicks, DeliveriesLandInTheirTickInterval) {
  scenario::BusConfig cfg;
  cfg.latency_ms = 3.0;
  cfg.jitter_ms = 7.0;
  cfg.duplication = 0.1;
  BusModel bus(cfg, {.seed = 21});
  bus.set_present(kL3, false);
  Xoshiro256 rng(8);
  const Nanos tick = 10 * kMs;
  std::uint64_t returned = 0;
  std::uint64_t last_frame_seen = 0;
  for (int k = 1; k <= 400; ++k) {
    const Nanos t_prev = (k - 1) * tick;
    const Nanos t = k * tick;
    if (k < 300) {
      for (int n = 0; n < kNodeCount; ++n) {
        std::vector<Message> batch(
            rng.below(3),
            Message{static_cast<NodeId>((static_cast<std::uint32_t>(n) + 1 + rng.below(6)) %
                                        kNodeCount),
                    1, 1});
        bus.submit_ns(static_cast<NodeId>(n), t_prev, batch);
      }
    }
    for (const auto& d : bus.advance_to_ns(t)) {
      ASSERT_GT(d.t_deliver, t_prev) << "tick " << k;
      ASSERT_LE(d.t_deliver, t) << "tick " << k;
      ASSERT_GE(d.t_end, d.t_queued + bus.frame_duration_ns() - 400 * kUs);
      ++returned;
      last_frame_seen = std::max(last_frame_seen, d.frame);
    }
  }
  const auto& st = bus.stats();
  EXPECT_GT(st.deliveries, 1000u);
  EXPECT_EQ(returned, st.deliveries + st.nacked);  // every delivery returned exactly once
}

TEST(BusTicks, FrameQueuedAtTickKArrivesAtTickKPlus1) {
  BusModel bus;
  EXPECT_TRUE(bus.advance_to(0.01).empty());
  bus.submit(kL1, 0.01, Message{kL2, 1, 1});
  const auto d = collect(bus.advance_to(0.02));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].t_deliver, 10 * kMs + 470 * kUs);
}

TEST(BusTicks, TransferEndingOnTheBoundaryBelongsToThatTick) {
  BusModel bus;
  bus.submit_ns(kL1, 10 * kMs - 470 * kUs, std::array{Message{kL2, 1, 1}});
  const auto d = collect(bus.advance_to_ns(10 * kMs));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].t_deliver, 10 * kMs);
  EXPECT_TRUE(bus.advance_to_ns(20 * kMs).empty());
}

TEST(BusTicks, StartAtTheAdvanceTargetWaitsForLateSubmissions) {
  // A frame could start at t = 10 ms; a higher-priority one queued at 10 ms (submitted
  // after advance_to(10 ms)) must still win the arbitration at 10 ms.
  BusModel bus;
  bus.submit_ns(kR3, 10 * kMs, std::array{Message{kR2, 1, 1}});
  bus.advance_to_ns(10 * kMs);
  bus.submit_ns(kBody, 10 * kMs, std::array{Message{kL1, 1, 1}});
  bus.advance_to_ns(20 * kMs);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].src, kBody);
  EXPECT_EQ(frames[0].t_start, 10 * kMs);
}

TEST(BusLatency, AddedLatencyShiftsEveryDeliveryExactly) {
  auto cfg = open_bus();
  cfg.latency_ms = 5.0;
  BusModel bus(cfg);
  bus.set_present(kR3, false);
  const auto d = send_and_drain(bus, kBody, kBroadcast, 200);
  ASSERT_EQ(d.size(), 200u * 5);
  for (const auto& x : d) EXPECT_EQ(x.t_deliver - x.t_end, 5 * kMs);
  // The bus is not held: frames still follow each other back to back.
  const auto frames = bus_frames(bus);
  EXPECT_EQ(frames.back().t_start, Nanos{199} * 470 * kUs);
  // NACKs are seen on the wire by the sender: not delayed.
  bus.submit(kBody, bus.now(), Message{kR3, 1, 1});
  const auto n = collect(bus.advance_to(bus.now() + 1.0));
  ASSERT_EQ(n.size(), 1u);
  EXPECT_EQ(n[0].t_deliver, n[0].t_end);
}

TEST(BusLatency, JitterIsUniformWithinItsBound) {
  auto cfg = open_bus();
  cfg.latency_ms = 1.0;
  cfg.jitter_ms = 2.0;
  BusModel bus(cfg, {.seed = 13});
  const auto d = send_and_drain(bus, kL1, kBroadcast, 2000);
  ASSERT_EQ(d.size(), 12000u);
  double sum = 0;
  Nanos lo = INT64_MAX, hi = 0;
  for (const auto& x : d) {
    const Nanos j = x.t_deliver - x.t_end - 1 * kMs;
    ASSERT_GE(j, 0);
    ASSERT_LE(j, 2 * kMs);
    sum += static_cast<double>(j);
    lo = std::min(lo, j);
    hi = std::max(hi, j);
  }
  const double mean = sum / static_cast<double>(d.size());
  EXPECT_NEAR(mean, 1e6, 0.03e6);  // uniform 0..2 ms: mean 1 ms, sd of mean ~ 5 us
  EXPECT_LT(lo, 50 * kUs);
  EXPECT_GT(hi, 2 * kMs - 50 * kUs);
  // Returned in delivery-time order even though jitter reorders them.
  EXPECT_TRUE(std::is_sorted(d.begin(), d.end(), [](const Delivery& a, const Delivery& b) {
    return a.t_deliver < b.t_deliver;
  }));
  const auto& st = bus.stats();
  EXPECT_NEAR(st.delivery_latency.mean_us - st.latency.mean_us, 2000.0, 40.0);
}

struct Offer {
  Nanos t;
  NodeId src;
  Message m;
};

std::vector<Offer> offers(std::uint64_t seed) {
  Xoshiro256 rng(seed);
  std::vector<Offer> v;
  for (Nanos t = 0; t < 2000 * kMs; t += static_cast<Nanos>(rng.below(2000)) * kUs) {
    const auto src = static_cast<NodeId>(rng.below(7));
    auto dst = static_cast<NodeId>(rng.below(8));
    if (dst == 7 || dst == src) dst = kBroadcast;
    v.push_back({t, src,
                 Message{dst, static_cast<std::uint16_t>(rng.below(256)),
                         static_cast<std::uint16_t>(rng.below(65536))}});
  }
  return v;
}

scenario::BusConfig faulty() {
  scenario::BusConfig cfg;
  cfg.latency_ms = 2.0;
  cfg.jitter_ms = 4.0;
  cfg.loss = 0.05;
  cfg.burst = {0.02, 0.3, 0.9};
  cfg.corruption = 0.05;
  cfg.duplication = 0.05;
  cfg.queue_limit = 8;
  return cfg;
}

auto key(const Delivery& d) {
  return std::tuple(d.t_deliver, d.frame, d.to, d.status, d.value);
}

TEST(BusRealtime, HowTimeIsChoppedDoesNotChangeTheResult) {
  const auto offered = offers(3);
  // Lockstep: 10 ms ticks; all offers of [t(k), t(k+1)) submitted before advancing.
  BusModel a(faulty(), {.seed = 5});
  std::vector<Delivery> da;
  std::size_t i = 0;
  for (Nanos t = 0; t < 2100 * kMs; t += 10 * kMs) {
    for (; i < offered.size() && offered[i].t < t + 10 * kMs; ++i) {
      a.submit_ns(offered[i].src, offered[i].t, std::span(&offered[i].m, 1));
    }
    for (const auto& d : a.advance_to_ns(t + 10 * kMs)) da.push_back(d);
  }
  // Realtime-like: irregular advances, each offer submitted when "it arrives" (now <= t),
  // with seconds as double as a wall-clock main would use.
  BusModel b(faulty(), {.seed = 5});
  std::vector<Delivery> db;
  Xoshiro256 rng(99);
  i = 0;
  while (b.now_ns() < 2100 * kMs) {
    const double next = b.now() + 1e-6 * (1 + rng.below(2500));
    for (; i < offered.size() && offered[i].t < *to_nanos(next); ++i) {
      b.submit_ns(offered[i].src, offered[i].t, std::span(&offered[i].m, 1));
    }
    const auto bound_after_submit = b.next_event_ns();
    const auto out = b.advance_to(next);
    for (const auto& d : out) {
      ASSERT_TRUE(bound_after_submit.has_value());
      ASSERT_GE(d.t_deliver, *bound_after_submit);
      db.push_back(d);
    }
  }
  ASSERT_GT(da.size(), 1000u);
  ASSERT_EQ(da.size(), db.size());
  std::sort(da.begin(), da.end(), [](auto& x, auto& y) { return key(x) < key(y); });
  std::sort(db.begin(), db.end(), [](auto& x, auto& y) { return key(x) < key(y); });
  for (std::size_t k = 0; k < da.size(); ++k) ASSERT_EQ(key(da[k]), key(db[k])) << k;
  // Same rows; only the order of rows decided at the same instant may differ.
  auto rows = [](const BusModel& m) {
    std::vector<FrameRecord> v(m.trace().begin(), m.trace().end());
    std::sort(v.begin(), v.end(), [](const FrameRecord& x, const FrameRecord& y) {
      return std::tuple(x.frame, x.status) < std::tuple(y.frame, y.status);
    });
    return v;
  };
  EXPECT_EQ(rows(a), rows(b));
  EXPECT_GT(a.stats().dropped_queue, 0u);
  EXPECT_EQ(a.stats().dropped_queue, b.stats().dropped_queue);
  EXPECT_EQ(a.stats().latency.p99_us, b.stats().latency.p99_us);
}

TEST(BusRealtime, LateSubmissionIsScheduledFromNow) {
  BusModel bus;
  bus.advance_to(1.0);
  bus.submit(kL1, 0.5, Message{kL2, 1, 1});  // stamped in the past
  const auto d = collect(bus.advance_to(1.01));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].t_start, 1000 * kMs);
  EXPECT_EQ(d[0].t_queued, 500 * kMs);
  EXPECT_EQ(bus.stats().late_submissions, 1u);
  EXPECT_TRUE(bus.advance_to(0.5).empty());  // backwards: ignored, counted
  EXPECT_EQ(bus.stats().bad_times, 1u);
}

}  // namespace
}  // namespace hannibal::bus
