// Duty cap over every window, the bus guardian, and queue limits.
#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

// Bus time of `frames` inside [a, b).
Nanos busy_in(const std::vector<FrameRecord>& frames, Nanos a, Nanos b) {
  Nanos busy = 0;
  for (const auto& f : frames)
    busy += std::max<Nanos>(0, std::min(b, f.t_end) - std::max(a, f.t_start));
  return busy;
}

struct DutyCase {
  double cap;
  double window_ms;
};
void PrintTo(const DutyCase& c, std::ostream* os) {
  *os << "cap " << c.cap << " window " << c.window_ms << " ms";
}

class BusDutyCap : public ::testing::TestWithParam<DutyCase> {};

TEST_P(BusDutyCap, HoldsInEveryWindowAndIsReached) {
  const auto [cap, window_ms] = GetParam();
  scenario::BusConfig cfg;
  cfg.duty_cap = cap;
  cfg.duty_window_ms = window_ms;
  cfg.queue_limit = 100000;
  BusModel bus(cfg, {.seed = 1});  // the guardian is off by default
  // Every node floods from t = 0; also traffic arriving later in bursts.
  for (int n = 0; n < kNodeCount; ++n) {
    std::vector<Message> batch(400, Message{static_cast<NodeId>((n + 1) % kNodeCount), 1, 1});
    bus.submit_ns(static_cast<NodeId>(n), 0, batch);
  }
  const Nanos horizon = 2000 * kMs;
  bus.advance_to_ns(horizon);
  const auto frames = bus_frames(bus);
  ASSERT_GT(frames.size(), 100u);
  const auto window = static_cast<Nanos>(window_ms * 1e6);
  const auto budget = static_cast<Nanos>(cap * static_cast<double>(window));
  // The busy share of a sliding window is maximal when the window ends at a frame end or
  // starts at a frame start; check all of those and a sweep of other positions.
  for (const auto& f : frames) {
    ASSERT_LE(busy_in(frames, f.t_end - window, f.t_end), budget) << "window ending " << f.t_end;
    ASSERT_LE(busy_in(frames, f.t_start, f.t_start + window), budget)
        << "window from " << f.t_start;
  }
  for (Nanos a = -window; a < horizon; a += 37 * kUs) {
    ASSERT_LE(busy_in(frames, a, a + window), budget) << "window from " << a;
  }
  const auto& st = bus.stats();
  EXPECT_LE(st.max_window_duty, cap);
  EXPECT_GT(st.max_window_duty, cap - 0.47 / window_ms);  // within one frame of the cap
  // Saturated, the long-run utilisation reaches the cap (within a frame per window).
  EXPECT_GT(st.utilization, cap * 0.95 - 0.47 / window_ms);
  EXPECT_LE(st.utilization, cap + 1e-9);
  EXPECT_GT(st.duty_deferrals, 0u);
}

INSTANTIATE_TEST_SUITE_P(Windows, BusDutyCap,
                         ::testing::Values(DutyCase{0.30, 100.0}, DutyCase{0.30, 10.0},
                                           DutyCase{0.5, 7.3}, DutyCase{0.1, 25.0}));

TEST(BusDutyCapEdge, CapOfOneIsWorkConserving) {
  BusModel bus(open_bus());
  send_and_drain(bus, kL1, kL2, 1000);
  const auto& st = bus.stats();
  EXPECT_EQ(st.frames, 1000u);
  EXPECT_EQ(bus_frames(bus).back().t_end, Nanos{1000} * 470 * kUs);
  EXPECT_EQ(st.duty_deferrals, 0u);
}

TEST(BusDutyCapEdge, WindowTooShortForOneFrameIsWidenedNotStalled) {
  scenario::BusConfig cfg;
  cfg.bitrate_bps = 1000.0;  // one frame = 47 ms > 30 % of 100 ms
  BusModel bus(cfg);
  const auto d = send_and_drain(bus, kBody, kL1, 5);
  EXPECT_EQ(d.size(), 5u);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 5u);
  const auto window = static_cast<Nanos>(std::ceil(47e6 / 0.3));
  for (const auto& f : frames) EXPECT_LE(busy_in(frames, f.t_end - window, f.t_end), 47 * kMs);
}

TEST(BusGuardian, OneNodeGetsAtMostItsShareOfTheBudget) {
  scenario::BusConfig cfg;
  cfg.queue_limit = 100000;
  cfg.node_duty_share = 0.5;
  BusModel bus(cfg, {.seed = 1});
  std::vector<Message> batch(2000, Message{kL1, 1, 1});
  bus.submit(kR3, 0.0, batch);
  bus.advance_to(3.0);
  const auto frames = bus_frames(bus);
  const Nanos window = 100 * kMs;
  for (const auto& f : frames) {
    ASSERT_LE(busy_in(frames, f.t_end - window, f.t_end), 15 * kMs);
  }
  EXPECT_NEAR(bus.stats().utilization, 0.15, 0.01);
}

// bus.node_duty_share (0 = off): the share of each duty window's budget one node may use;
// the frames beyond it wait for the window to slide, and are counted.
TEST(BusGuardian, ShareIsAScenarioKnobAndDeferralsAreCounted) {
  const auto flood = [](double share) {
    scenario::BusConfig cfg;
    cfg.queue_limit = 100000;
    cfg.node_duty_share = share;
    auto bus = std::make_unique<BusModel>(cfg, Options{.seed = 1});
    bus->submit(kR3, 0.0, std::vector<Message>(2000, Message{kL1, 1, 1}));
    // A second node's sparse traffic: one frame every 50 ms.
    for (int k = 0; k < 60; ++k) {
      bus->submit(kL2, 0.05 * k, Message{kR1, 2, static_cast<std::uint16_t>(k)});
    }
    bus->advance_to(3.0);
    return bus;
  };
  const auto off = flood(0.0);
  const auto guarded = flood(0.2);
  // Off: the flood takes the whole duty cap; nothing is held back by a guardian.
  EXPECT_NEAR(off->stats().utilization, 0.30, 0.01);
  EXPECT_EQ(off->stats().guardian_deferrals, 0u);
  EXPECT_GT(off->stats().duty_deferrals, 0u);
  // 0.2: R3 gets 20 % of the 30 ms budget, 6 ms in every 100 ms window.
  const auto frames = bus_frames(*guarded);
  std::vector<FrameRecord> r3;
  for (const auto& f : frames) {
    if (f.src == kR3) r3.push_back(f);
  }
  for (const auto& f : r3) ASSERT_LE(busy_in(r3, f.t_end - 100 * kMs, f.t_end), 6 * kMs);
  EXPECT_NEAR(guarded->stats().nodes[kR3].utilization, 0.06, 0.005);
  const Stats& st = guarded->stats();
  // The flood's queue waits once per window (its next frames then follow back to back):
  // about 30 deferrals in 3 s.
  EXPECT_GE(st.guardian_deferrals, 25u);
  EXPECT_LE(st.guardian_deferrals, 31u);
  EXPECT_LE(st.guardian_deferrals, st.duty_deferrals);
  EXPECT_EQ(st.classes[static_cast<std::size_t>(model::MessageClass::inter_leg)].guardian_deferrals,
            st.guardian_deferrals);
  // The other node is not held back by R3's guardian: all its frames were sent.
  EXPECT_EQ(st.nodes[kR1].received, 60u);
  // Out of range is a configuration error naming the knob.
  scenario::BusConfig bad;
  bad.node_duty_share = 1.5;
  EXPECT_NE(BusModel::validate(bad).find("node_duty_share"), std::string::npos);
}

TEST(BusStats, TrafficIsSplitPerMessageClass) {
  BusModel bus;
  bus.submit(kL1, 0.0, Message{kBody, model::kSensorWire, 7});
  bus.submit(kL1, 0.0, Message{kBody, model::kSensorWire + 5, 7});
  bus.submit(kBody, 0.0, Message{kL1, model::kTargetWire + 2, 9});
  bus.submit(kL2, 0.0, Message{kBroadcast, 17, 1});
  bus.advance_to(0.1);
  const Stats& st = bus.stats();
  const auto& c = st.classes;
  EXPECT_EQ(c[static_cast<std::size_t>(model::MessageClass::sensor)].frames, 2u);
  EXPECT_EQ(c[static_cast<std::size_t>(model::MessageClass::command)].frames, 1u);
  EXPECT_EQ(c[static_cast<std::size_t>(model::MessageClass::inter_leg)].frames, 1u);
  double sum = 0;
  for (const ClassStats& cs : c) sum += cs.utilization;
  EXPECT_NEAR(sum, st.utilization, 1e-12);
  EXPECT_NEAR(c[static_cast<std::size_t>(model::MessageClass::sensor)].busy_s, 2 * 470e-6, 1e-9);
}

TEST(BusQueue, LimitDropsExactlyTheOverflow) {
  scenario::BusConfig cfg;
  cfg.queue_limit = 10;
  BusModel bus(cfg);
  std::vector<Message> batch;
  batch.reserve(25);
  for (int i = 0; i < 25; ++i) batch.push_back({kR1, static_cast<std::uint16_t>(i), 0});
  bus.submit(kL1, 0.0, batch);
  EXPECT_EQ(bus.queue_depth(kL1), 10u);
  const auto& st0 = bus.stats();
  EXPECT_EQ(st0.dropped_queue, 15u);
  EXPECT_EQ(st0.nodes[kL1].dropped_queue, 15u);
  EXPECT_EQ(st0.max_queue_depth, 10u);
  int dropped_rows = 0;
  for (const auto& r : bus.trace()) {
    if (r.status == FrameStatus::dropped_queue) {
      ++dropped_rows;
      EXPECT_GE(r.wire, 10);  // the newest messages are the ones dropped
    }
  }
  EXPECT_EQ(dropped_rows, 15);
  const auto d = collect(bus.advance_to(0.1));
  EXPECT_EQ(d.size(), 10u);
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_EQ(d[i].wire, i);
  // Drained: the next 10 fit again; the 11th does not, while 10 wait.
  bus.submit(kL1, 0.1, std::span<const Message>(batch.data(), 11));
  EXPECT_EQ(bus.stats().dropped_queue, 16u);
  EXPECT_EQ(bus.stats().nodes[kL2].dropped_queue, 0u);
}

}  // namespace
}  // namespace hannibal::bus
