// The same behaviour code, centralised or distributed: one network per host with the
// caller carrying transmit lists to the next tick gives the register trace of the whole
// robot built with CrossHostWires::next_tick.
#include <gtest/gtest.h>

#include "genghis_run.hpp"

using namespace genghis;

namespace {

const Types& types() {
  static const Types t = make_types();
  return t;
}

hb::Network build(const hb::BuildOptions& o) {
  hb::NetworkBuilder b;
  declare(b, types(), /*distributed=*/true);
  return b.build(o);
}

std::vector<hb::Network> build_per_host() {
  std::vector<hb::Network> nets;
  const auto whole = build({});
  for (const auto& h : whole.hosts()) nets.push_back(build({.hosts = {h}}));
  return nets;
}

}  // namespace

TEST(Partition, HostsAndBusPorts) {
  const auto whole = build({});
  EXPECT_EQ(whole.hosts(), (std::vector<std::string>{"body", "leg_L1", "leg_L2", "leg_L3", "leg_R1",
                                                     "leg_R2", "leg_R3"}));
  // crossing wires: walk.<leg>, alpha_balance.<leg> (body -> leg) and
  // <leg>/alpha_advance.inhibit (leg -> body's inhibitor)
  EXPECT_EQ(whole.bus_port_count(), 18U);
  ASSERT_TRUE(whole.find_bus_port("walk.L1"));
  EXPECT_EQ(whole.bus_port_name(*whole.find_bus_port("walk.L1")), "walk.L1");
  EXPECT_FALSE(whole.find_bus_port("L1/beta_pos.cmd"));
  const auto leg = build({.hosts = {"leg_L1"}});
  EXPECT_EQ(leg.afsm_count(), 5U);
  EXPECT_EQ(leg.find_bus_port("walk.L1"),
            whole.find_bus_port("walk.L1"));  // ids agree across builds
  EXPECT_EQ(leg.find_host("body"), whole.find_host("body"));
}

TEST(Partition, TransmitListAndInjection) {
  const auto body = build({.hosts = {"body"}});
  const auto leg = build({.hosts = {"leg_L1"}});
  auto bctx = body.make_context();
  auto lctx = leg.make_context();
  const std::vector<hb::SensorInput> enable{{body.sensor("walk_enable"), 1}};
  body.step(bctx, 0.01, {{}, enable});
  // the walk machine tells group A (L1, L3, R2) to lift; alpha balance writes to all six
  std::vector<hb::BusMessage> for_l1;
  const hb::HostId l1 = *body.find_host("leg_L1");
  for (const auto& m : bctx.transmit()) {
    EXPECT_EQ(m.src, *body.find_host("body"));
    if (m.dst == l1) for_l1.push_back(m);
  }
  EXPECT_EQ(bctx.transmit().size(), 9U);
  ASSERT_EQ(for_l1.size(), 2U);
  EXPECT_EQ(body.bus_port_name(for_l1[0].port), "alpha_balance.L1");
  EXPECT_EQ(for_l1[0].value, kBalanceStep);
  EXPECT_EQ(body.bus_port_name(for_l1[1].port), "walk.L1");
  // injected at the start of the leg's next tick, the lift happens within that tick
  leg.step(lctx, 0.01);
  EXPECT_EQ(lctx.value(leg.reg("L1/beta_motor")), kDown);
  const auto rep = leg.step(lctx, 0.01, {for_l1, {}});
  EXPECT_EQ(rep.counters.received_bus, 2U);
  EXPECT_EQ(lctx.value(leg.reg("L1/beta_motor")), kUp);
  EXPECT_EQ(lctx.value(leg.reg("L1/alpha_pos.delta")), kBalanceStep);
  // messages for another host or an unknown port are ignored and counted
  std::vector<hb::BusMessage> junk{{for_l1[0].port, 5, 0, *leg.find_host("leg_R2")},
                                   {9999, 1, 0, hb::kBroadcast}};
  const auto rep2 = leg.step(lctx, 0.01, {junk, {}});
  EXPECT_EQ(rep2.counters.ignored_bus, 2U);
  EXPECT_EQ(rep2.counters.received_bus, 0U);
}

TEST(Partition, DistributedEqualsCentralisedWithNextTickWires) {
  constexpr int kTicks = 400;
  const auto central = build({.cross_host = hb::CrossHostWires::next_tick});
  const auto per_host = build_per_host();
  ASSERT_EQ(per_host.size(), 7U);
  std::size_t total = 0;
  for (const auto& n : per_host) total += n.afsm_count();
  EXPECT_EQ(total, 32U);
  std::uint64_t bus = 0;
  const auto a = run_central(central, kTicks);
  const auto b = run_distributed(per_host, kTicks, &bus);
  EXPECT_GT(bus, 1000U);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.front().size(), b.front().size());  // every register is somewhere
  for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], b[k]) << "tick " << k + 1;
  // and the robot still walks: L1 lifts in both
  EXPECT_EQ(a[1].at("L1/beta_motor").first, kUp);
}

TEST(Partition, ImmediateCrossHostWiresDifferByOneTick) {
  // sanity check that the comparison above can fail: one processor delivers within the tick
  const auto immediate = build({});
  const auto next = build({.cross_host = hb::CrossHostWires::next_tick});
  const auto a = run_central(immediate, 5);
  const auto b = run_central(next, 5);
  EXPECT_EQ(a[0].at("L1/beta_motor").first, kUp);
  EXPECT_EQ(b[0].at("L1/beta_motor").first, kDown);
  EXPECT_EQ(b[1].at("L1/beta_motor").first, kUp);
  EXPECT_NE(a, b);
  EXPECT_FALSE(next.delayed_connections().empty());
}

TEST(Partition, BroadcastWire) {
  auto relay = hb::make_relay("relay");
  hb::NetworkBuilder b;
  b.sensor("speed", {.host = "body"});
  for (const char* h : {"a", "b", "c"}) {
    b.afsm(std::string(h) + "/osc", relay, {.host = h});
    b.connect("speed", std::string(h) + "/osc.in", {.broadcast = true});
  }
  const auto body = b.build({.hosts = {"body"}});
  auto ctx = body.make_context();
  body.step(ctx, 0.01, {{}, std::vector<hb::SensorInput>{{body.sensor("speed"), 6}}});
  ASSERT_EQ(ctx.transmit().size(), 1U);
  EXPECT_EQ(ctx.transmit()[0].dst, hb::kBroadcast);
  EXPECT_EQ(ctx.transmit()[0].value, 6);
  const auto c = b.build({.hosts = {"c"}});
  auto cctx = c.make_context();
  c.step(cctx, 0.01, {ctx.transmit(), {}});
  EXPECT_EQ(cctx.value(c.reg("c/osc.in")), 6);
  // a sensor of another host cannot be injected here
  const auto rep =
      c.step(cctx, 0.01, {{}, std::vector<hb::SensorInput>{{body.sensor("speed"), 1}}});
  EXPECT_EQ(rep.counters.ignored_sensors, 1U);
}
