// Exact timing and semantics of each primitive: registers, wires, suppressors, inhibitors,
// timers, monostables, activation (threshold, range, continuance), ordering and loops.
#include <algorithm>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/behavior/behavior.hpp"

namespace hb = hannibal::behavior;

namespace {

constexpr double kDt = 0.01;

// A sink AFSM with one input; it counts its runs in variable "runs".
std::shared_ptr<hb::AfsmType> sink_type() {
  auto t = std::make_shared<hb::AfsmType>("sink");
  const auto in = t->input("in");
  const auto runs = t->variable("runs");
  t->whenever(hb::When::received(in), [=](hb::Api& a) { a.set_var(runs, a.var(runs) + 1); });
  return t;
}

// Emits the tick number on "out" every tick.
std::shared_ptr<hb::AfsmType> ticker_type() {
  auto t = std::make_shared<hb::AfsmType>("ticker");
  const auto out = t->output("out");
  t->every_tick().whenever(hb::When::always(),
                           [=](hb::Api& a) { a.output(out, static_cast<hb::Value>(a.tick())); });
  return t;
}

struct Inputs {
  std::vector<hb::SensorInput> s;
  hb::StepInputs get() const { return hb::StepInputs{{}, s}; }
};

}  // namespace

TEST(Register, KeepsLastValueAndReceivedOnlyOnItsTick) {
  hb::NetworkBuilder b;
  b.sensor("x").afsm("k", sink_type()).connect("x", "k.in");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto r = net.reg("k.in");
  const auto x = net.sensor("x");
  for (std::uint32_t tick = 1; tick <= 10; ++tick) {
    std::vector<hb::SensorInput> in;
    if (tick == 3 || tick == 7) in.push_back({x, static_cast<hb::Value>(tick * 10)});
    net.step(ctx, kDt, {{}, in});
    EXPECT_EQ(ctx.received(r), tick == 3 || tick == 7) << "tick " << tick;
    EXPECT_EQ(ctx.value(r), tick < 3 ? 0 : tick < 7 ? 30 : 70) << "tick " << tick;
  }
  EXPECT_EQ(ctx.tick(), 10U);
  EXPECT_EQ(ctx.time(), hb::seconds(0.10));
}

TEST(Time, StepAdvancesThenRuns) {
  hb::NetworkBuilder b;
  b.afsm("t", ticker_type());
  const auto net = b.build();
  auto ctx = net.make_context();
  net.step(ctx, 0.0);
  EXPECT_EQ(ctx.time(), hb::Duration::zero());
  net.step(ctx, 0.02);
  net.step(ctx, 0.01);
  EXPECT_EQ(ctx.time(), hb::seconds(0.03));
  EXPECT_EQ(ctx.tick(), 3U);
}

TEST(Suppressor, EndsExactlyPeriodAfterLastSuppressingMessage) {
  hb::NetworkBuilder b;
  b.afsm("src", ticker_type())
      .sensor("high")
      .afsm("dst", sink_type())
      .suppressor("S", "dst.in", hb::seconds(0.05))
      .connect("src.out", "dst.in")
      .connect("high", "S");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto r = net.reg("dst.in");
  const auto high = net.sensor("high");
  // suppressing messages at ticks 10 (t=0.10) and 12 (t=0.12): normal messages are
  // replaced on every tick with t < 0.12 + 0.05, i.e. ticks 10..16; tick 17 passes.
  for (std::uint32_t tick = 1; tick <= 25; ++tick) {
    std::vector<hb::SensorInput> in;
    if (tick == 10) in.push_back({high, 1000});
    if (tick == 12) in.push_back({high, 1200});
    net.step(ctx, kDt, {{}, in});
    const int expected = tick < 10   ? static_cast<int>(tick)
                         : tick < 12 ? 1000
                         : tick < 17 ? 1200
                                     : static_cast<int>(tick);
    EXPECT_EQ(ctx.value(r), expected) << "tick " << tick;
    const bool got_message = !(tick == 11 || (tick >= 13 && tick <= 16));
    EXPECT_EQ(ctx.received(r), got_message) << "tick " << tick;
  }
  EXPECT_EQ(ctx.totals().suppressed, 7U);  // the ticker's messages of ticks 10..16
}

TEST(Suppressor, PeriodNotAMultipleOfTheTick) {
  hb::NetworkBuilder b;
  b.sensor("lo").sensor("hi").afsm("dst", sink_type()).suppressor("S", "dst.in", hb::seconds(0.05));
  b.connect("lo", "dst.in").connect("hi", "S");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto lo = net.sensor("lo"), hi = net.sensor("hi");
  const auto r = net.reg("dst.in");
  // dt = 0.02: suppressing at t=0.10; t=0.12 and 0.14 are suppressed, t=0.16 passes.
  std::vector<bool> got;
  for (int tick = 1; tick <= 10; ++tick) {
    std::vector<hb::SensorInput> in{{lo, 1}};
    if (tick == 5) in.push_back({hi, 9});
    net.step(ctx, 0.02, {{}, in});
    got.push_back(ctx.value(r) == 1 && ctx.received(r));
  }
  EXPECT_EQ(got,
            (std::vector<bool>{true, true, true, true, false, false, false, true, true, true}));
}

TEST(Suppressor, StackedSuppressorsTheOuterDominates) {
  hb::NetworkBuilder b;
  b.sensor("base").sensor("mid").sensor("top").afsm("dst", sink_type());
  b.suppressor("S_top", "dst.in", hb::seconds(0.1));
  b.suppressor("S_mid", "S_top", hb::seconds(0.1));  // feeds S_top's normal side
  b.connect("base", "dst.in").connect("mid", "S_mid").connect("top", "S_top");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto base = net.sensor("base"), mid = net.sensor("mid"), top = net.sensor("top");
  const auto r = net.reg("dst.in");
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{base, 1}}});
  EXPECT_EQ(ctx.value(r), 1);
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{mid, 2}}});
  EXPECT_EQ(ctx.value(r), 2);
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{base, 3}}});
  EXPECT_EQ(ctx.value(r), 2);  // base suppressed by S_mid
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{top, 4}}});
  EXPECT_EQ(ctx.value(r), 4);
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{mid, 5}}});
  EXPECT_EQ(ctx.value(r), 4);  // mid suppressed by S_top
}

TEST(Inhibitor, BlocksOutputUntilExactlyPeriodAfterLastInhibitingMessage) {
  hb::NetworkBuilder b;
  // Names chosen so that name order would run the emitter first: the inhibiting AFSM must
  // still run before it (the wire into the inhibitor orders them).
  auto relay = hb::make_relay("relay");
  b.afsm("a_emitter", ticker_type())
      .afsm("z_inhibit", relay)
      .sensor("inh")
      .actuator("out")
      .inhibitor("I", "a_emitter.out", hb::seconds(0.05))
      .connect("a_emitter.out", "out")
      .connect("inh", "z_inhibit.in")
      .connect("z_inhibit.out", "I");
  const auto net = b.build();
  EXPECT_EQ(net.schedule().front(), "z_inhibit");
  auto ctx = net.make_context();
  const auto out = net.reg("out");
  const auto inh = net.sensor("inh");
  // inhibiting at ticks 10 and 11: outputs blocked on ticks 10..15 (t < 0.11 + 0.05).
  for (std::uint32_t tick = 1; tick <= 20; ++tick) {
    std::vector<hb::SensorInput> in;
    if (tick == 10 || tick == 11) in.push_back({inh, 1});
    net.step(ctx, kDt, {{}, in});
    const bool blocked = tick >= 10 && tick <= 15;
    EXPECT_EQ(ctx.received(out), !blocked) << "tick " << tick;
    EXPECT_EQ(ctx.value(out), blocked ? 9 : static_cast<int>(tick)) << "tick " << tick;
  }
  EXPECT_EQ(ctx.totals().inhibited, 6U);
}

TEST(Timer, FiresOnTheFirstTickAtOrAfterItsDeadline) {
  auto t = std::make_shared<hb::AfsmType>("osc");
  const auto out = t->output("out");
  const auto every = t->timer("every", hb::seconds(0.05));
  const auto odd = t->timer("odd", hb::seconds(0.025));
  t->whenever(hb::When::start(), [=](hb::Api& a) {
    a.start_timer(every);
    a.start_timer(odd);
  });
  t->whenever(hb::When::timer(every), [=](hb::Api& a) {
    a.output(out, static_cast<hb::Value>(a.tick()));
    a.start_timer(every);
  });
  auto seen_odd = t->variable("odd_tick");
  t->whenever(hb::When::timer(odd),
              [=](hb::Api& a) { a.set_var(seen_odd, static_cast<std::int32_t>(a.tick())); });
  hb::NetworkBuilder b;
  b.afsm("o", t).actuator("fired").connect("o.out", "fired");
  const auto net = b.build();
  auto ctx = net.make_context();
  std::vector<std::uint32_t> fired;
  for (int i = 0; i < 30; ++i) {
    net.step(ctx, kDt);
    if (ctx.received(net.reg("fired"))) fired.push_back(ctx.tick());
  }
  // started at tick 1 (t=0.01): 0.06 -> tick 6, then every 5 ticks
  EXPECT_EQ(fired, (std::vector<std::uint32_t>{6, 11, 16, 21, 26}));
  // 0.01 + 0.025 = 0.035 -> first tick at or after: tick 4 (t=0.04)
  EXPECT_NE(net.to_text(ctx).find("var o.odd_tick 4\n"), std::string::npos) << net.to_text(ctx);
}

TEST(Timer, StopAndRestart) {
  auto t = std::make_shared<hb::AfsmType>("stopper");
  const auto cmd = t->input("cmd");
  const auto out = t->output("out");
  const auto tm = t->timer("t", hb::seconds(0.03));
  t->whenever(hb::When::received(cmd), [=](hb::Api& a) {
    if (a.read(cmd) == 1) a.start_timer(tm);
    if (a.read(cmd) == 0) a.stop_timer(tm);
    if (a.read(cmd) == 2) a.start_timer(tm, hb::seconds(0.05));
  });
  t->whenever(hb::When::timer(tm),
              [=](hb::Api& a) { a.output(out, static_cast<hb::Value>(a.tick())); });
  hb::NetworkBuilder b;
  b.sensor("cmd").afsm("s", t).actuator("out").connect("cmd", "s.cmd").connect("s.out", "out");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto cmd_s = net.sensor("cmd");
  std::vector<std::uint32_t> fired;
  for (std::uint32_t tick = 1; tick <= 30; ++tick) {
    std::vector<hb::SensorInput> in;
    if (tick == 1) in.push_back({cmd_s, 1});   // would fire at 4
    if (tick == 2) in.push_back({cmd_s, 0});   // stopped
    if (tick == 10) in.push_back({cmd_s, 1});  // fires at 13 ...
    if (tick == 12) in.push_back({cmd_s, 2});  // ... restarted: fires at 17
    net.step(ctx, kDt, {{}, in});
    if (ctx.received(net.reg("out"))) fired.push_back(tick);
  }
  EXPECT_EQ(fired, (std::vector<std::uint32_t>{17}));
}

// Periods around the timer queue's bucket width and turn, clock steps from 0 to several
// seconds: every timer fires on the first tick at or after its deadline, computed here
// from the tick times alone.
TEST(Timer, ExpiryIsExactForAnyPeriodAndClockStep) {
  const std::vector<std::int64_t> periods_us = {0,       1,       999,     1000,    1048,
                                                1049,    10000,   50000,   333333,  4194303,
                                                4194304, 4300000, 9000000, 20000000};
  auto t = std::make_shared<hb::AfsmType>("rearm");
  const auto out = t->output("out");
  const auto period = t->param("period_us");
  const auto tm = t->timer("t");
  auto start = [=](hb::Api& a) { a.start_timer(tm, std::chrono::microseconds(a.param(period))); };
  t->whenever(hb::When::start(), start);
  t->whenever(hb::When::timer(tm), [=](hb::Api& a) {
    a.output(out, 1);
    start(a);
  });
  hb::NetworkBuilder b;
  for (std::size_t i = 0; i < periods_us.size(); ++i) {
    const std::string n = "t" + std::to_string(i);
    b.afsm(n, t, {.params = {{"period_us", static_cast<std::int32_t>(periods_us[i])}}});
    b.actuator(n + "_fired").connect(n + ".out", n + "_fired");
  }
  const auto net = b.build();
  auto ctx = net.make_context();
  const std::vector<std::int64_t> steps_us = {10000, 0, 1000, 3300, 1048, 2500000, 0, 7, 5000000};
  std::vector<std::int64_t> deadline(periods_us.size(), 0);
  std::int64_t now = 0;
  int fired_total = 0;
  for (std::uint32_t tick = 1; tick <= 400; ++tick) {
    now += steps_us[(static_cast<std::size_t>(tick) * 7U) % steps_us.size()] * 1000;
    net.step(ctx, hb::Duration(now - ctx.time().count()));
    for (std::size_t i = 0; i < periods_us.size(); ++i) {
      bool expect = false;
      if (tick == 1) {
        deadline[i] = now + periods_us[i] * 1000;
      } else if (now >= deadline[i]) {
        expect = true;
        deadline[i] = now + periods_us[i] * 1000;
      }
      const bool got = ctx.received(net.reg("t" + std::to_string(i) + "_fired"));
      ASSERT_EQ(got, expect) << "timer of " << periods_us[i] << " us at tick " << tick;
      fired_total += got ? 1 : 0;
    }
  }
  EXPECT_GT(fired_total, 400);  // the long periods fired too, not only the short ones
}

TEST(Monostable, HighForPeriodAfterLastTrigger) {
  hb::NetworkBuilder b;
  b.sensor("trig").afsm("m", hb::make_monostable("mono", hb::seconds(0.1))).actuator("out");
  b.connect("trig", "m.trigger").connect("m.out", "out");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto trig = net.sensor("trig");
  const auto out = net.reg("out");
  std::vector<std::pair<std::uint32_t, int>> changes;
  for (std::uint32_t tick = 1; tick <= 40; ++tick) {
    std::vector<hb::SensorInput> in;
    if (tick == 5 || tick == 10) in.push_back({trig, 1});
    net.step(ctx, kDt, {{}, in});
    if (ctx.received(out)) changes.emplace_back(tick, ctx.value(out));
  }
  // on at 5; retriggered at 10; off 0.1 s after the last trigger: tick 20
  EXPECT_EQ(changes, (std::vector<std::pair<std::uint32_t, int>>{{5, 1}, {20, 0}}));
}

namespace {
struct ActivationRig {
  hb::Network net;
  hb::Context ctx;
  hb::SensorId act;
  hb::BehaviorId beh;
  hb::RegisterId runs;

  explicit ActivationRig(hb::Activation a) {
    auto t = std::make_shared<hb::AfsmType>("worker");
    const auto out = t->output("out");
    t->every_tick().whenever(hb::When::always(), [=](hb::Api& api) {
      api.output(out, static_cast<hb::Value>(api.tick()));
    });
    hb::NetworkBuilder b;
    b.behavior("b", {.layer = "l", .activation = a})
        .afsm("w", t, {.behavior = "b"})
        .sensor("act")
        .actuator("runs");
    b.connect("act", "b").connect("w.out", "runs");
    net = b.build();
    ctx = net.make_context();
    act = net.sensor("act");
    beh = net.behavior("b");
    runs = net.reg("runs");
  }
  /// Steps once with the given activation messages; returns whether the worker ran.
  bool step(const std::vector<hb::Value>& msgs) {
    std::vector<hb::SensorInput> in;
    in.reserve(msgs.size());
    for (auto v : msgs) in.push_back({act, v});
    net.step(ctx, kDt, {{}, in});
    return ctx.received(runs);
  }
};
}  // namespace

TEST(Activation, ThresholdAndContinuance) {
  ActivationRig rig({.constant = 0,
                     .received_min = -30,
                     .received_max = 30,
                     .threshold = 10,
                     .continuance = hb::seconds(0.05)});
  std::vector<bool> ran;
  for (std::uint32_t tick = 1; tick <= 20; ++tick) {
    std::vector<hb::Value> m;
    if (tick == 3) m = {9};      // below threshold: not active
    if (tick == 5) m = {10};     // crosses at t=0.05; continuance holds through t<0.10
    if (tick == 14) m = {4, 6};  // two senders add up to the threshold
    ran.push_back(rig.step(m));
    EXPECT_EQ(rig.ctx.active(rig.beh), ran.back()) << "tick " << tick;
  }
  const std::vector<bool> expected{false, false, false, false, true,  true,  true,
                                   true,  true,  false, false, false, false, true,
                                   true,  true,  true,  true,  false, false};
  EXPECT_EQ(ran, expected);
}

TEST(Activation, ReceivedActivationIsClamped) {
  ActivationRig rig({.constant = 0, .received_min = -30, .received_max = 30, .threshold = 31});
  EXPECT_FALSE(rig.step({100}));  // clamped to 30 < 31
  EXPECT_EQ(rig.ctx.activation(rig.beh), 30);
  ActivationRig neg({.constant = 40, .received_min = -30, .received_max = 30, .threshold = 10});
  EXPECT_TRUE(neg.step({-100}));  // -30 + 40 = 10 >= 10
  EXPECT_EQ(neg.ctx.activation(neg.beh), 10);
}

// Figure 9: the L3 coupling agent.
TEST(Activation, Figure9CouplingAgent) {
  const std::vector<std::string> outs = {"L3clock", "L2clock", "L1clock",
                                         "R3clock", "R2clock", "R1clock"};
  auto t = std::make_shared<hb::AfsmType>("coupling_agent");
  const auto m = t->input("newM");
  std::vector<hb::OutPort> clocks;
  clocks.reserve(outs.size());
  for (const auto& o : outs) clocks.push_back(t->output(o));
  t->whenever(hb::When::received(m), [=](hb::Api& a) {
    static constexpr hb::Value kSlow[] = {1, 11, 9, 7, 5, 3}, kRipple[] = {1, 5, 3, 4, 2, 6},
                               kTripod[] = {1, 3, 1, 3, 1, 3};
    const hb::Value* v = a.read(m) == 12  ? kSlow
                         : a.read(m) == 6 ? kRipple
                         : a.read(m) == 4 ? kTripod
                                          : nullptr;
    if (v == nullptr) return hb::Status::fault;
    for (std::size_t i = 0; i < 6; ++i) a.output(clocks[i], v[i]);
    return hb::Status::ok;
  });
  hb::NetworkBuilder b;
  b.behavior("L3-coupling-agent", {.layer = "gait",
                                   .kind = hb::BehaviorKind::agent,
                                   .activation = {.constant = 10,
                                                  .received_min = -30,
                                                  .received_max = 30,
                                                  .threshold = 10,
                                                  .continuance = hb::seconds(0.05)}});
  b.afsm("L3-coupling", t, {.behavior = "L3-coupling-agent"}).sensor("M").sensor("suppress-agent");
  b.connect("M", "L3-coupling.newM").connect("suppress-agent", "L3-coupling-agent");
  for (const auto& o : outs) {
    const std::string osc = o.substr(0, 2) + "-osc";
    b.actuator(osc + ".reinit-clock");
    b.connect("L3-coupling." + o, osc + ".reinit-clock");
  }
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto gait_m = net.sensor("M"), neg = net.sensor("suppress-agent");
  auto clocks_now = [&] {
    std::vector<int> v;
    v.reserve(outs.size());
    for (const auto& o : outs)
      v.push_back(ctx.value(net.reg(o.substr(0, 2) + "-osc.reinit-clock")));
    return v;
  };
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{gait_m, 12}}});
  EXPECT_EQ(clocks_now(), (std::vector<int>{1, 11, 9, 7, 5, 3}));
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{gait_m, 6}}});
  EXPECT_EQ(clocks_now(), (std::vector<int>{1, 5, 3, 4, 2, 6}));
  // negative activation for 10 ticks: activation 10-5 = 5 < 10; after the 0.05 s
  // continuance the agent is inactive and ignores M
  for (int i = 0; i < 10; ++i) net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{neg, -5}}});
  EXPECT_FALSE(ctx.active(net.behavior("L3-coupling-agent")));
  std::vector<hb::SensorInput> both{{neg, -5}, {gait_m, 4}};
  net.step(ctx, kDt, {{}, both});
  EXPECT_EQ(clocks_now(), (std::vector<int>{1, 5, 3, 4, 2, 6}));
  // released: active again by default (received-activation 0 + 10 >= 10)
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{gait_m, 4}}});
  EXPECT_EQ(clocks_now(), (std::vector<int>{1, 3, 1, 3, 1, 3}));
  // an unknown M is reported as a fault, not an exception
  const auto rep = net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{gait_m, 5}}});
  EXPECT_EQ(rep.counters.faults, 1U);
  EXPECT_EQ(rep.first_fault, net.afsm("L3-coupling"));
}

TEST(Activation, BehaviourActivatedRuleAndInactiveMembersDoNotRun) {
  auto t = std::make_shared<hb::AfsmType>("member");
  const auto in = t->input("in");
  const auto out = t->output("out");
  t->whenever(hb::When::activated(), [=](hb::Api& a) { a.output(out, 777); });
  t->whenever(hb::When::received(in), [=](hb::Api& a) { a.output(out, a.read(in)); });
  hb::NetworkBuilder b;
  b.behavior("b", {.activation = {.threshold = 1}}).afsm("m", t, {.behavior = "b"});
  b.sensor("act").sensor("x").actuator("out");
  b.connect("act", "b").connect("x", "m.in").connect("m.out", "out");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto act = net.sensor("act"), x = net.sensor("x");
  const auto out_r = net.reg("out"), in_r = net.reg("m.in");
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{x, 5}}});
  EXPECT_FALSE(ctx.received(out_r));  // inactive: the message is latched but m does not run
  EXPECT_EQ(ctx.value(in_r), 5);
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{act, 1}}});
  EXPECT_EQ(ctx.value(out_r), 777);  // woken by activation
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{act, 1}, {x, 6}}});
  EXPECT_EQ(ctx.value(out_r), 6);
}

TEST(Order, ChainReactsWithinOneTickWhateverTheNames) {
  auto relay = hb::make_relay("relay");
  for (bool reverse : {false, true}) {
    hb::NetworkBuilder b;
    // the chain runs z -> y -> x -> w: opposite to name order
    std::vector<std::function<void()>> d{
        [&] { b.afsm("z", relay); },
        [&] { b.afsm("y", relay); },
        [&] { b.afsm("x", relay); },
        [&] { b.afsm("w", relay); },
        [&] { b.sensor("in").actuator("out"); },
        [&] { b.connect("in", "z.in").connect("z.out", "y.in"); },
        [&] { b.connect("y.out", "x.in").connect("x.out", "w.in").connect("w.out", "out"); }};
    if (reverse) std::reverse(d.begin(), d.end());
    for (auto& f : d) f();
    const auto net = b.build();
    EXPECT_EQ(net.schedule(), (std::vector<std::string>{"z", "y", "x", "w"}));
    auto ctx = net.make_context();
    net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{net.sensor("in"), 42}}});
    EXPECT_TRUE(ctx.received(net.reg("out")));
    EXPECT_EQ(ctx.value(net.reg("out")), 42);
    EXPECT_TRUE(net.delayed_connections().empty());
  }
}

TEST(Order, LoopClosesWithOneTickDelayAtTheFirstNameOfTheLoop) {
  auto t = std::make_shared<hb::AfsmType>("node");
  const auto in = t->input("in");
  const auto out = t->output("out");
  t->whenever(hb::When::received(in), [=](hb::Api& a) {
    if (a.read(in) < 5) a.output(out, static_cast<hb::Value>(a.read(in) + 1));
  });
  hb::NetworkBuilder b;
  b.afsm("b", t).afsm("a", t).sensor("kick");
  b.connect("a.out", "b.in").connect("b.out", "a.in", {}).connect("kick", "b.in");
  // two drivers on b.in would be an error without allow: use a separate loop instead
  EXPECT_THROW((void)b.build(), hb::WiringError);

  auto t2 = std::make_shared<hb::AfsmType>("node2");
  const auto fb = t2->input("fb");
  const auto ext = t2->input("ext");
  const auto o2 = t2->output("out");
  t2->whenever(hb::When::any_received(), [=](hb::Api& a) {
    const hb::Value v = a.received(ext) ? a.read(ext) : a.read(fb);
    if (v < 5) a.output(o2, static_cast<hb::Value>(v + 1));
  });
  hb::NetworkBuilder c;
  c.afsm("b", t2).afsm("a", t2).sensor("kick");
  c.connect("a.out", "b.fb").connect("b.out", "a.fb").connect("kick", "b.ext");
  const auto net = c.build();
  // loop {a, b}: closes at "a" (first by name): b.out -> a.fb carries the delay
  EXPECT_EQ(net.delayed_connections(), (std::vector<std::string>{"b.out -> a.fb"}));
  EXPECT_EQ(net.schedule(), (std::vector<std::string>{"a", "b"}));
  auto ctx = net.make_context();
  std::vector<std::pair<int, int>> trace;  // (a.fb, b.fb) after each tick
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{net.sensor("kick"), 0}}});
  trace.emplace_back(ctx.value(net.reg("a.fb")), ctx.value(net.reg("b.fb")));
  for (int i = 0; i < 4; ++i) {
    net.step(ctx, kDt);
    trace.emplace_back(ctx.value(net.reg("a.fb")), ctx.value(net.reg("b.fb")));
  }
  // tick 1: b gets 0 (ext), sends 1 to a -> arrives tick 2; a sends 2 -> b in tick 2 ...
  EXPECT_EQ(trace, (std::vector<std::pair<int, int>>{{0, 0}, {1, 2}, {3, 4}, {5, 4}, {5, 4}}));
}

TEST(Order, ExplicitlyDelayedWire) {
  auto relay = hb::make_relay("relay");
  hb::NetworkBuilder b;
  b.sensor("in").afsm("r", relay).actuator("out");
  b.connect("in", "r.in", {.delayed = true}).connect("r.out", "out");
  const auto net = b.build();
  auto ctx = net.make_context();
  net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{net.sensor("in"), 3}}});
  EXPECT_FALSE(ctx.received(net.reg("out")));
  net.step(ctx, kDt);
  EXPECT_TRUE(ctx.received(net.reg("out")));
  EXPECT_EQ(ctx.value(net.reg("out")), 3);
}

TEST(Afsm, StatesVariablesParamsAndFaults) {
  auto t = std::make_shared<hb::AfsmType>("counter");
  const auto in = t->input("in");
  const auto out = t->output("out");
  const auto idle = t->state("idle");
  const auto counting = t->state("counting");
  const auto n = t->variable("n", 0);
  const auto step = t->param("step", 1);
  t->whenever(hb::When::received(in).in_state(idle), [=](hb::Api& a) { a.set_state(counting); });
  t->whenever(hb::When::received(in).in_state(counting), [=](hb::Api& a) {
    a.set_var(n, a.var(n) + a.param(step));
    a.output(out, static_cast<hb::Value>(a.var(n)));
  });
  t->whenever(hb::When::received(in), [=](hb::Api& a) {
    if (a.read(in) < 0) a.output(hb::OutPort{7}, 1);  // misuse: reported as a fault
  });
  hb::NetworkBuilder b;
  b.sensor("in").afsm("c", t, {.params = {{"step", 10}}}).actuator("out");
  b.connect("in", "c.in").connect("c.out", "out");
  const auto net = b.build();
  auto ctx = net.make_context();
  const auto s = net.sensor("in");
  for (int i = 0; i < 3; ++i) net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{s, 1}}});
  // first message: idle -> counting, and the second rule sees the new state in the same run
  EXPECT_EQ(ctx.value(net.reg("out")), 30);
  EXPECT_EQ(net.state_name(ctx, net.afsm("c")), "counting");
  const auto rep = net.step(ctx, kDt, {{}, std::vector<hb::SensorInput>{{s, -1}}});
  EXPECT_EQ(rep.counters.faults, 1U);
  EXPECT_EQ(ctx.value(net.reg("out")), 40);
}

TEST(Afsm, AFaultIsCountedForItsRunOnly) {
  auto t = std::make_shared<hb::AfsmType>("checker");
  const auto in = t->input("in");
  t->whenever(hb::When::received(in),
              [=](hb::Api& a) { return a.read(in) < 0 ? hb::Status::fault : hb::Status::ok; });
  hb::NetworkBuilder b;
  b.sensor("x").sensor("y").afsm("a", t).afsm("b", t);
  b.connect("x", "a.in").connect("y", "b.in");
  const auto net = b.build();
  auto ctx = net.make_context();
  net.step(ctx, kDt, {});
  // a (first by name) faults; b, run after it in the same tick, does not
  const std::vector<hb::SensorInput> msgs{{net.sensor("x"), -1}, {net.sensor("y"), 1}};
  const auto rep = net.step(ctx, kDt, {{}, msgs});
  EXPECT_EQ(rep.counters.runs, 2U);
  EXPECT_EQ(rep.counters.faults, 1U);
  EXPECT_EQ(rep.first_fault, net.afsm("a"));
}
