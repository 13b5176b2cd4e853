// A host's controller and the bus frame status: only frames that carry data reach the
// network; a NACK (the bus handing an unacknowledged frame back to its sender) never does.
#include <map>
#include <string>
#include <string_view>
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

// Leg L3 walking on the body's traffic; with `nack_own`, every frame it sends comes back
// NACKed the next tick (the bus lost them all). Frames it sent, per bus port.
std::map<std::uint16_t, int> frames_by_port(const ctl::ControllerParams& p,
                                            const std::vector<std::vector<md::BusFrame>>& traffic,
                                            bool nack_own, std::uint64_t& resent) {
  ctl::LegNode leg(p, "L3");
  std::map<std::uint16_t, int> sent;
  std::vector<md::BusFrame> lost;
  for (std::size_t k = 0; k < traffic.size(); ++k) {
    std::vector<md::BusFrame> in = traffic[k];
    for (md::BusFrame& f : in) f.status = md::FrameStatus::delivered;
    in.insert(in.end(), lost.begin(), lost.end());
    leg.step(static_cast<double>(k) * p.tick_s, kStanding, in);
    lost.clear();
    for (md::BusFrame f : leg.transmit()) {
      ++sent[f.wire];
      f.status = md::FrameStatus::nacked;
      if (nack_own) lost.push_back(f);
    }
  }
  resent = leg.resent();
  return sent;
}

// A heartbeat the bus lost is sent again (the peer watch counts heartbeats), at most
// kMaxResends times, and so are the coupling agent's re-phasings (once per activation); the
// other wires this flat run uses carry values the next message supersedes, and are not (the
// holds, which it does not send, are: NodeBus.ALostHoldIsSentAgain).
TEST(NodeBus, ALostHeartbeatIsSentAgainTheOthersAreNot) {
  const ctl::ControllerParams p;
  const auto traffic = body_traffic(p, 600);
  std::uint64_t resent_clean = 0;
  std::uint64_t resent = 0;
  const auto clean = frames_by_port(p, traffic, false, resent_clean);
  const auto lossy = frames_by_port(p, traffic, true, resent);
  const ctl::LegNode probe(p, "L3");
  const auto heartbeat = probe.network().find_bus_port("L3.failure_recognition.heartbeat");
  ASSERT_TRUE(heartbeat.has_value());
  EXPECT_TRUE(probe.network().resends_unacknowledged(*heartbeat));
  ASSERT_GT(clean.count(*heartbeat), 0U) << "no heartbeat in 6 s";
  const int beats = clean.at(*heartbeat);
  EXPECT_EQ(resent_clean, 0U);
  EXPECT_EQ(lossy.at(*heartbeat), beats * (1 + ctl::kMaxResends));
  std::uint64_t coupling = 0;
  for (const auto& [port, count] : clean) {
    if (port == *heartbeat) continue;
    const std::string& name = probe.network().bus_port_name(port);
    const bool rephasing = name.starts_with("L3.coupling_agent.");
    EXPECT_EQ(probe.network().resends_unacknowledged(port), rephasing) << name;
    EXPECT_EQ(lossy.at(port), count * (rephasing ? 1 + ctl::kMaxResends : 1)) << name;
    if (rephasing) coupling += static_cast<std::uint64_t>(count);
  }
  EXPECT_GT(coupling, 0U) << "L3 re-phased nobody";
  EXPECT_EQ(resent, (static_cast<std::uint64_t>(beats) + coupling) * ctl::kMaxResends);
}

// A hold the bus lost is sent again, like the heartbeats and the re-phasing (the flat run
// above sends none): the step agent's and the searching find-foothold agent's. Stamped with
// its boundary (hold_stamp), a copy that arrives after it undoes the advance. Before, a
// lost hold split the gait (experiments/loss_rough.yaml: the course failed from 30 % loss).
TEST(NodeBus, ALostHoldIsSentAgain) {
  const ctl::ControllerParams p;
  for (std::string_view leg : ctl::kLegHosts) {
    const ctl::LegNode node(p, std::string(leg));
    for (const char* agent : {".step.hold", ".find_foothold.hold"}) {
      const std::string name = std::string(leg) + agent;
      const auto port = node.network().find_bus_port(name);
      ASSERT_TRUE(port.has_value()) << name << " crosses the bus";
      EXPECT_TRUE(node.network().resends_unacknowledged(*port)) << name;
    }
  }
}

// Only the message a wire sent last is resent: a NACK of a message the host never sent on
// it (an older one that waited on the bus, or a forged one) puts nothing on the bus.
TEST(NodeBus, OnlyTheLastMessageSentOnAWireIsResent) {
  const ctl::ControllerParams p;
  const auto traffic = body_traffic(p, 600);
  ctl::LegNode leg(p, "L3");
  const auto port = leg.network().find_bus_port("L3.failure_recognition.heartbeat");
  ASSERT_TRUE(port.has_value());
  const auto nack = [&](std::uint16_t value) {
    return md::BusFrame{leg.node(), md::kBroadcastNode, *port, value, md::FrameStatus::nacked};
  };
  const auto heartbeats_sent = [&] {
    int n = 0;
    for (const md::BusFrame& f : leg.transmit()) n += f.wire == *port ? 1 : 0;
    return n;
  };
  std::size_t k = 0;
  const auto step = [&](std::vector<md::BusFrame> extra) {
    std::vector<md::BusFrame> in = traffic[k];
    for (md::BusFrame& f : in) f.status = md::FrameStatus::delivered;
    in.insert(in.end(), extra.begin(), extra.end());
    leg.step(static_cast<double>(k) * p.tick_s, kStanding, in);
    ++k;
  };
  step({nack(1)});  // before any heartbeat of its own
  EXPECT_EQ(heartbeats_sent(), 0);
  std::uint16_t sent = 0;
  while (k < traffic.size() && heartbeats_sent() == 0) step({});
  ASSERT_LT(k, traffic.size()) << "no heartbeat in 6 s";
  for (const md::BusFrame& f : leg.transmit())
    if (f.wire == *port) sent = f.value;
  step({nack(static_cast<std::uint16_t>(sent + 1))});  // not the value it sent
  EXPECT_EQ(heartbeats_sent(), 0);
  step({nack(sent)});
  EXPECT_EQ(heartbeats_sent(), 1);
  EXPECT_EQ(leg.resent(), 1U);
}

// The start of a gait is one M broadcast and one activation, sent once: when the bus
// loses them, the body sends them again (kMaxResends times at most), the same values.
TEST(NodeBus, ALostGaitStartIsSentAgain) {
  const ctl::ControllerParams p;
  ctl::BodyNode body(p);
  const auto m_port = body.network().find_bus_port("body.speed.M");
  const auto activation = body.network().find_bus_port("body.activate_phasing.activate_L3");
  ASSERT_TRUE(m_port.has_value());
  ASSERT_TRUE(activation.has_value());
  std::vector<md::BusFrame> lost;
  std::map<std::uint16_t, std::vector<std::uint16_t>> sent;  // port -> values, in order
  for (int k = 0; k < 200; ++k) {
    body.step(k * p.tick_s, {0.0, 0.0},
              {k == 0 ? std::optional<int>(4) : std::nullopt, std::nullopt, std::nullopt}, lost);
    lost.clear();
    for (md::BusFrame f : body.transmit()) {
      sent[f.wire].push_back(f.value);
      f.status = md::FrameStatus::nacked;
      lost.push_back(f);
    }
  }
  for (const std::uint16_t port : {*m_port, *activation}) {
    ASSERT_EQ(sent[port].size(), 1U + ctl::kMaxResends) << body.network().bus_port_name(port);
    for (const std::uint16_t v : sent[port])
      EXPECT_EQ(v, sent[port].front()) << body.network().bus_port_name(port);
  }
  EXPECT_EQ(sent[*m_port].front(), 4);
}

// A fault on a wire governs every message on it from its onset: a heartbeat sent before a
// cut, and lost, is not sent again past the cut (the same host without the cut resends
// it); one sent under a fault that still lets messages through (noise) is resent.
TEST(NodeBus, AMessageLostBeforeItsWireIsCutIsNotResent) {
  const ctl::ControllerParams p;
  const auto traffic = body_traffic(p, 600);
  struct Rig {
    ctl::LegNode leg;
    std::uint16_t port;
    std::size_t k = 0;
    std::optional<md::BusFrame> heartbeat() const {
      for (const md::BusFrame& f : leg.transmit())
        if (f.wire == port) return f;
      return std::nullopt;
    }
  };
  const auto step = [&](Rig& r, std::vector<md::BusFrame> extra) {
    std::vector<md::BusFrame> in = traffic[r.k];
    for (md::BusFrame& f : in) f.status = md::FrameStatus::delivered;
    in.insert(in.end(), extra.begin(), extra.end());
    r.leg.step(static_cast<double>(r.k) * p.tick_s, kStanding, in);
    ++r.k;
  };
  const auto fault = [&](const Rig& r, hannibal::scenario::WireFaultKind kind) {
    hannibal::scenario::Fault f;
    f.t = static_cast<double>(r.k) * p.tick_s;
    f.action = hannibal::scenario::FaultAction::wire;
    f.target = "L3.failure_recognition.heartbeat";
    f.wire_kind = kind;
    f.value = kind == hannibal::scenario::WireFaultKind::noise ? 1.0 : 0.0;
    return f;
  };
  const auto until_heartbeat = [&](Rig& r) {
    while (r.k < traffic.size() && !r.heartbeat()) step(r, {});
    return r.k < traffic.size();
  };
  const ctl::LegNode fresh(p, "L3");
  const auto port = fresh.network().find_bus_port("L3.failure_recognition.heartbeat");
  ASSERT_TRUE(port.has_value());

  Rig cut{fresh, *port};
  ASSERT_TRUE(until_heartbeat(cut)) << "no heartbeat in 6 s";
  md::BusFrame lost = *cut.heartbeat();
  lost.status = md::FrameStatus::nacked;
  Rig control = cut;  // the same host, the same NACK, no fault
  step(control, {lost});
  EXPECT_TRUE(control.heartbeat().has_value()) << "the control: a lost heartbeat is resent";
  EXPECT_EQ(control.leg.resent(), 1U);
  ASSERT_TRUE(cut.leg.add_wire_fault(fault(cut, hannibal::scenario::WireFaultKind::cut)));
  step(cut, {lost});
  EXPECT_FALSE(cut.heartbeat().has_value()) << "resent past the cut";
  EXPECT_EQ(cut.leg.resent(), 0U);

  Rig noisy{fresh, *port};
  ASSERT_TRUE(noisy.leg.add_wire_fault(fault(noisy, hannibal::scenario::WireFaultKind::noise)));
  ASSERT_TRUE(until_heartbeat(noisy)) << "no heartbeat in 6 s under noise";
  lost = *noisy.heartbeat();
  lost.status = md::FrameStatus::nacked;
  step(noisy, {lost});
  EXPECT_TRUE(noisy.heartbeat().has_value()) << "a heartbeat sent under noise is resent";
  EXPECT_EQ(noisy.leg.resent(), 1U);
}

TEST(NodeBus, CorruptedAndDuplicateFramesAreStillData) {
  EXPECT_TRUE(md::carries_data(md::FrameStatus::corrupted));
  EXPECT_TRUE(md::carries_data(md::FrameStatus::duplicate));
  EXPECT_FALSE(md::carries_data(md::FrameStatus::nacked));
  EXPECT_FALSE(md::carries_data(md::FrameStatus::lost));
}

}  // namespace
