// A realistic large network for benchmarks and scale tests: units of five AFSMs shaped
// like a leg controller, each with a sensor, a suppressor, an inhibitor, a timer, a loop
// closed by a one-tick delay, and its own behaviour; 8 wires per unit (2-3 wire ends per
// AFSM). Every tick 1/12 of the units get a sensor message; with the cascade through the
// unit and the timer, about 10 % of the AFSMs receive a message each tick.
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "hannibal/behavior/behavior.hpp"

namespace benchnet {

namespace hb = hannibal::behavior;

inline constexpr int kAfsmsPerUnit = 5;
inline constexpr int kTriggerEvery = 12;  // each unit triggered once per 12 ticks

struct Types {
  std::shared_ptr<const hb::AfsmType> trig, down, beta, adv, alpha;
};

inline Types make_types() {
  Types t;
  {
    auto a = std::make_shared<hb::AfsmType>("trig");
    const auto go = a->input("go");
    const auto up = a->output("up");
    const auto kick = a->output("kick");
    const auto hold = a->timer("hold", hb::seconds(0.05));
    a->whenever(hb::When::received(go), [=](hb::Api& api) {
      api.output(up, 100);
      api.output(kick, 1);
      api.start_timer(hold);
    });
    a->whenever(hb::When::timer(hold), [=](hb::Api& api) { api.output(kick, 0); });
    t.trig = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("down");
    const auto fb = a->input("fb");
    const auto down = a->output("down");
    a->whenever(hb::When::received(fb), [=](hb::Api& api) { api.output(down, 0); });
    t.down = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("beta");
    const auto pos = a->input("pos");
    const auto cmd = a->output("cmd");
    a->whenever(hb::When::received(pos), [=](hb::Api& api) { api.output(cmd, api.read(pos)); });
    t.beta = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("adv");
    const auto x = a->input("x");
    const auto fwd = a->output("fwd");
    const auto inh = a->output("inh");
    a->whenever(hb::When::received(x), [=](hb::Api& api) {
      if (api.read(x) != 0) {
        api.output(fwd, 30);
        api.output(inh, 1);
      }
    });
    t.adv = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("alpha");
    const auto beta = a->input("beta");
    const auto fwd = a->input("fwd");
    const auto state = a->output("state");
    const auto target = a->variable("target");
    a->whenever(hb::When::any_received(), [=](hb::Api& api) {
      std::int32_t v = api.var(target);
      if (api.received(fwd)) v = api.read(fwd);
      if (api.received(beta)) v = std::max<std::int32_t>(-40, v - 1);
      api.set_var(target, v);
      api.output(state, static_cast<hb::Value>(v));
    });
    t.alpha = a;
  }
  return t;
}

inline void declare(hb::NetworkBuilder& b, const Types& t, int units) {
  std::string u;
  for (int i = 0; i < units; ++i) {
    u = "u" + std::to_string(i) + "/";
    const std::string beh = u + "b";
    b.behavior(beh, {.layer = "layer" + std::to_string(i % 3)});
    b.afsm(u + "trig", t.trig, {.behavior = beh});
    b.afsm(u + "down", t.down, {.behavior = beh});
    b.afsm(u + "beta", t.beta, {.behavior = beh});
    b.afsm(u + "adv", t.adv, {.behavior = beh});
    b.afsm(u + "alpha", t.alpha, {.behavior = beh});
    b.sensor(u + "touch");
    b.suppressor(u + "S", u + "beta.pos", hb::seconds(0.05));
    b.inhibitor(u + "I", u + "down.down", hb::seconds(0.03));
    b.connect(u + "touch", u + "trig.go");
    b.connect(u + "trig.up", u + "S");
    b.connect(u + "trig.kick", u + "adv.x");
    b.connect(u + "down.down", u + "beta.pos");
    b.connect(u + "beta.cmd", u + "alpha.beta");
    b.connect(u + "adv.fwd", u + "alpha.fwd");
    b.connect(u + "adv.inh", u + "I");
    b.connect(u + "alpha.state", u + "down.fb");  // closes the unit's loop (one-tick delay)
  }
}

/// Sensor inputs for each of the kTriggerEvery tick phases.
inline std::vector<std::vector<hb::SensorInput>> make_inputs(const hb::Network& net, int units) {
  std::vector<std::vector<hb::SensorInput>> phases(kTriggerEvery);
  for (int i = 0; i < units; ++i) {
    const auto s = net.sensor("u" + std::to_string(i) + "/touch");
    phases[static_cast<std::size_t>(i % kTriggerEvery)].push_back(hb::SensorInput{s, 1});
  }
  return phases;
}

}  // namespace benchnet
