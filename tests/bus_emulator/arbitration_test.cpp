// Node addresses and I²C arbitration of simultaneous starts.
#include <set>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace hannibal::bus {
namespace {
using namespace test;

TEST(BusAddresses, SevenDistinctUnreservedAddresses) {
  std::set<std::uint8_t> seen;
  for (int n = 0; n < kNodeCount; ++n) {
    const auto a = address_of(static_cast<NodeId>(n));
    EXPECT_GE(a, 0x08) << "reserved";
    EXPECT_LT(a, 0x78) << "reserved";
    EXPECT_EQ(node_at_address(a), static_cast<NodeId>(n));
    seen.insert(a);
  }
  EXPECT_EQ(seen.size(), 7u);
  EXPECT_EQ(address_of(kBroadcast), kGeneralCallAddress);
  EXPECT_EQ(kGeneralCallAddress, 0x00);
  EXPECT_EQ(address_of(kBody), 0x10);
  EXPECT_EQ(address_of(kR3), 0x16);
  EXPECT_EQ(node_name(kL2), "L2");
  EXPECT_EQ(node_from_name("leg_R1"), kR1);
  EXPECT_EQ(node_from_name("body"), kBody);
  EXPECT_EQ(node_from_name("physics"), std::nullopt);
}

TEST(BusArbitration, SimultaneousStartsLowestBitStringWins) {
  BusModel bus;
  struct Tx {
    NodeId src;
    NodeId dst;
  };
  // Submitted in an order unrelated to priority.
  const std::vector<Tx> txs = {{kBody, kR3}, {kL1, kBody},      {kL2, kBody}, {kL3, kBroadcast},
                               {kR1, kL1},   {kR2, kBroadcast}, {kR3, kL2}};
  for (const auto& tx : txs) bus.submit(tx.src, 0.002, Message{tx.dst, 9, tx.src});
  bus.advance_to(0.02);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 7u);
  // Lowest (destination address, source address) first: general call 0x00 beats every
  // node address; within a destination the lower source byte wins.
  const std::vector<Tx> expected = {{kL3, kBroadcast}, {kR2, kBroadcast}, {kL1, kBody},
                                    {kL2, kBody},      {kR1, kL1},        {kR3, kL2},
                                    {kBody, kR3}};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].src, expected[i].src) << "position " << i;
    EXPECT_EQ(frames[i].dst, expected[i].dst) << "position " << i;
    // Each loser retries as soon as the bus is free, and loses once per earlier winner.
    EXPECT_EQ(frames[i].t_start, 2 * kMs + static_cast<Nanos>(i) * bus.frame_duration_ns());
    EXPECT_EQ(frames[i].attempts, i + 1);
  }
  EXPECT_EQ(bus.stats().arbitration_losses, 6u + 5 + 4 + 3 + 2 + 1);
}

TEST(BusArbitration, NoPreemptionOfAFrameInProgress) {
  BusModel bus;
  bus.submit_ns(kR3, 0, std::array{Message{kR2, 1, 1}});                 // lowest priority, alone
  bus.submit_ns(kBody, 1 * kUs, std::array{Message{kBroadcast, 1, 1}});  // highest, 1 us later
  bus.advance_to(0.01);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].src, kR3);
  EXPECT_EQ(frames[0].t_start, 0);
  EXPECT_EQ(frames[1].src, kBody);
  EXPECT_EQ(frames[1].t_start, frames[0].t_end);
  EXPECT_EQ(frames[1].attempts, 1);  // it never met R3 in arbitration
}

TEST(BusArbitration, EveryoneWaitingContendsAtTheFreeInstant) {
  BusModel bus;
  bus.submit_ns(kL1, 0, std::array{Message{kL2, 1, 1}});            // on the bus 0..470 us
  bus.submit_ns(kR3, 100 * kUs, std::array{Message{kR2, 1, 1}});    // waits, low priority
  bus.submit_ns(kR1, 400 * kUs, std::array{Message{kBody, 1, 1}});  // waits, high priority
  bus.advance_to(0.01);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].src, kR1);  // queued later but wins at 470 us
  EXPECT_EQ(frames[1].t_start, 470 * kUs);
  EXPECT_EQ(frames[2].src, kR3);
  EXPECT_EQ(frames[2].attempts, 2);
}

TEST(BusArbitration, FifoWithinOneNode) {
  BusModel bus;
  std::vector<Message> batch = {{kR3, 1, 1}, {kBroadcast, 2, 2}, {kBody, 3, 3}};
  bus.submit(kL2, 0.0, batch);
  bus.advance_to(0.01);
  const auto frames = bus_frames(bus);
  ASSERT_EQ(frames.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(frames[i].wire, i + 1);
}

}  // namespace
}  // namespace hannibal::bus
