// Node identity (model/node.hpp): one id scheme, names, process names and I²C addresses.
#include <gtest/gtest.h>

#include "hannibal/model/node.hpp"

namespace {

namespace md = hannibal::model;

TEST(NodeIdentity, IdsFollowTheLegOrder) {
  EXPECT_EQ(md::kBodyNode, 0);
  EXPECT_EQ(md::node_of(md::Leg::L1), 1);
  EXPECT_EQ(md::node_of(md::Leg::R3), 6);
  for (int leg = 0; leg < md::kNumLegs; ++leg) {
    EXPECT_EQ(md::leg_index(md::leg_node(leg)), leg);
    EXPECT_EQ(md::node_name(md::leg_node(leg)), md::kLegNames[static_cast<std::size_t>(leg)]);
  }
  EXPECT_FALSE(md::leg_index(md::kBodyNode));
  EXPECT_FALSE(md::leg_index(7));
}

TEST(NodeIdentity, NamesAndProcessNames) {
  EXPECT_EQ(md::node_name(md::kBodyNode), "body");
  EXPECT_EQ(md::node_name(md::kBroadcastNode), "all");
  EXPECT_EQ(md::node_name(9), "");
  EXPECT_EQ(md::process_name(md::kBodyNode), "body");
  EXPECT_EQ(md::process_name(2), "leg_L2");
  EXPECT_EQ(md::process_name(200), "");
  for (std::size_t n = 0; n < md::kNodeCount; ++n) {
    const auto id = static_cast<md::NodeId>(n);
    EXPECT_EQ(md::node_from_name(md::node_name(id)), id);
    EXPECT_EQ(md::node_from_name(md::process_name(id)), id);
  }
  EXPECT_EQ(md::node_from_name("all"), md::kBroadcastNode);
  EXPECT_FALSE(md::node_from_name("leg_body"));
  EXPECT_FALSE(md::node_from_name("physics"));
  EXPECT_FALSE(md::node_from_name(""));
}

TEST(NodeIdentity, BusAddresses) {
  EXPECT_EQ(md::bus_address(md::kBroadcastNode), 0x00);
  EXPECT_EQ(md::bus_address(md::kBodyNode), 0x10);
  EXPECT_EQ(md::bus_address(6), 0x16);
  EXPECT_EQ(md::bus_address(7), md::kUnusedAddress);
  for (std::size_t n = 0; n < md::kNodeCount; ++n) {
    EXPECT_EQ(md::node_at_address(md::bus_address(static_cast<md::NodeId>(n))), n);
  }
  EXPECT_FALSE(md::node_at_address(0x00));
  EXPECT_FALSE(md::node_at_address(0x17));
}

}  // namespace
