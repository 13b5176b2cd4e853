// A host's controller and the bus frame status: only frames that carry data reach the
// network; a NACK (the bus handing an unacknowledged frame back to its sender) never does.
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/controller/node.hpp"

namespace {

namespace ctl = hannibal::controller;
namespace md = hannibal::model;

// Standing leg sensors: the foot loaded, joints at rest.
const ctl::LegReadings kStanding{0.0, 0.0, 0.0, 4.5, 0.0, 0.0005};

// The body's frames while it starts a tripod gait (M = 4), as the bus would deliver them to
// every leg, over `ticks` ticks.
std::vector<std::vector<md::BusFrame>> body_traffic(const ctl::ControllerParams& p, int ticks) {
  ctl::BodyNode body(p);
  std::vector<std::vector<md::BusFrame>> out;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * p.tick_s;
    body.step(t, {0.0, 0.0},
              {k == 0 ? std::optional<int>(4) : std::nullopt, std::nullopt, std::nullopt}, {});
    std::vector<md::BusFrame> frames(body.transmit().begin(), body.transmit().end());
    out.push_back(frames);
  }
  return out;
}

// Runs leg L3 (the leg the activate-phasing agent starts from) on `traffic`, every frame
// given `status`; returns how many ticks its oscillator was running.
int ticks_running(const ctl::ControllerParams& p,
                  const std::vector<std::vector<md::BusFrame>>& traffic, md::FrameStatus status,
                  std::uint64_t& nacks) {
  ctl::LegNode leg(p, "L3");
  int running = 0;
  for (std::size_t k = 0; k < traffic.size(); ++k) {
    std::vector<md::BusFrame> in = traffic[k];
    for (md::BusFrame& f : in) f.status = status;
    const ctl::LegCommandOut out = leg.step(static_cast<double>(k) * p.tick_s, kStanding, in);
    running += out.clock != 0 ? 1 : 0;
  }
  nacks = leg.nacks();
  return running;
}

TEST(NodeBus, BodyBroadcastsWhenAGaitStarts) {
  const ctl::ControllerParams p;
  std::size_t frames = 0;
  for (const auto& tick : body_traffic(p, 200)) frames += tick.size();
  EXPECT_GT(frames, 0U);
}

TEST(NodeBus, DeliveredFramesDriveTheLeg) {
  const ctl::ControllerParams p;
  std::uint64_t nacks = 0;
  EXPECT_GT(ticks_running(p, body_traffic(p, 300), md::FrameStatus::delivered, nacks), 0);
  EXPECT_EQ(nacks, 0U);
}

TEST(NodeBus, NackedFramesAreNotDeliveredAsData) {
  const ctl::ControllerParams p;
  const auto traffic = body_traffic(p, 300);
  std::size_t sent = 0;
  for (const auto& tick : traffic) sent += tick.size();
  std::uint64_t nacks = 0;
  EXPECT_EQ(ticks_running(p, traffic, md::FrameStatus::nacked, nacks), 0);
  EXPECT_EQ(nacks, sent);
}

TEST(NodeBus, CorruptedAndDuplicateFramesAreStillData) {
  EXPECT_TRUE(md::carries_data(md::FrameStatus::corrupted));
  EXPECT_TRUE(md::carries_data(md::FrameStatus::duplicate));
  EXPECT_FALSE(md::carries_data(md::FrameStatus::nacked));
  EXPECT_FALSE(md::carries_data(md::FrameStatus::lost));
}

}  // namespace
