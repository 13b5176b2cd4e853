// Determinism, context copy/compare/text, declaration-order independence, introspection,
// DOT export and the message trace.
#include <gtest/gtest.h>

#include "bench_network.hpp"
#include "genghis_run.hpp"

using namespace genghis;

namespace {

const Types& types() {
  static const Types t = make_types();
  return t;
}

hb::Network build(bool reverse = false, const hb::BuildOptions& o = {}) {
  hb::NetworkBuilder b;
  declare(b, types(), /*distributed=*/false, reverse);
  return b.build(o);
}

/// Steps the Genghis network `ticks` times from `ctx` with the plant.
void drive(const hb::Network& net, hb::Context& ctx, Plant& plant, int ticks) {
  for (int i = 0; i < ticks; ++i) {
    const auto in = sensor_inputs(net, plant, ctx.tick() + 1);
    net.step(ctx, 0.01, {{}, in});
    std::map<std::string, hb::Value> cmd;
    for (const auto& leg : kLegs) cmd[leg] = ctx.value(net.reg(leg + "/beta_motor"));
    plant.update(cmd);
  }
}

}  // namespace

TEST(Determinism, SameInputsSameContexts) {
  const auto net = build();
  auto c1 = net.make_context();
  auto c2 = net.make_context();
  Plant p1, p2;
  EXPECT_EQ(c1, c2);
  for (int k = 0; k < 300; ++k) {
    drive(net, c1, p1, 1);
    drive(net, c2, p2, 1);
    ASSERT_EQ(c1, c2) << "tick " << k + 1;
  }
  // a copy taken mid-run continues identically; a perturbed one does not
  auto fork = c1;
  Plant pf = p1;
  drive(net, c1, p1, 150);
  drive(net, fork, pf, 150);
  EXPECT_EQ(c1, fork);
  net.step(fork, 0.01, {{}, std::vector<hb::SensorInput>{{net.sensor("walk_enable"), 0}}});
  net.step(c1, 0.01);
  EXPECT_NE(c1, fork);
}

TEST(Determinism, DeclarationOrderDoesNotMatter) {
  const auto fwd = build(false);
  const auto rev = build(true);
  EXPECT_EQ(fwd.schedule(), rev.schedule());
  EXPECT_EQ(fwd.register_names(), rev.register_names());
  EXPECT_EQ(fwd.to_dot(), rev.to_dot());
  auto a = fwd.make_context();
  auto b = rev.make_context();
  Plant pa, pb;
  drive(fwd, a, pa, 250);
  drive(rev, b, pb, 250);
  EXPECT_EQ(fwd.to_text(a), rev.to_text(b));
  EXPECT_EQ(a, b);  // same layout, same state
}

TEST(ContextText, RoundTrip) {
  const auto net = build();
  auto ctx = net.make_context();
  Plant plant;
  drive(net, ctx, plant, 137);  // mid-cycle: timers running, suppressors and inhibitors active
  const std::string text = net.to_text(ctx);
  EXPECT_NE(text.find("sup L1/S_lift "), std::string::npos);
  EXPECT_NE(text.find("timer walk.stage "), std::string::npos);
  EXPECT_NE(text.find("afsm walk walking 1"), std::string::npos);
  auto back = net.context_from_text(text);
  EXPECT_EQ(back, ctx);
  EXPECT_EQ(net.to_text(back), text);
  Plant p2 = plant;
  drive(net, ctx, plant, 200);
  drive(net, back, p2, 200);
  EXPECT_EQ(back, ctx);
  EXPECT_THROW((void)net.context_from_text("hannibal-behavior-context 1\nreg nope 1 2\n"),
               hb::ContextParseError);
  EXPECT_THROW((void)net.context_from_text("reg L1/beta_motor 1 2\n"), hb::ContextParseError);
}

TEST(Introspection, CountsAndActiveBehaviours) {
  hb::NetworkBuilder b;
  auto relay = hb::make_relay("relay");
  b.behavior("walking", {.layer = "0-walk"});
  b.behavior("avoid", {.layer = "1-rough", .activation = {.threshold = 5}});
  b.afsm("w1", relay, {.behavior = "walking"}).afsm("w2", relay, {.behavior = "walking"});
  b.afsm("a1", relay, {.behavior = "avoid"}).afsm("free", relay, {.layer = "0-walk"});
  b.sensor("bump").connect("bump", "avoid");
  const auto net = b.build();
  EXPECT_EQ(net.afsm_count(), 4U);
  EXPECT_EQ(net.afsm_count_by_behavior(),
            (std::map<std::string, std::size_t>{{"", 1}, {"avoid", 1}, {"walking", 2}}));
  EXPECT_EQ(net.afsm_count_by_layer(),
            (std::map<std::string, std::size_t>{{"0-walk", 3}, {"1-rough", 1}}));
  auto ctx = net.make_context();
  net.step(ctx, 0.01);
  EXPECT_EQ(net.active_behaviors(ctx), (std::vector<std::string>{"walking"}));
  net.step(ctx, 0.01, {{}, std::vector<hb::SensorInput>{{net.sensor("bump"), 5}}});
  EXPECT_EQ(net.active_behaviors(ctx), (std::vector<std::string>{"avoid", "walking"}));
}

TEST(Introspection, DotDrawsSuppressorsAndInhibitorsAsCircledNodes) {
  const auto net = build();
  const std::string dot = net.to_dot();
  EXPECT_EQ(dot.rfind("digraph hannibal {", 0), 0U);
  EXPECT_NE(dot.find("\"S:L1/S_lift\" [shape=circle, fixedsize=true, width=0.3, label=\"S\""),
            std::string::npos)
      << dot;
  EXPECT_NE(dot.find("\"I:L1/I_balance\" [shape=circle, fixedsize=true, width=0.3, label=\"I\""),
            std::string::npos);
  // the suppressing wire ends at S, S feeds beta_pos, and leg_down's wire enters S
  EXPECT_NE(dot.find("\"S:L1/S_lift\" -> \"afsm:L1/beta_pos\""), std::string::npos);
  EXPECT_NE(dot.find("\"afsm:L1/up_leg_trigger\" -> \"S:L1/S_lift\""), std::string::npos);
  EXPECT_NE(dot.find("\"afsm:L1/leg_down\" -> \"S:L1/S_lift\""), std::string::npos);
  // the inhibitor sits on alpha_balance's L1 output, before the wire to alpha_pos
  EXPECT_NE(dot.find("\"afsm:alpha_balance\" -> \"I:L1/I_balance\""), std::string::npos);
  EXPECT_NE(dot.find("\"I:L1/I_balance\" -> \"afsm:L1/alpha_pos\""), std::string::npos);
  EXPECT_NE(dot.find("subgraph \"cluster_beh:L1\""), std::string::npos);
  std::size_t s_nodes = 0;
  for (std::size_t p = dot.find("label=\"S\""); p != std::string::npos;
       p = dot.find("label=\"S\"", p + 1))
    ++s_nodes;
  EXPECT_EQ(s_nodes, 6U);
  // distributed builds draw bus wires
  hb::NetworkBuilder b;
  declare(b, types(), /*distributed=*/true);
  const auto leg = b.build({.hosts = {"leg_L1"}});
  const std::string ldot = leg.to_dot();
  EXPECT_NE(ldot.find("color=blue"), std::string::npos);
  EXPECT_NE(ldot.find("\"remote:walk.L1\""), std::string::npos);
}

TEST(Introspection, TraceIsOffByDefaultAndARingBuffer) {
  const auto net = build();
  auto off = net.make_context();
  Plant p;
  drive(net, off, p, 10);
  EXPECT_TRUE(off.trace().empty());

  auto on = net.make_context({.trace_capacity = 16});
  Plant p2;
  drive(net, on, p2, 1);
  const auto ev = on.trace();
  ASSERT_EQ(ev.size(), 16U);
  EXPECT_GT(on.trace_dropped(), 0U);
  for (const auto& e : ev) EXPECT_EQ(e.tick, 1U);
  const std::string text = net.format_trace(on);
  EXPECT_NE(text.find("tick 1 delivered"), std::string::npos) << text;
  // tracing does not change behaviour
  auto plain = net.make_context();
  Plant p4;
  drive(net, plain, p4, 1);
  EXPECT_EQ(plain, on);
  on.clear_trace();
  EXPECT_TRUE(on.trace().empty());
}

TEST(Introspection, TraceShowsSuppressionAndInhibition) {
  const auto net = build();
  auto ctx = net.make_context({.trace_capacity = 4096});
  Plant p;
  drive(net, ctx, p, 3);
  const std::string text = net.format_trace(ctx);
  EXPECT_NE(text.find("tick 2 suppressed L1/leg_down.down -> L1/beta_pos.pos = 0"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("tick 2 inhibited alpha_balance.L1 -> I L1/I_balance = -1"),
            std::string::npos)
      << text;
}

TEST(Scale, PrefetchingTickGivesTheSameResults) {
  const auto types = benchnet::make_types();
  hb::NetworkBuilder b;
  benchnet::declare(b, types, 400);
  const auto plain = b.build({.prefetch = hb::Prefetch::never});
  const auto fetch = b.build({.prefetch = hb::Prefetch::always});
  const auto inputs = benchnet::make_inputs(plain, 400);
  auto c1 = plain.make_context();
  auto c2 = fetch.make_context();
  for (int k = 0; k < 150; ++k) {
    const auto& in = inputs[static_cast<std::size_t>(k % benchnet::kTriggerEvery)];
    const auto r1 = plain.step(c1, 0.01, {{}, in});
    const auto r2 = fetch.step(c2, 0.01, {{}, in});
    ASSERT_EQ(r1.counters, r2.counters) << "tick " << k + 1;
  }
  EXPECT_EQ(c1, c2);
  EXPECT_EQ(plain.to_text(c1), fetch.to_text(c2));
  // and with Genghis, which has every-tick AFSMs and behaviours
  hb::NetworkBuilder g;
  declare(g, ::types(), false);
  const auto gp = g.build({.prefetch = hb::Prefetch::never});
  const auto gf = g.build({.prefetch = hb::Prefetch::always});
  EXPECT_EQ(run_central(gp, 300), run_central(gf, 300));
}

TEST(Scale, BenchNetworkBuildsAndRuns) {
  const auto types = benchnet::make_types();
  hb::NetworkBuilder b;
  benchnet::declare(b, types, 300);
  const auto net = b.build();
  EXPECT_EQ(net.afsm_count(), 1500U);
  EXPECT_EQ(net.delayed_connections().size(), 300U);  // one per unit loop
  const auto inputs = benchnet::make_inputs(net, 300);
  auto ctx = net.make_context();
  std::uint64_t received = 0;
  for (int k = 0; k < 200; ++k) {
    const auto rep =
        net.step(ctx, 0.01, {{}, inputs[static_cast<std::size_t>(k % benchnet::kTriggerEvery)]});
    received += rep.counters.messages;
  }
  EXPECT_EQ(ctx.totals().faults, 0U);
  EXPECT_GT(ctx.totals().suppressed + ctx.totals().inhibited, 0U);
  // about a tenth of the AFSMs receive a message per tick
  const double per_tick = static_cast<double>(received) / 200.0 / 1500.0;
  EXPECT_GT(per_tick, 0.08);
  EXPECT_LT(per_tick, 0.16);
}
