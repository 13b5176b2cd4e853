// The rough-terrain agents of each leg (paper §7.1, figures 12–15, 17): the swing-collision,
// step-in-hole and cliff virtual sensors, step-high, lift-body and find-foothold.
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "agents.hpp"
#include "hannibal/model/kinematics.hpp"

namespace hannibal::controller::agents {

namespace bl = hannibal::behavior;
using bl::Api;
using bl::Value;
using bl::When;

namespace {

// Figure 15's alert: a leg that meets a hazard it cannot pass tells the body's backup agent
// (avoid-obstacle, its side), once a stage until the robot walks the other way.
struct AvoidAlert {
  bl::VarId avoiding;  // the direction the robot walked into the hazard, or 0
  bl::VarId stage_seen;
};

AvoidAlert add_avoid_alert(bl::AfsmType& t) {
  return {t.variable("avoiding", 0), t.variable("stage_index", -1)};
}

void raise_alert(Api& api, const AvoidAlert& a, Value direction) {
  if (api.var(a.avoiding) == 0) api.set_var(a.avoiding, direction < 0 ? -1 : 1);
}

// Called every tick: sends the alert at each new stage while it is raised; the robot
// walking the other way (the backup agent heard it) ends it. Returns whether it is raised.
bool keep_alerting(Api& api, const AvoidAlert& a, Value direction, bl::OutPort avoid, int side,
                   Ns stage) {
  const int walking = direction < 0 ? -1 : 1;
  if (api.var(a.avoiding) != 0 && walking != api.var(a.avoiding)) api.set_var(a.avoiding, 0);
  const std::int32_t idx = stage_index(api, stage);
  if (api.var(a.avoiding) != 0 && idx != api.var(a.stage_seen)) {
    api.output(avoid, static_cast<Value>(side));
  }
  api.set_var(a.stage_seen, idx);
  return api.var(a.avoiding) != 0;
}

}  // namespace

// Swing-collision virtual sensor (figure 14): while the leg recovers, the horizontal strain
// gauge feels the foot pushed back against its swing (an obstacle in the way), harder than
// the vertical one feels it pushed up (a foot brushing the ground as it lifts or lands is
// mostly loaded vertically). A foot that the pots put on the ground its step expected
// (step-in-hole's *on_ground*) while the load sensor reads nothing at all, neither up nor
// down (a face's friction pulls a foot down), is dragged on that ground: a dead load sensor
// reads nothing at every touch-down.
std::shared_ptr<bl::AfsmType> make_swing_collision(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("swing_collision");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort hforce = t->input("hforce");
  const bl::InPort load = t->input("load");
  const bl::InPort ankle = t->input("ankle");
  const bl::InPort mask = t->input("mask");  // failure recognition: bit 0 ankle, bit 1 load
  const bl::InPort direction = t->input("direction");
  const bl::InPort on_ground = t->input("on_ground");
  const bl::OutPort collision = t->output("collision");
  const bl::VarId state = t->variable("collision", 0);
  const bl::VarId above = t->variable("ticks_above", 0);
  t->param("leg", 0);  // which leg, for the DOT export and the tests
  t->every_tick();
  const double on_n = p.collision_force_n;
  const Value ankle_on = to_value(p.contact_ankle_m, units::kAnkle);
  const Value load_off =
      to_value(p.contact_load_n * ControllerParams::kContactReleaseFraction, units::kLoad);
  t->whenever(When::always(), [=](Api& api) {
    const double dir = api.read(direction) < 0 ? -1.0 : 1.0;
    const double push = -dir * api.read(hforce) * units::kLoad;  // against the swing
    // Pushed more from the side than from below: an obstacle's face, not the ground the
    // foot drags on. With the load sensor masked, a pressed ankle says the ground (with the
    // ankle masked too, the foot's height: a push off the expected ground is a face).
    const bool unexplained = api.read(on_ground) != 0 && std::abs(api.read(load)) < load_off;
    const bool from_side =
        !unexplained &&
        (api.read(mask) == 3   ? api.read(on_ground) == 0
         : api.read(mask) == 2 ? api.read(ankle) <= ankle_on
                               : pushed_from_side(push, api.read(load) * units::kLoad));
    bool on = api.var(state) != 0;
    if (!in_recovery(api.read(clock))) {
      on = false;
      api.set_var(above, 0);
    } else if (push > on_n && from_side) {
      api.set_var(above, api.var(above) + 1);
      on = on || api.var(above) >= 2;  // two ticks: not a single jolt
    } else {
      api.set_var(above, 0);
      if (push < on_n / 2.0 || !from_side) on = false;
    }
    if (on != (api.var(state) != 0)) {
      api.set_var(state, on ? 1 : 0);
      api.output(collision, on ? 1 : 0);
    }
  });
  return t;
}

// Step-high agent (figure 14): on a swing collision it raises the foot as high as the leg
// goes (extend-elbow) and keeps it there until the foot is up, no longer collides and the
// swing agent reports it at its target; then the step agent steps down (onto the
// obstacle or beyond it). While the foot still collides above a small obstacle's height it
// recruits the lift-body agents.
std::shared_ptr<bl::AfsmType> make_step_high(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("step_high");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort collision = t->input("collision");
  const bl::InPort arrived = t->input("arrived");
  const bl::InPort lift_pos = t->input("lift_pos");
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort ext_pos = t->input("ext_pos");
  const bl::InPort raise = t->input("raise");
  const bl::InPort posture = t->input("posture");
  const bl::InPort direction = t->input("direction");
  const bl::OutPort height = t->output("height");
  const bl::OutPort x_out = t->output("x");
  const bl::OutPort recruit = t->output("recruit");
  const bl::OutPort avoid = t->output("avoid");
  const bl::OutPort active_out = t->output("active");
  const bl::OutPort face_out = t->output("face");
  const bl::VarId active = t->variable("active", 0);
  const bl::VarId last_recruit_ms = t->variable("last_recruit_ms", -1000000);
  const bl::VarId x_hold = t->variable("x_hold", 0);
  const bl::VarId blocked_ms = t->variable("blocked_ms", -1);
  const bl::VarId blocked_x = t->variable("blocked_x", 0);  // where the foot was blocked
  const bl::VarId last_hit_ms = t->variable("last_hit_ms", -1);
  const bl::VarId gave_up = t->variable("gave_up", 0);
  const bl::VarId backed_off = t->variable("backed_off", 0);  // gave up: the foot held off
  const bl::VarId face = t->variable("face", 0);
  // The highest the foot has been since step-high became active, and when it got there.
  const bl::VarId peak = t->variable("peak", 0);
  const bl::VarId peak_ms = t->variable("peak_ms", 0);
  const AvoidAlert alert = add_avoid_alert(*t);
  const bl::ParamId leg = t->param("leg", 0);
  const bl::ParamId side = t->param("side", 1);
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const std::int32_t stall_ms = to_ms(bl::seconds(p.step_high_stall_s));
  t->whenever(When::always(), [=](Api& api) {
    const bool was = api.var(active) != 0;
    bool on = was;
    const double raised = foot_height(params.model, api.param(leg), api.read(lift_pos),
                                      api.read(swing_pos), api.read(ext_pos), api.read(posture));
    const std::int32_t now_ms = to_ms(api.now());
    // Too large (figure 15): a collision with the foot as high as it goes and the body
    // raised, and the foot makes no headway towards its target (the swing pot) for
    // avoid_after_s. The collision sensor flickers while the foot is pressed against the
    // face (friction loads it vertically too), so the time runs from the first collision at
    // the top and only headway, arriving or the end of the recovery start it again. The
    // leg gives up this step (the foot comes down in front of the obstacle) and alerts the
    // body's backup agent, once a stage until the robot walks backwards. A foot that has
    // not risen for step_high_stall_s below the top is as high as it goes, colliding or not:
    // the corner it would lift is what the body rests on.
    const bool below_top = raised <= params.high_step_height_m - params.arrived_tolerance_m;
    if (!was || raised > api.var(peak) * units::kPosition + params.arrived_tolerance_m) {
      api.set_var(peak, to_value(raised, units::kPosition));
      api.set_var(peak_ms, now_ms);
    }
    const bool cannot_rise = was && below_top && now_ms - api.var(peak_ms) >= stall_ms;
    const bool at_top = !below_top && api.read(raise) * units::kPosition > 0.8 * params.lift_body_m;
    const double dir = api.read(direction) < 0 ? -1.0 : 1.0;
    const double x_now = model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle);
    const std::int32_t after_ms = to_ms(bl::seconds(params.avoid_after_s));
    const double headway = dir * (x_now - api.var(blocked_x) * units::kPosition);
    // Not blocked: not stepping high, the recovery over, at the target, or no longer
    // pressed against anything.
    const bool free = !was || !in_recovery(api.read(clock)) || api.read(arrived) != 0;
    const bool hit = (api.read(collision) != 0 && at_top) || cannot_rise;
    if (free || (!hit && api.var(blocked_ms) >= 0 && now_ms - api.var(last_hit_ms) > after_ms)) {
      api.set_var(blocked_ms, -1);
    } else if (hit) {
      // Blocked from here, unless it was blocked already and has not got on since.
      if (api.var(blocked_ms) < 0 || headway > params.blocked_headway_m) {
        api.set_var(blocked_ms, now_ms);
        api.set_var(blocked_x, to_value(x_now, units::kPosition));
      }
      api.set_var(last_hit_ms, now_ms);
    }
    if (api.var(blocked_ms) >= 0 && now_ms - api.var(blocked_ms) >= after_ms &&
        headway <= params.blocked_headway_m) {
      if (api.var(gave_up) == 0) {
        // The foot comes down backed off the face, and stands there until its next
        // recovery (swung on, it would press against the face and stand on it).
        api.set_var(gave_up, 1);
        api.set_var(x_hold, to_value(api.var(blocked_x) * units::kPosition -
                                         dir * params.step_high_retract_m,
                                     units::kPosition));
        api.set_var(backed_off, 1);
      }
      // At once (the robot is blocked now), then once a stage.
      if (api.var(alert.avoiding) == 0) api.set_var(alert.stage_seen, -1);
      raise_alert(api, alert, api.read(direction));
    }
    if (!in_recovery(api.read(clock))) api.set_var(gave_up, 0);
    if (api.read(clock) == 1 && api.var(gave_up) == 0) api.set_var(backed_off, 0);
    if (api.var(backed_off) != 0) api.output(x_out, static_cast<Value>(api.var(x_hold)));
    // What the foot touches up here is the obstacle (its face), not a foothold: the step
    // agent latches none while step-high lifts the foot, nor while a given-up foot comes
    // down off the face.
    const bool no_foothold = (api.var(active) != 0 && in_recovery(api.read(clock))) ||
                             (api.var(gave_up) != 0 && raised + api.read(raise) * units::kPosition >
                                                           params.model.step_height);
    if (no_foothold != (api.var(face) != 0)) {
      api.set_var(face, no_foothold ? 1 : 0);
      api.output(face_out, no_foothold ? 1 : 0);
    }
    // The avoid-obstacle message: the side, sized kAvoidObstacle (not a cliff).
    keep_alerting(api, alert, api.read(direction), avoid, kAvoidObstacle * api.param(side), stage);
    // Up (or as far as it goes), clear of the obstacle and at the target: step down.
    const bool done =
        was && api.read(collision) == 0 && api.read(arrived) != 0 && (!below_top || cannot_rise);
    if (!in_recovery(api.read(clock)) || api.var(gave_up) != 0 || done) {
      on = false;
    } else if (api.read(collision) != 0) {
      on = true;
    }
    if (on != was) {
      api.set_var(active, on ? 1 : 0);
      api.output(active_out, on ? 1 : 0);
      if (on) {
        // Back off the obstacle's face: a foot pressed against it cannot slide up it.
        api.set_var(x_hold, to_value(x_now - dir * params.step_high_retract_m, units::kPosition));
      }
    }
    if (!on) return;
    api.output(height, to_value(params.high_step_height_m, units::kPosition));
    // Held back until the foot is up, then the swing carries it on over the obstacle.
    if (raised < params.high_step_height_m - params.arrived_tolerance_m) {
      api.output(x_out, static_cast<Value>(api.var(x_hold)));
    }
    if (api.read(collision) == 0) return;
    // Still colliding with the foot above a small obstacle: a medium one; the body must
    // rise. One request every recruit period keeps the lift-body agents active.
    const double foot = raised + api.read(raise) * units::kPosition;
    const std::int32_t now = to_ms(api.now());
    if (foot > params.small_obstacle_m &&
        now - api.var(last_recruit_ms) >= to_ms(bl::seconds(params.recruit_period_s))) {
      api.set_var(last_recruit_ms, now);
      api.output(recruit, 1);
    }
  });
  return t;
}

// Lift-body agent (figure 14): recruited by any leg's step-high, it raises the body by
// lowering every supporting foot (the stance heights), and lets it down again once no
// request has come for a while (the collided leg has stepped over), or, if the robot is
// backing up then (figure 15), once it walks forward again.
std::shared_ptr<bl::AfsmType> make_lift_body(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("lift_body");
  const bl::InPort request = t->input("request", {.allow_multiple_drivers = true});
  const bl::InPort direction = t->input("direction");
  const bl::OutPort raise = t->output("raise");
  const bl::OutPort active_out = t->output("active");
  const bl::VarId last_ms = t->variable("last_request_ms", -1000000);
  const bl::VarId current = t->variable("raise", 0);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t now = to_ms(api.now());
    if (api.received(request)) api.set_var(last_ms, now);
    const bool wanted = now - api.var(last_ms) < to_ms(bl::seconds(params.lift_body_hold_s));
    const double was = api.var(current) * units::kPosition;
    // Backing up (figure 15) from the obstacle it was raised for, the body stays where it
    // is: its front can be over the obstacle's top, and let down it would rest on it.
    const bool backing_up = api.read(direction) < 0;
    const double target = wanted ? params.lift_body_m : (backing_up ? was : 0.0);
    const double step = params.lift_body_rate_m_s * params.tick_s;
    const double next = std::clamp(target, was - step, was + step);
    const Value v = to_value(next, units::kPosition);
    if (v != api.var(current)) {
      if ((v == 0) != (api.var(current) == 0)) api.output(active_out, v != 0 ? 1 : 0);
      api.set_var(current, v);
      api.output(raise, v);
    }
  });
  return t;
}

// Step-in-hole virtual sensor (figure 13): the stepping foot has gone a quarter of the body
// height below the ground it expected (P1, from the joint pots) and bears no load, and
// stays so while the step agent reaches further down. It also says when the stepping foot
// is on the ground it expected (within flat_ground_tolerance_m), for swing-collision.
std::shared_ptr<bl::AfsmType> make_step_in_hole(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("step_in_hole");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort contact = t->input("contact");
  const bl::InPort lift_pos = t->input("lift_pos");
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort ext_pos = t->input("ext_pos");
  const bl::InPort raise = t->input("raise");
  const bl::InPort posture = t->input("posture");
  const bl::InPort foothold = t->input("foothold");
  const bl::OutPort hole = t->output("hole");
  const bl::OutPort on_ground_out = t->output("on_ground");
  const bl::VarId state = t->variable("hole", 0);
  const bl::VarId at_ground = t->variable("on_ground", 0);
  const bl::VarId below = t->variable("ticks_below", 0);
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  const auto confirm = static_cast<std::int32_t>(std::lround(p.hole_confirm_s / p.tick_s));
  t->whenever(When::always(), [=](Api& api) {
    bool deep = false;
    bool level = false;
    if (api.read(clock) == 2) {
      const double foot = foot_height(params.model, api.param(leg), api.read(lift_pos),
                                      api.read(swing_pos), api.read(ext_pos), api.read(posture)) +
                          api.read(raise) * units::kPosition;
      const double expected = expected_ground(api.read(foothold) * units::kPosition);
      deep = api.read(contact) == 0 && foot < expected - params.hole_depth_m;
      level = std::abs(foot - expected) < params.flat_ground_tolerance_m;
    }
    if (level != (api.var(at_ground) != 0)) {
      api.set_var(at_ground, level ? 1 : 0);
      api.output(on_ground_out, level ? 1 : 0);
    }
    // Deep for a while: the step agent, still reaching down, found no lower ground.
    api.set_var(below, deep ? api.var(below) + 1 : 0);
    const bool on = deep && api.var(below) >= confirm;
    if (on != (api.var(state) != 0)) {
      api.set_var(state, on ? 1 : 0);
      api.output(hole, on ? 1 : 0);
    }
  });
  return t;
}

// Find-foothold agent (figure 13): on step-in-hole it makes the leg's oscillator repeat
// the recovery (a re-init to clock 1 at the next stage boundary) with a new target along
// the stride, and meanwhile holds the other legs' oscillators, as the step agent does. A
// foothold latched a drop of h/4 or more below the ground the step expected (a foot wedged
// in a crevice, the ground below a cliff: figure 17) is none, and the search goes on as
// from a hole; while it searches, so is one edge_foothold_drop_m below (a foot on the
// hole's edge).
//
// The search measures the hole before the leg crosses it (figure 17: a gap up to 3/4
// stride is crossed, a wider one is not). Its targets (search_offset: back, further
// back, forward, further forward) look for the nearest ground behind the hole and ahead of
// it; the leg crosses, stepping to the ground ahead, once both are found no more than
// crossable_gap_span_m apart. Ground ahead only beyond that from the ground behind (or
// none behind within the search's reach), or no ground ahead within the leg's reach, is
// too wide: reported to the cliff sensor as a miss at the farthest forward target (nothing
// crossable within reach). Each target without a foothold is reported (*missed*, its
// offset) to the cliff sensor, whose *retreat* (a target offset: where the foot last
// stood) ends the pattern: one more step, back there, so that the leg is not left
// dangling. Three of the steps' footholds too low, on one line falling ahead at a decline's
// grade, are a slope (decline_min_grade .. decline_max_grade): the search ends on the third.
std::shared_ptr<bl::AfsmType> make_find_foothold(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("find_foothold");
  const bl::InPort hole = t->input("hole");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort foothold = t->input("foothold");
  const bl::InPort retreat = t->input("retreat");
  const bl::OutPort reinit = t->output("reinit", {.type = "clock"});
  const bl::OutPort offset = t->output("offset");
  const bl::OutPort hold = t->output("hold");
  const bl::OutPort hold_own = t->output("hold_own");
  const bl::OutPort missed = t->output("missed");
  const bl::OutPort active_out = t->output("active");
  const bl::VarId active = t->variable("active", 0);
  const bl::VarId pending = t->variable("pending_reinit", 0);
  const bl::VarId last_stage = t->variable("stage_index", -1);
  const bl::VarId shifted = t->variable("offset", 0);  // the target of the next or current step
  const bl::VarId stepping = t->variable("stepping_to", 0);  // the current step's target
  const bl::VarId tried = t->variable("tried", 0);           // search targets stepped to (bits)
  const bl::VarId ahead = t->variable("ground_ahead", 0);    // nearest ground ahead (0: none)
  const bl::VarId behind = t->variable("ground_behind", 0);  // nearest ground behind (0: none)
  const bl::VarId retreating = t->variable("retreating", 0);
  const bl::VarId ground = t->variable("ground", 0);  // the last foothold that was one
  // The last two footholds too low, and the targets they were stepped to (a decline's first
  // points), the older first.
  const bl::VarId low_height = t->variable("low_height", 0);
  const bl::VarId low_at = t->variable("low_at", 0);
  const bl::VarId last_low_height = t->variable("last_low_height", 0);
  const bl::VarId last_low_at = t->variable("last_low_at", 0);
  const bl::VarId lows = t->variable("lows", 0);
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const Ns lead = ns(p.hold_lead_s);
  const Value span = to_value(p.crossable_gap_span_m, units::kPosition);
  const Value reach = to_value(farthest_search_offset(p), units::kPosition);
  auto start = [=](Api& api) {
    api.set_var(pending, 1);
    if (api.var(active) == 0) {
      api.set_var(active, 1);
      api.output(active_out, 1);
    }
  };
  auto finish = [=](Api& api) {
    api.set_var(active, 0);
    api.set_var(retreating, 0);
    api.set_var(pending, 0);
    api.set_var(tried, 0);
    api.set_var(ahead, 0);
    api.set_var(behind, 0);
    api.set_var(lows, 0);
    api.output(active_out, 0);
  };
  // A third foothold too low, on one line with the last two, falling ahead at a decline's
  // grade: a slope.
  auto on_decline = [=](Api& api, Value at, Value height) -> bool {
    const auto grade = [](Value from_at, Value from_height, Value to_at, Value to_height) {
      return static_cast<double>(from_height - to_height) / static_cast<double>(to_at - from_at);
    };
    const auto a_at = static_cast<Value>(api.var(low_at));
    const auto b_at = static_cast<Value>(api.var(last_low_at));
    if (api.var(lows) < 2 || at == b_at || b_at == a_at) return false;
    const double first = grade(a_at, static_cast<Value>(api.var(low_height)), b_at,
                               static_cast<Value>(api.var(last_low_height)));
    const double second = grade(b_at, static_cast<Value>(api.var(last_low_height)), at, height);
    const auto on_slope = [&](double g) {
      return g >= params.decline_min_grade && g <= params.decline_max_grade;
    };
    return on_slope(first) && on_slope(second) &&
           std::abs(first - second) <= params.decline_grade_spread;
  };
  // The next target from what the search knows (0: none is worth stepping to).
  auto next_target = [=](Api& api) -> Value {
    const Value a = static_cast<Value>(api.var(ahead));
    const Value b = static_cast<Value>(api.var(behind));
    // The untried targets that could still pair with the other side's ground.
    std::array<Value, kSearchTargets> open{};
    bool open_ahead = false;
    bool open_behind = false;
    for (int n = 0; n < kSearchTargets; ++n) {
      if ((api.var(tried) & (1 << n)) != 0) continue;
      const Value x = to_value(search_offset(params, n), units::kPosition);
      if (x > 0 && (a != 0 || (b != 0 && x - b > span))) continue;
      if (x < 0 && (b != 0 || (a != 0 && a - x > span))) continue;
      open[static_cast<std::size_t>(n)] = x;
      open_ahead = open_ahead || x > 0;
      open_behind = open_behind || x < 0;
    }
    // A side with no ground found and none left to find: nothing to cross to, or from.
    if ((a == 0 && !open_ahead) || (b == 0 && !open_behind)) return 0;
    for (const Value x : open) {
      if (x != 0) return x;
    }
    return 0;
  };
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t idx = stage_index(api, stage);
    const bool boundary = idx != api.var(last_stage);
    api.set_var(last_stage, idx);
    // One result per step: once the next step is decided, the rest of this one is not.
    const bool deciding = api.var(active) == 0 || api.var(pending) == 0;
    bool miss = api.received(hole) && api.read(hole) != 0 && deciding;
    bool found = false;
    const double expected = expected_ground(api.var(ground) * units::kPosition);
    // While searching, a foot on the hole's edge (lower than the ground, by less than a
    // drop) is none either: loaded, it would slide into the hole.
    const double drop = api.var(active) != 0 && api.var(retreating) == 0
                            ? params.edge_foothold_drop_m
                            : params.hole_depth_m;
    const double height = api.read(foothold) * units::kPosition;
    const bool low = api.received(foothold) && height < expected - drop;
    const Value at = static_cast<Value>(api.var(stepping));
    const bool slope = low && api.var(retreating) == 0 && on_decline(api, at, api.read(foothold));
    if (api.received(foothold) && deciding) {
      if (slope && api.var(active) != 0) {
        api.set_var(ground, api.read(foothold));
        finish(api);  // the foot stands on the slope
      } else if (low && api.var(retreating) == 0) {
        miss = true;
      } else {
        api.set_var(ground, api.read(foothold));
        found = api.var(active) != 0;
      }
    }
    // Where the search found ground too low, for the next step's decline check.
    if (low && api.var(retreating) == 0 && !slope) {
      api.set_var(low_at, api.var(last_low_at));
      api.set_var(low_height, api.var(last_low_height));
      api.set_var(last_low_at, at);
      api.set_var(last_low_height, api.read(foothold));
      api.set_var(lows, std::min<std::int32_t>(api.var(lows) + 1, 2));
    }
    const Value here = static_cast<Value>(api.var(stepping));
    if (api.received(retreat)) {
      api.set_var(retreating, 1);
      api.set_var(shifted, api.read(retreat));
      start(api);
    } else if (api.var(retreating) != 0) {
      if (miss) start(api);  // no ground where it stood: the same step again
      if (found) finish(api);
    } else if (miss || found) {
      if (found && here > 0) api.set_var(ahead, here);
      if (found && here < 0) api.set_var(behind, here);
      if (miss && here == api.var(ahead)) api.set_var(ahead, 0);  // it slipped off
      if (miss && here == api.var(behind)) api.set_var(behind, 0);
      if (miss) api.output(missed, here);
      const Value a = static_cast<Value>(api.var(ahead));
      const Value b = static_cast<Value>(api.var(behind));
      const Value x = next_target(api);
      if (found && here == 0) {
        finish(api);  // ground where the hole was: found
      } else if (a != 0 && b != 0 && a - b <= span) {
        // Ground on both sides, the hole between them narrow enough: cross it.
        if (found && here == a) {
          finish(api);
        } else {
          api.set_var(shifted, a);
          start(api);
        }
      } else if (miss && here >= reach) {
        start(api);  // nothing at the farthest target: the cliff sensor's retreat follows
      } else if (x != 0) {
        api.set_var(shifted, x);
        start(api);
      } else {
        // Too wide to cross, or nothing ahead within reach: as a miss at the farthest
        // forward target, for the cliff sensor.
        api.output(missed, reach);
        start(api);
      }
    }
    // The shifted target is for the search only: the next normal step goes to the AEP.
    if (api.var(active) == 0 && api.var(shifted) != 0 && !in_recovery(api.read(clock)) &&
        api.read(clock) != 3) {
      api.set_var(shifted, 0);
      api.set_var(stepping, 0);
      api.output(offset, 0);
    }
    if (api.var(active) == 0) return;
    // The new target with the new recovery: moved while the foot is still down, the foot
    // would catch the hole's edge.
    if (boundary && api.var(pending) != 0) {
      api.set_var(pending, 0);
      api.set_var(stepping, api.var(shifted));
      for (int n = 0; n < kSearchTargets; ++n) {
        if (to_value(search_offset(params, n), units::kPosition) == api.var(shifted))
          api.set_var(tried, api.var(tried) | (1 << n));
      }
      api.output(offset, static_cast<Value>(api.var(shifted)));
      api.output(reinit, 1);
    }
    if (in_hold_window(api, stage, lead)) {
      api.output(hold, hold_for_next_boundary(api, stage));
      // A foot that stands (too low) has support, so its step agent does not hold its own
      // oscillator: the re-init must not be followed by the boundary's advance. And a
      // foothold found at the end of the search's step, too late to end the search before
      // this hold, must not advance this leg alone (its tripod mates are held): it waits
      // with them.
      if (api.var(pending) != 0 || api.read(clock) == 2) api.output(hold_own, 1);
    }
  });
  return t;
}

// Cliff virtual sensor (figures 15, 17: a drop of h/4 or more; search for a foothold, back
// up and turn away): find-foothold's farthest forward target (farthest_search_offset ahead
// of the AEP) found no foothold either (no ground, or ground a drop below): nothing within the
// leg's reach ahead. A crevice is not a cliff: the search finds ground ahead first. The
// leg then steps back to where its foot last stood (the *retreat* offset to
// find-foothold, which holds the robot meanwhile) and alerts the body's backup agent
// (avoid-obstacle, its side) once a stage until the robot walks backwards; the
// `<leg>.cliff_stability_first` inhibitor keeps the alert back while any leg searches, this
// one's retreat included (figure 16).
std::shared_ptr<bl::AfsmType> make_cliff(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("cliff");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort missed = t->input("missed");
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort direction = t->input("direction");
  const bl::InPort turn = t->input("turn");
  const bl::OutPort retreat = t->output("retreat");
  const bl::OutPort avoid = t->output("avoid");
  const bl::OutPort active_out = t->output("active");
  const bl::VarId cliff = t->variable("cliff", 0);
  const bl::VarId previous = t->variable("previous_clock", 0);
  const bl::VarId lift_x = t->variable("lift_x", 0);  // where the foot last stood
  const AvoidAlert alert = add_avoid_alert(*t);
  const bl::ParamId side = t->param("side", 1);
  t->param("leg", 0);  // which leg, for the DOT export and the tests
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const Value reach = to_value(farthest_search_offset(p), units::kPosition);
  t->whenever(When::always(), [=](Api& api) {
    if (api.received(clock)) {
      // A recovery that starts from the support (not a search's repeat): the foot stood here.
      if (api.read(clock) == 1 && !in_recovery(api.var(previous))) {
        const double x = model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle);
        api.set_var(lift_x, to_value(x, units::kPosition));
      }
      api.set_var(previous, api.read(clock));
    }
    if (api.received(missed) && api.read(missed) >= reach && api.var(cliff) == 0) {
      api.set_var(cliff, 1);
      api.output(active_out, 1);
      raise_alert(api, alert, api.read(direction));
      const double dir = api.read(direction) < 0 ? -1.0 : 1.0;
      const double back = api.var(lift_x) * units::kPosition -
                          aep(params, api.param(side), api.read(direction), api.read(turn));
      api.output(retreat, to_value(dir * back, units::kPosition));
    }
    const bool alerting =
        keep_alerting(api, alert, api.read(direction), avoid, api.param(side), stage);
    if (api.var(cliff) != 0 && !alerting) {
      api.set_var(cliff, 0);
      api.output(active_out, 0);
    }
  });
  return t;
}

}  // namespace hannibal::controller::agents
