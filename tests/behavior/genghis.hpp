// Genghis's walking network (paper §5.5, Brooks 1989), written on hannibal::behavior.
// Per leg five AFSMs — Leg Down, Up Leg Trigger, Beta Pos, Alpha Advance, Alpha Pos — and
// two central ones, Walk (gait sequencer, here a tripod) and Alpha Balance: 32 AFSMs.
//
//   walk.<leg> ──> <leg>/up_leg_trigger.go
//   <leg>/leg_down.down ──────────────> (S <leg>/S_lift) ──> <leg>/beta_pos.pos
//   <leg>/up_leg_trigger.up ──────────────────^ (suppresses for kLiftPeriod)
//   <leg>/beta_pos.cmd ──> actuator <leg>/beta_motor
//   sensor <leg>/beta_sensor ──> <leg>/alpha_advance.beta
//   <leg>/alpha_advance.swing ──> <leg>/alpha_pos.pos
//   <leg>/alpha_advance.inhibit ──> (I <leg>/I_balance on alpha_balance.<leg>)
//   alpha_balance.<leg> ──(I)──> <leg>/alpha_pos.delta
//   <leg>/alpha_pos.cmd ──> actuator <leg>/alpha_motor
#pragma once

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hannibal/behavior/behavior.hpp"

namespace genghis {

namespace hb = hannibal::behavior;

inline const std::array<std::string, 6> kLegs = {"L1", "L2", "L3", "R1", "R2", "R3"};
inline constexpr hb::Value kUp = 100;
inline constexpr hb::Value kDown = 0;
inline constexpr hb::Value kLiftedThreshold = 50;  // beta at or above this: foot off the ground
inline constexpr hb::Value kAep = 30;
inline constexpr hb::Value kPep = -40;
inline constexpr hb::Value kBalanceStep = -1;
inline const hb::Duration kLiftPeriod = hb::seconds(0.3);
inline const hb::Duration kInhibitPeriod = hb::seconds(0.05);
inline const hb::Duration kStagePeriod = hb::seconds(0.5);

inline bool tripod_group_a(const std::string& leg) {
  return leg == "L1" || leg == "R2" || leg == "L3";
}

struct Types {
  std::shared_ptr<hb::AfsmType> leg_down, up_leg_trigger, beta_pos, alpha_advance, alpha_pos, walk,
      alpha_balance;
};

inline Types make_types() {
  Types t;
  {
    auto a = std::make_shared<hb::AfsmType>("leg_down");
    const auto down = a->output("down", {.type = "beta"});
    a->every_tick().whenever(
        hb::When::always(), [=](hb::Api& api) { api.output(down, kDown); }, "put leg down");
    t.leg_down = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("up_leg_trigger");
    const auto go = a->input("go");
    const auto up = a->output("up", {.type = "beta"});
    a->whenever(
        hb::When::received(go), [=](hb::Api& api) { api.output(up, kUp); }, "lift");
    t.up_leg_trigger = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("beta_pos");
    const auto pos = a->input("pos", {.type = "beta"});
    const auto cmd = a->output("cmd", {.type = "beta"});
    a->whenever(
        hb::When::received(pos), [=](hb::Api& api) { api.output(cmd, api.read(pos)); },
        "command lift motor");
    t.beta_pos = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("alpha_advance");
    const auto beta = a->input("beta", {.type = "beta"});
    const auto swing = a->output("swing", {.type = "alpha"});
    const auto inhibit = a->output("inhibit");
    a->whenever(
        hb::When::received(beta),
        [=](hb::Api& api) {
          if (api.read(beta) >= kLiftedThreshold) {
            api.output(swing, kAep);
            api.output(inhibit, 1);
          }
        },
        "swing forward while lifted");
    t.alpha_advance = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("alpha_pos");
    const auto pos = a->input("pos", {.type = "alpha"});
    const auto delta = a->input("delta", {.type = "alpha"});
    const auto cmd = a->output("cmd", {.type = "alpha"});
    const auto target = a->variable("target", 0);
    a->whenever(
        hb::When::received(pos), [=](hb::Api& api) { api.set_var(target, api.read(pos)); },
        "absolute");
    a->whenever(
        hb::When::received(delta),
        [=](hb::Api& api) {
          api.set_var(target, std::max<std::int32_t>(kPep, api.var(target) + api.read(delta)));
        },
        "relative");
    a->whenever(
        hb::When::any_received(),
        [=](hb::Api& api) { api.output(cmd, static_cast<hb::Value>(api.var(target))); },
        "command advance motor");
    t.alpha_pos = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("walk");
    const auto enable = a->input("enable");
    std::vector<hb::OutPort> legs;
    legs.reserve(kLegs.size());
    for (const auto& l : kLegs) legs.push_back(a->output(l));
    const auto stage = a->timer("stage", kStagePeriod);
    const auto group = a->variable("group", 0);
    const auto walking = a->state("stopped");
    const auto going = a->state("walking");
    (void)walking;
    auto fire = [=](hb::Api& api) {
      const bool a_group = api.var(group) == 0;
      for (std::size_t i = 0; i < kLegs.size(); ++i)
        if (tripod_group_a(kLegs[i]) == a_group) api.output(legs[i], 1);
      api.start_timer(stage);
    };
    a->whenever(
        hb::When::received(enable),
        [=](hb::Api& api) {
          if (api.read(enable) != 0 && !api.in(going)) {
            api.set_state(going);
            fire(api);
          } else if (api.read(enable) == 0) {
            api.set_state(walking);
            api.stop_timer(stage);
          }
        },
        "enable");
    a->whenever(
        hb::When::timer(stage).in_state(going),
        [=](hb::Api& api) {
          api.set_var(group, 1 - api.var(group));
          fire(api);
        },
        "next stage");
    t.walk = a;
  }
  {
    auto a = std::make_shared<hb::AfsmType>("alpha_balance");
    std::vector<hb::OutPort> legs;
    legs.reserve(kLegs.size());
    for (const auto& l : kLegs) legs.push_back(a->output(l, {.type = "alpha"}));
    a->every_tick().whenever(
        hb::When::always(),
        [=](hb::Api& api) {
          for (const auto& p : legs) api.output(p, kBalanceStep);
        },
        "propel");
    t.alpha_balance = a;
  }
  return t;
}

/// Host names: "leg_<leg>" for each leg and "body" for the central machines, or everything
/// on one host when `distributed` is false.
inline std::string leg_host(const std::string& leg, bool distributed) {
  return distributed ? "leg_" + leg : "main";
}
inline std::string body_host(bool distributed) {
  return distributed ? "body" : "main";
}

/// Declares the network. `reverse` declares everything in the opposite order (the built
/// network must not depend on it).
inline void declare(hb::NetworkBuilder& b, const Types& t, bool distributed, bool reverse = false) {
  std::vector<std::function<void()>> decls;
  const std::string body = body_host(distributed);
  decls.emplace_back(
      [&b, body] { b.behavior("central", {.layer = "walk", .kind = hb::BehaviorKind::agent}); });
  decls.emplace_back(
      [&b, &t, body] { b.afsm("walk", t.walk, {.host = body, .behavior = "central"}); });
  decls.emplace_back([&b, &t, body] {
    b.afsm("alpha_balance", t.alpha_balance, {.host = body, .behavior = "central"});
  });
  decls.emplace_back([&b, body] { b.sensor("walk_enable", {.host = body}); });
  decls.emplace_back([&b] { b.connect("walk_enable", "walk.enable"); });
  for (const auto& leg : kLegs) {
    const std::string h = leg_host(leg, distributed);
    const std::string p = leg + "/";
    decls.emplace_back([&b, leg] { b.behavior(leg, {.layer = "walk"}); });
    decls.emplace_back(
        [&b, &t, p, h, leg] { b.afsm(p + "leg_down", t.leg_down, {.host = h, .behavior = leg}); });
    decls.emplace_back([&b, &t, p, h, leg] {
      b.afsm(p + "up_leg_trigger", t.up_leg_trigger, {.host = h, .behavior = leg});
    });
    decls.emplace_back(
        [&b, &t, p, h, leg] { b.afsm(p + "beta_pos", t.beta_pos, {.host = h, .behavior = leg}); });
    decls.emplace_back([&b, &t, p, h, leg] {
      b.afsm(p + "alpha_advance", t.alpha_advance, {.host = h, .behavior = leg});
    });
    decls.emplace_back([&b, &t, p, h, leg] {
      b.afsm(p + "alpha_pos", t.alpha_pos, {.host = h, .behavior = leg});
    });
    decls.emplace_back([&b, p, h] { b.sensor(p + "beta_sensor", {.host = h, .type = "beta"}); });
    decls.emplace_back([&b, p, h] { b.actuator(p + "beta_motor", {.host = h, .type = "beta"}); });
    decls.emplace_back([&b, p, h] { b.actuator(p + "alpha_motor", {.host = h, .type = "alpha"}); });
    decls.emplace_back([&b, p] { b.suppressor(p + "S_lift", p + "beta_pos.pos", kLiftPeriod); });
    decls.emplace_back(
        [&b, p, leg] { b.inhibitor(p + "I_balance", "alpha_balance." + leg, kInhibitPeriod); });
    decls.emplace_back([&b, p, leg] { b.connect("walk." + leg, p + "up_leg_trigger.go"); });
    decls.emplace_back([&b, p] { b.connect(p + "leg_down.down", p + "beta_pos.pos"); });
    decls.emplace_back([&b, p] { b.connect(p + "up_leg_trigger.up", p + "S_lift"); });
    decls.emplace_back([&b, p] { b.connect(p + "beta_pos.cmd", p + "beta_motor"); });
    decls.emplace_back([&b, p] { b.connect(p + "beta_sensor", p + "alpha_advance.beta"); });
    decls.emplace_back([&b, p] { b.connect(p + "alpha_advance.swing", p + "alpha_pos.pos"); });
    decls.emplace_back([&b, p] { b.connect(p + "alpha_advance.inhibit", p + "I_balance"); });
    decls.emplace_back([&b, p, leg] { b.connect("alpha_balance." + leg, p + "alpha_pos.delta"); });
    decls.emplace_back([&b, p] { b.connect(p + "alpha_pos.cmd", p + "alpha_motor"); });
  }
  if (reverse) std::reverse(decls.begin(), decls.end());
  for (auto& d : decls) d();
}

/// A trivial plant: each leg's lift angle moves toward the lift command by 50 per tick and
/// is reported (as the beta sensor) at the next tick.
struct Plant {
  std::map<std::string, hb::Value> beta;
  Plant() {
    for (const auto& l : kLegs) beta[l] = 0;
  }
  void update(const std::map<std::string, hb::Value>& beta_cmd) {
    for (auto& [leg, b] : beta) {
      const int cmd = beta_cmd.at(leg);
      const int diff = std::clamp(cmd - b, -50, 50);
      b = static_cast<hb::Value>(b + diff);
    }
  }
};

}  // namespace genghis
