// Faults on wires (Network::set_wire_fault): cut, stuck, noise, delay and clear on a small
// network, on every destination of the wire (local, suppressor, bus), and the rules of the
// fault table.
#include <algorithm>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/behavior/behavior.hpp"

namespace hb = hannibal::behavior;

namespace {

constexpr double kDt = 0.01;

// src forwards its sensor `go` on `out` when it gets one; a relay copies `in` to its
// actuator. src.out reaches relay `a` directly and relay `b` on another host.
struct Net {
  hb::Network net;
  hb::WireId wire;
};

hb::NetworkBuilder describe() {
  auto src = std::make_shared<hb::AfsmType>("src");
  const auto go = src->input("go");
  const auto out = src->output("out");
  src->whenever(hb::When::received(go), [=](hb::Api& a) { a.output(out, a.read(go)); });
  auto relay = std::make_shared<hb::AfsmType>("relay");
  const auto in = relay->input("in");
  const auto cmd = relay->output("cmd");
  relay->whenever(hb::When::received(in), [=](hb::Api& a) { a.output(cmd, a.read(in)); });

  hb::NetworkBuilder b;
  b.afsm("h1.src", src, {.host = "h1"});
  b.afsm("h1.a", relay, {.host = "h1"});
  b.afsm("h2.b", relay, {.host = "h2"});
  b.sensor("go", {.host = "h1"});
  b.actuator("act_a", {.host = "h1"}).actuator("act_b", {.host = "h2"});
  b.connect("go", "h1.src.go");
  b.connect("h1.src.out", {"h1.a.in", "h2.b.in"});
  b.connect("h1.a.cmd", "act_a").connect("h2.b.cmd", "act_b");
  return b;
}

Net centralised() {
  Net n{describe().build(), {}};
  n.wire = n.net.find_wire("h1.src.out").value();
  return n;
}

// One tick; `go` is sent when given. Returns act_a if it received a message this tick.
std::optional<hb::Value> tick(const hb::Network& net, hb::Context& ctx,
                              std::optional<hb::Value> go) {
  std::vector<hb::SensorInput> in;
  if (go) in.push_back({net.sensor("go"), *go});
  net.step(ctx, kDt, {.bus = {}, .sensors = in});
  const auto r = net.reg("act_a");
  return ctx.received(r) ? std::optional<hb::Value>(ctx.value(r)) : std::nullopt;
}

}  // namespace

TEST(WireFault, WithoutFaultMessagesPass) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  EXPECT_EQ(tick(n.net, ctx, 5), std::optional<hb::Value>(5));
  EXPECT_EQ(tick(n.net, ctx, std::nullopt), std::nullopt);
  EXPECT_EQ(ctx.value(n.net.reg("act_b")), 5);
}

TEST(WireFault, CutLosesEveryMessageUntilCleared) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  EXPECT_EQ(tick(n.net, ctx, 1), std::optional<hb::Value>(1));
  ASSERT_EQ(n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::cut}),
            hb::Network::WireFaultResult::applied);
  EXPECT_EQ(ctx.wire_fault_count(), 1U);
  for (hb::Value v = 2; v < 10; ++v) EXPECT_EQ(tick(n.net, ctx, v), std::nullopt);
  EXPECT_EQ(ctx.value(n.net.reg("act_b")), 1) << "the cut is on every destination";
  EXPECT_TRUE(n.net.clear_wire_fault(ctx, n.wire));
  EXPECT_FALSE(n.net.clear_wire_fault(ctx, n.wire));
  EXPECT_EQ(ctx.wire_fault_count(), 0U);
  EXPECT_EQ(tick(n.net, ctx, 11), std::optional<hb::Value>(11));
}

TEST(WireFault, StuckCarriesTheValueEveryTickWhateverTheSource) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  ASSERT_EQ(n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::stuck, .value = -300}),
            hb::Network::WireFaultResult::applied);
  EXPECT_EQ(tick(n.net, ctx, std::nullopt), std::optional<hb::Value>(-300));
  EXPECT_EQ(tick(n.net, ctx, 7), std::optional<hb::Value>(-300));
  EXPECT_EQ(tick(n.net, ctx, std::nullopt), std::optional<hb::Value>(-300));
  EXPECT_EQ(ctx.value(n.net.reg("act_b")), -300);
  n.net.clear_wire_fault(ctx, n.wire);
  EXPECT_EQ(tick(n.net, ctx, std::nullopt), std::nullopt);
  EXPECT_EQ(tick(n.net, ctx, 8), std::optional<hb::Value>(8));
}

TEST(WireFault, NoiseIsBoundedDeterministicAndSeeded) {
  const Net n = centralised();
  auto run = [&](std::uint64_t seed) {
    auto ctx = n.net.make_context();
    n.net.set_wire_fault(ctx, n.wire,
                         {.kind = hb::WireFaultKind::noise, .value = 20, .seed = seed});
    std::vector<hb::Value> got;
    got.reserve(200);
    for (int k = 0; k < 200; ++k) got.push_back(tick(n.net, ctx, 1000).value_or(-1));
    return got;
  };
  const auto a = run(1);
  EXPECT_EQ(a, run(1));
  EXPECT_NE(a, run(2));
  std::set<hb::Value> seen(a.begin(), a.end());
  EXPECT_GT(seen.size(), 30U) << "spread over [-20, 20]";
  for (const hb::Value v : a) {
    EXPECT_GE(v, 980);
    EXPECT_LE(v, 1020);
  }
  EXPECT_EQ(*std::min_element(a.begin(), a.end()), 980);
  EXPECT_EQ(*std::max_element(a.begin(), a.end()), 1020);
  // saturating at the ends of the 16-bit range
  auto ctx = n.net.make_context();
  n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::noise, .value = 32767});
  for (int k = 0; k < 50; ++k) {
    const auto v = tick(n.net, ctx, 32767);
    ASSERT_TRUE(v.has_value());
  }
}

TEST(WireFault, DelayDeliversEachMessageThatManyTicksLater) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  constexpr std::uint16_t kDelay = 3;
  ASSERT_EQ(
      n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::delay, .delay_ticks = kDelay}),
      hb::Network::WireFaultResult::applied);
  // sent at ticks 1, 2 and 5; each arrives kDelay ticks later, and only then
  const std::vector<std::optional<hb::Value>> sent = {10,           20,           std::nullopt,
                                                      std::nullopt, 50,           std::nullopt,
                                                      std::nullopt, std::nullopt, std::nullopt};
  std::vector<std::optional<hb::Value>> got;
  got.reserve(sent.size());
  for (const auto& s : sent) got.push_back(tick(n.net, ctx, s));
  const std::vector<std::optional<hb::Value>> expected = {std::nullopt, std::nullopt, std::nullopt,
                                                          10,           20,           std::nullopt,
                                                          std::nullopt, 50,           std::nullopt};
  EXPECT_EQ(got, expected);
  EXPECT_EQ(ctx.value(n.net.reg("act_b")), 50);
  // clearing drops what the delay still holds
  tick(n.net, ctx, 60);
  n.net.clear_wire_fault(ctx, n.wire);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(tick(n.net, ctx, std::nullopt), std::nullopt);
}

TEST(WireFault, ReplacingAFaultKeepsOneSlot) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::cut});
  n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::stuck, .value = 4});
  EXPECT_EQ(ctx.wire_fault_count(), 1U);
  EXPECT_EQ(tick(n.net, ctx, 9), std::optional<hb::Value>(4));
}

TEST(WireFault, RefusesBadValuesAndAFullTable) {
  const Net n = centralised();
  auto ctx = n.net.make_context();
  using R = hb::Network::WireFaultResult;
  EXPECT_EQ(n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::noise, .value = 0}),
            R::invalid);
  EXPECT_EQ(n.net.set_wire_fault(ctx, n.wire, {.kind = hb::WireFaultKind::delay}), R::invalid);
  EXPECT_EQ(n.net.set_wire_fault(
                ctx, n.wire,
                {.kind = hb::WireFaultKind::delay, .delay_ticks = hb::kMaxWireDelayTicks + 1}),
            R::invalid);
  EXPECT_EQ(n.net.set_wire_fault(ctx, hb::WireId{12345}, {}), R::invalid);
  EXPECT_EQ(ctx.wire_fault_count(), 0U);
  EXPECT_FALSE(n.net.find_wire("h1.src.nothing").has_value());

  // a bigger network: kMaxWireFaults wires at once, not one more
  auto relay = std::make_shared<hb::AfsmType>("relay");
  const auto in = relay->input("in");
  const auto cmd = relay->output("cmd");
  relay->whenever(hb::When::received(in), [=](hb::Api& a) { a.output(cmd, a.read(in)); });
  hb::NetworkBuilder b;
  b.sensor("s");
  std::string prev = "s";
  for (std::size_t i = 0; i <= hb::kMaxWireFaults; ++i) {
    const std::string name = "r" + std::to_string(i);
    b.afsm(name, relay);
    b.connect(prev, name + ".in");
    prev = name + ".cmd";
  }
  b.actuator("end");
  b.connect(prev, "end");
  const auto big = b.build();
  auto bctx = big.make_context();
  for (std::size_t i = 0; i < hb::kMaxWireFaults; ++i) {
    EXPECT_EQ(big.set_wire_fault(bctx, big.find_wire("r" + std::to_string(i) + ".cmd").value(),
                                 {.kind = hb::WireFaultKind::cut}),
              R::applied);
  }
  EXPECT_EQ(big.set_wire_fault(bctx, big.find_wire("s").value(), {.kind = hb::WireFaultKind::cut}),
            R::full);
}

TEST(WireFault, AppliedWhereTheSourceRunsAndCarriedOverTheBus) {
  const auto b = describe();
  const auto h1 = b.build({.hosts = {"h1"}});
  const auto h2 = b.build({.hosts = {"h2"}});
  auto c1 = h1.make_context();
  auto c2 = h2.make_context();
  const hb::WireId w1 = h1.find_wire("h1.src.out").value();
  const hb::WireId w2 = h2.find_wire("h1.src.out").value();
  EXPECT_EQ(h2.set_wire_fault(c2, w2, {.kind = hb::WireFaultKind::cut}),
            hb::Network::WireFaultResult::not_local);
  ASSERT_EQ(h1.set_wire_fault(c1, w1, {.kind = hb::WireFaultKind::stuck, .value = 77}),
            hb::Network::WireFaultResult::applied);
  h1.step(c1, kDt);
  ASSERT_EQ(c1.transmit().size(), 1U);
  EXPECT_EQ(c1.transmit()[0].value, 77);
  const std::vector<hb::BusMessage> carried(c1.transmit().begin(), c1.transmit().end());
  h2.step(c2, kDt, {.bus = carried, .sensors = {}});
  EXPECT_EQ(c2.value(h2.reg("act_b")), 77);
}

TEST(WireFault, IsPartOfTheContext) {
  const Net n = centralised();
  auto a = n.net.make_context();
  auto b = a;
  EXPECT_EQ(a, b);
  n.net.set_wire_fault(a, n.wire, {.kind = hb::WireFaultKind::cut});
  EXPECT_NE(a, b);
  auto copy = a;
  EXPECT_EQ(tick(n.net, copy, 3), std::nullopt) << "a copied context keeps the fault";
}
