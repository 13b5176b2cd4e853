// The body agents of Hannibal's network (paper §6.2, figure 7; steering; spine levelling).
#include <algorithm>
#include <cmath>
#include <memory>

#include "agents.hpp"

namespace hannibal::controller::agents {

namespace bl = hannibal::behavior;
using bl::Api;
using bl::Value;
using bl::When;

// ---- body AFSM types -----------------------------------------------------------------

// Speed agent (figure 7): broadcasts M to every oscillator when the gait command changes.
std::shared_ptr<bl::AfsmType> make_speed() {
  auto t = std::make_shared<bl::AfsmType>("speed");
  const bl::InPort gait = t->input("gait");
  const bl::InPort rejoin = t->input("rejoin", {.allow_multiple_drivers = true});
  const bl::OutPort m = t->output("M");
  const bl::OutPort new_m = t->output("newM");
  const bl::VarId current = t->variable("M", -1);
  const bl::VarId started_ms = t->variable("started_ms", -1);
  t->whenever(When::received(gait), [=](Api& api) {
    const Value v = api.read(gait);
    if (v == api.var(current)) return;
    api.set_var(current, v);
    if (api.var(started_ms) < 0) api.set_var(started_ms, to_ms(api.now()));
    api.output(m, v);
    api.output(new_m, v);
  });
  // A leg that starts later than the body (a restarted leg process) gets M again, and the
  // activate-phasing agent re-phases every leg so that it joins the running gait. The
  // hellos of the first tick, when every leg starts, are not news.
  t->whenever(When::received(rejoin), [=](Api& api) {
    if (api.received(gait) || api.var(current) <= 0 || api.var(started_ms) < 0) return;
    if (to_ms(api.now()) - api.var(started_ms) < 100) return;
    api.output(m, static_cast<Value>(api.var(current)));
    api.output(new_m, static_cast<Value>(api.var(current)));
  });
  return t;
}

// Activate-phasing agent (figure 7): on a new M, finds the most posterior leg in stage 1
// and activates its coupling agent (from standing, L3's).
std::shared_ptr<bl::AfsmType> make_activate_phasing(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("activate_phasing");
  const bl::InPort new_m = t->input("newM");
  std::array<bl::InPort, 6> stage1{};
  std::array<bl::OutPort, 6> activate{};
  std::array<bl::VarId, 6> seen{};
  for (std::size_t i = 0; i < 6; ++i) {
    stage1[i] = t->input("stage1_" + std::string(kLegHosts[i]));
    activate[i] = t->output("activate_" + std::string(kLegHosts[i]));
    seen[i] = t->variable("stage1_ms_" + std::string(kLegHosts[i]), -1000000);
  }
  const bl::VarId pending = t->variable("pending", 0);
  const bl::VarId walking = t->variable("walking", 0);
  t->every_tick();
  const std::int32_t stage_ms = to_ms(bl::seconds(p.stage_s));
  // Most posterior first: rear, middle, front; left before right on a tie.
  static constexpr std::array<std::size_t, 6> kPosterior = {2, 5, 1, 4, 0, 3};
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t now = to_ms(api.now());
    for (std::size_t i = 0; i < 6; ++i) {
      if (api.received(stage1[i])) api.set_var(seen[i], now);
    }
    if (api.received(new_m)) {
      const int m = api.read(new_m);
      if (m <= 0) {
        api.set_var(pending, 0);
        api.set_var(walking, 0);
      } else if (api.var(walking) == 0) {
        api.output(activate[2], static_cast<Value>(m));  // from standing: L3 leads
        api.set_var(walking, 1);
      } else {
        api.set_var(pending, m);
      }
    }
    if (api.var(pending) <= 0) return;
    for (std::size_t i : kPosterior) {
      // "performing the lift-and-swing stage": entered stage 1 within the current stage.
      if (now - api.var(seen[i]) < stage_ms - 20) {
        api.output(activate[i], static_cast<Value>(api.var(pending)));
        api.set_var(pending, 0);
        return;
      }
    }
  });
  return t;
}

// Relays a body command to the legs on change (direction and turn agents).
std::shared_ptr<bl::AfsmType> make_broadcast_agent(const std::string& name) {
  auto t = std::make_shared<bl::AfsmType>(name);
  const bl::InPort in = t->input("command");
  const bl::OutPort out = t->output("out");
  const bl::VarId last = t->variable("last", -32768);
  t->whenever(When::received(in), [=](Api& api) {
    if (api.read(in) == api.var(last)) return;
    api.set_var(last, api.read(in));
    api.output(out, api.read(in));
  });
  return t;
}

// Spine levelling (paper §2.2). The six hips sit on the spine frame, so with the feet
// planted a spine angle pitches the body by the opposite amount: on flat ground every
// spine angle keeps the legs vertical, and "legs vertical" alone is a neutral equilibrium
// that drifts. The agent therefore integrates the measured body pitch (a positive spine
// raises the nose, which is negative pitch in REP 103) with a dead band, so that the body
// stays level and the spine only moves when the ground makes the body pitch.
std::shared_ptr<bl::AfsmType> make_spine_level(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("spine_level");
  const bl::InPort pitch = t->input("pitch");
  const bl::OutPort spine = t->output("spine");
  const bl::VarId target = t->variable("target", 0);
  t->every_tick();
  const double limit = 0.6 * p.model.spine.max;
  const double dead_band = 2.0 * 3.14159265358979323846 / 180.0;
  const double gain_per_s = 0.5;  // rad of spine per rad of pitch error per second
  const double tick_s = p.tick_s;
  t->whenever(When::always(), [=](Api& api) {
    const double e = api.read(pitch) * units::kAngle;
    const double err = std::abs(e) < dead_band ? 0.0 : e - std::copysign(dead_band, e);
    const double now = api.var(target) * units::kAngle;
    const double next = std::clamp(now + gain_per_s * tick_s * err, -limit, limit);
    api.set_var(target, to_value(next, units::kAngle));
    api.output(spine, to_value(next, units::kAngle));
  });
  return t;
}

}  // namespace hannibal::controller::agents
