// The body agents of Hannibal's network (paper §6.2, figure 7; steering; the spine that
// keeps the legs vertical, §2.2; the lean on slopes, figure 17).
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
// With a leg out (the peer watch's status) it walks at least the five-legged gait's M
// (fault_agents.cpp), and the commanded gait again when the leg is back. Its `newM`, to the
// activate-phasing agent and on to a coupling agent, carries the leg out with M (the
// activation, encode_gait_activation): the five-legged table is the body's choice, made in
// the same tick as M. A leg out that changes while M stays 5 is a new activation (the legs
// re-phase to the new table) but no new M for the oscillators.
std::shared_ptr<bl::AfsmType> make_speed() {
  auto t = std::make_shared<bl::AfsmType>("speed");
  const bl::InPort gait = t->input("gait");
  const bl::InPort rejoin = t->input("rejoin", {.allow_multiple_drivers = true});
  const bl::InPort legs_out = t->input("legs_out");
  const bl::OutPort m = t->output("M");
  const bl::OutPort new_m = t->output("newM");
  const bl::OutPort five_legged = t->output("five_legged");
  const bl::VarId current = t->variable("M", -1);
  const bl::VarId current_activation = t->variable("activation", -1);
  const bl::VarId commanded = t->variable("commanded", -1);
  const bl::VarId started_ms = t->variable("started_ms", -1);
  const bl::VarId slowed = t->variable("five_legged", 0);
  t->whenever(When::any_received(), [=](Api& api) {
    if (!api.received(gait) && !api.received(legs_out)) return;
    if (api.received(gait)) api.set_var(commanded, api.read(gait));
    if (api.var(commanded) < 0) return;  // no gait yet
    const int stages = five_legged_stages(api.var(commanded), api.read(legs_out));
    const Value v = static_cast<Value>(stages);
    const int is_slowed = v != api.var(commanded) ? 1 : 0;
    if (is_slowed != api.var(slowed)) {
      api.set_var(slowed, is_slowed);
      api.output(five_legged, static_cast<Value>(is_slowed));
    }
    const Value activation = encode_gait_activation(stages, the_leg_out(api.read(legs_out)));
    if (v == api.var(current) && activation == api.var(current_activation)) return;
    // The same M with another leg out re-phases the legs but sends the oscillators no M.
    if (v != api.var(current)) {
      api.set_var(current, v);
      if (api.var(started_ms) < 0) api.set_var(started_ms, to_ms(api.now()));
      api.output(m, v);
    }
    api.set_var(current_activation, activation);
    api.output(new_m, activation);
  });
  // A leg that starts later than the body (a restarted leg process) gets M again, and the
  // activate-phasing agent re-phases every leg so that it joins the running gait. The
  // hellos of the first tick, when every leg starts, are not news; one from a leg that
  // started later is, however soon. The activate-phasing agent asks here too when a start
  // was lost on the bus.
  t->whenever(When::received(rejoin), [=](Api& api) {
    if (api.received(gait) || api.var(current) <= 0 || api.var(started_ms) < 0) return;
    if (api.read(rejoin) != kHelloLate && to_ms(api.now()) - api.var(started_ms) < 100) return;
    api.output(m, static_cast<Value>(api.var(current)));
    api.output(new_m, static_cast<Value>(api.var(current_activation)));
  });
  return t;
}

// Activate-phasing agent (figure 7): on a new M, finds the most posterior leg in stage 1
// and activates its coupling agent (from standing, L3's). With one corner leg out (the
// peer watch's status) the slow wave is led by the leg across from it instead, the other
// leg at that end (slow_wave_lead). The re-phasing leaves the feet where the tripod put
// them (the tripod entering stage 1 at its PEPs, the other at its AEPs), and the first
// period walks out of that. Led by the most posterior leg, with L1 out R3 lifted first,
// the rear edge of the support on L3 and R2 just put down at their AEPs, and R1 four
// stages later, with L2 still waiting at its PEP and the front edge behind the centre of
// mass (L1's lift locked at 5 s fell so at 10 s). Led by the leg across, it lifts while the
// other middle leg is at its AEP, and the rear leg of its tripod after the feet at their
// AEPs have stroked back: with the feet shifted corner_shift_front_m forward the centre of
// mass stays inside the four feet in every stage (from the feet's places, 2.9 cm at least
// in the first period; led by the most posterior leg, 2.3 cm outside).
// A start can be lost on the bus (the one M broadcast or the one activation frame: the
// robot then stood for the whole run). So after a start from standing the agent waits one
// period of the new gait for any leg's stage-1 report; with none it asks the speed agent
// (`restart`, into its `rejoin`) to send M again and starts over from standing. The first
// report disarms it: a walking robot whose clocks are held (rough terrain) is not
// restarted, and a start that gets through costs nothing.
std::shared_ptr<bl::AfsmType> make_activate_phasing(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("activate_phasing");
  const bl::InPort new_m = t->input("newM");
  const bl::InPort legs_out = t->input("legs_out");
  std::array<bl::InPort, 6> stage1{};
  std::array<bl::OutPort, 6> activate{};
  std::array<bl::VarId, 6> seen{};
  for (std::size_t i = 0; i < 6; ++i) {
    stage1[i] = t->input("stage1_" + std::string(kLegHosts[i]));
    activate[i] = t->output("activate_" + std::string(kLegHosts[i]));
    seen[i] = t->variable("stage1_ms_" + std::string(kLegHosts[i]), -1000000);
  }
  const bl::OutPort restart = t->output("restart");
  const bl::VarId pending = t->variable("pending", 0);  // an activation awaiting a stage-1 leg
  const bl::VarId walking = t->variable("walking", 0);
  const bl::VarId start_ms = t->variable("start_ms", -1);  // -1: no start awaits a report
  const bl::VarId start_m = t->variable("start_M", 0);
  t->every_tick();
  const std::int32_t stage_ms = to_ms(bl::seconds(p.stage_s));
  // Most posterior first: rear, middle, front; left before right on a tie.
  static constexpr std::array<std::size_t, 6> kPosterior = {2, 5, 1, 4, 0, 3};
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t now = to_ms(api.now());
    for (std::size_t i = 0; i < 6; ++i) {
      if (api.received(stage1[i])) {
        api.set_var(seen[i], now);
        api.set_var(start_ms, -1);
      }
    }
    if (api.received(new_m)) {
      // The activation goes on to a coupling agent as it came: M with the leg out.
      const Value activation = api.read(new_m);
      const int m = decode_gait_activation(activation).m;
      if (m <= 0) {
        api.set_var(pending, 0);
        api.set_var(walking, 0);
        api.set_var(start_ms, -1);
      } else if (api.var(walking) == 0) {
        api.output(activate[2], activation);  // from standing: L3 leads
        api.set_var(walking, 1);
        api.set_var(start_ms, now);
        api.set_var(start_m, m);
      } else {
        api.set_var(pending, activation);
      }
    }
    if (api.var(start_ms) >= 0 && now - api.var(start_ms) >= api.var(start_m) * stage_ms) {
      api.set_var(start_ms, -1);
      api.set_var(walking, 0);
      api.set_var(pending, 0);
      api.output(restart, 1);
      return;
    }
    if (api.var(pending) <= 0) return;
    // The slow wave with a corner leg out is led by the leg across from it (see above).
    const int lead = decode_gait_activation(static_cast<Value>(api.var(pending))).m == kGaits[0].m
                         ? slow_wave_lead(api.read(legs_out))
                         : -1;
    if (lead >= 0) {
      const auto i = static_cast<std::size_t>(lead);
      if (now - api.var(seen[i]) < stage_ms - 20) {
        api.output(activate[i], static_cast<Value>(api.var(pending)));
        api.set_var(pending, 0);
      }
      return;
    }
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

// Turn agent: relays the body's turn command to the legs on change, trimmed while a middle
// leg is out (the peer watch's status; five_legged_turn_trim): the five legs turn towards
// the leg out, and the trim shortens the stride of the other side. A lame leg's trim lasts
// while it is lame (the five legs keep turning); a lost leg's for lost_trim_s after the
// verdict (its frozen foot turned the robot before it: the slow wave after it walks nearly
// straight). The peer watch sends its status only on change, so a fault-free run never
// hears it and the agent relays the command as it came.
std::shared_ptr<bl::AfsmType> make_turn(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("turn");
  const bl::InPort in = t->input("command");
  const bl::InPort legs_out = t->input("legs_out");
  const bl::OutPort out = t->output("out");
  const bl::VarId last = t->variable("last", -32768);
  const bl::VarId commanded = t->variable("commanded", 0);  // 1: a command has come
  const bl::VarId lost_ms = t->variable("lost_ms", -1);     // when a leg was declared lost
  t->every_tick();
  const double lame_trim = p.lame_turn_trim;
  const double lost_trim = p.lost_turn_trim;
  const std::int32_t lost_trim_ms = to_ms(bl::seconds(p.lost_trim_s));
  const auto limit = to_value(1.0, units::kTurn);
  t->whenever(When::always(), [=](Api& api) {
    if (api.received(in)) api.set_var(commanded, 1);
    if (api.var(commanded) == 0) return;
    const std::int32_t now = to_ms(api.now());
    const Value status = api.read(legs_out);
    const bool lost = (status & 0x3f) != 0;
    if (!lost) {
      api.set_var(lost_ms, -1);
    } else if (api.var(lost_ms) < 0) {
      api.set_var(lost_ms, now);
    }
    const bool lost_trimmed = lost && now - api.var(lost_ms) < lost_trim_ms;
    const Value trim = five_legged_turn_trim(status, lame_trim, lost_trimmed ? lost_trim : 0.0);
    const Value v =
        static_cast<Value>(std::clamp<std::int32_t>(api.read(in) + trim, -limit, limit));
    if (v == api.var(last)) return;
    api.set_var(last, v);
    api.output(out, v);
  });
  return t;
}

// Spine agent (paper §2.2, §2.3): keeps the legs vertical in the world. The six hips sit
// on the spine frame, whose pitch in the world is the inclinometer's body pitch plus the
// spine pot's angle (a positive spine turns the hips' frame nose down relative to the
// body, REP 103). With the feet planted, turning the spine alone would turn the body, not
// the legs: the spine angle therefore also goes to every leg (the lean agent's posture
// message), whose servo changes the legs' lengths so that the legs turn with the spine
// while the body keeps its attitude to the ground. The agent integrates the legs' pitch
// beyond a dead band into the spine angle, so the legs settle upright on any slope; on
// flat ground they are upright at spine 0 and it stays there. A corner that sinks on a lame
// leg pitches the body as a slope would, and the legs that carry it cannot follow the
// posture message: turning the spine after it turned the body further, up to the spine's
// stop. When a leg turns lame (the peer watch's status) the spine goes back to where it had
// settled (spine_settled_s), and while one is lame it turns at lame_spine_gain of the gain.
std::shared_ptr<bl::AfsmType> make_spine_level(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("spine_level");
  const bl::InPort pitch = t->input("pitch");
  const bl::InPort spine_pos = t->input("spine_pos");
  // The peer watch's status: bits 6..11 the lame legs.
  const bl::InPort legs_out = t->input("legs_out");
  const bl::OutPort spine = t->output("spine");
  const bl::VarId target = t->variable("target", 0);
  // The target low-passed over spine_settled_s (units::kAngle / kSettledScale): where the
  // spine was before a transient of a second or so.
  static constexpr std::int32_t kSettledScale = 64;
  const bl::VarId settled = t->variable("settled", 0);
  const bl::VarId was_lame = t->variable("lame", 0);
  t->every_tick();
  // A margin inside the joint's range, so the servo never presses on its stop.
  const double lowest = 0.9 * p.model.spine.min;
  const double highest = 0.9 * p.model.spine.max;
  const double dead_band = p.legs_vertical_dead_band;
  const double step = p.legs_vertical_gain_per_s * p.tick_s;
  const double lame_step = p.lame_spine_gain * step;
  const double alpha = std::clamp(p.tick_s / p.spine_settled_s, 0.0, 1.0);
  t->whenever(When::always(), [=](Api& api) {
    const double legs = (api.read(pitch) + api.read(spine_pos)) * units::kAngle;
    const double err = std::abs(legs) < dead_band ? 0.0 : legs - std::copysign(dead_band, legs);
    const double now = api.var(target) * units::kAngle;
    const double before = api.var(settled) * units::kAngle / kSettledScale;
    // A leg lame: the pitch is the fault's as much as the ground's (spine_settled_s). On the
    // first tick of it, back to where the spine had settled; then at the reduced gain.
    const bool lame = ((api.read(legs_out) >> 6) & 0x3f) != 0;
    double next = std::clamp(now - (lame ? lame_step : step) * err, lowest, highest);
    if (lame && api.var(was_lame) == 0) next = before;
    api.set_var(was_lame, lame ? 1 : 0);
    api.set_var(settled, static_cast<std::int32_t>(std::lround((before + alpha * (next - before)) *
                                                               kSettledScale / units::kAngle)));
    api.set_var(target, to_value(next, units::kAngle));
    api.output(spine, to_value(next, units::kAngle));
  });
  return t;
}

// Lean agent (figure 17): leans the body into a slope. The body stays parallel to the
// ground under the feet (the spine agent turns the legs, not the body), so the
// inclinometer minus the lean this agent commands is the ground's pitch; low-passed, it
// starts a lean at lean_onset and ends it below lean_release. An incline (ground rising
// ahead of the nose: negative pitch) leans the body forward, nose down relative to the
// slope; a decline leans it back. The posture message to every leg is the pitch of the
// hips' frame relative to the ground, spine angle plus lean: each servo raises its foot by
// its fore/aft position times its tangent, which turns the legs with the spine and pitches
// the body by the lean. Sent when it moved by posture_step, and again each second while it
// or the last one sent is that far from zero (a message the bus lost); on flat ground,
// where the spine stays within a step of zero, nothing.
std::shared_ptr<bl::AfsmType> make_lean(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("lean");
  const bl::InPort pitch = t->input("pitch");
  const bl::InPort spine = t->input("spine");
  const bl::OutPort posture = t->output("posture");
  const bl::OutPort leaning = t->output("leaning");
  // The slope estimate keeps kSlopeScale times the message resolution, so that the
  // low-pass filter's small steps are not rounded away.
  static constexpr std::int32_t kSlopeScale = 64;
  const bl::VarId slope = t->variable("slope", 0);  // units::kAngle / kSlopeScale
  const bl::VarId lean = t->variable("lean", 0);    // units::kAngle, + = forward
  const bl::VarId state = t->variable("state", 0);  // +1 forward, -1 back, 0 none
  const bl::VarId sent = t->variable("sent", 0);
  const bl::VarId sent_ms = t->variable("sent_ms", 0);
  t->every_tick();
  const double alpha = std::clamp(p.tick_s / p.slope_filter_s, 0.0, 1.0);
  const double onset = p.lean_onset;
  const double release = p.lean_release;
  const Value forward = to_value(p.lean_forward, units::kAngle);
  const Value back = to_value(-p.lean_back, units::kAngle);
  const auto rate =
      std::max<std::int32_t>(1, to_value(p.lean_rate_per_s * p.tick_s, units::kAngle));
  const auto step = std::max<std::int32_t>(1, to_value(p.posture_step, units::kAngle));
  t->whenever(When::always(), [=](Api& api) {
    const double ground = (api.read(pitch) - api.var(lean)) * units::kAngle;
    const double before = api.var(slope) * units::kAngle / kSlopeScale;
    const double g = before + alpha * (ground - before);
    api.set_var(slope, static_cast<std::int32_t>(std::lround(g * kSlopeScale / units::kAngle)));
    int s = api.var(state);
    if (s == 0 && g <= -onset) s = 1;
    if (s == 0 && g >= onset) s = -1;
    if ((s > 0 && g > -release) || (s < 0 && g < release)) s = 0;
    if (s != api.var(state)) api.output(leaning, s != 0 ? 1 : 0);
    api.set_var(state, s);
    const std::int32_t wanted = s > 0 ? forward : (s < 0 ? back : 0);
    const std::int32_t l = api.var(lean);
    api.set_var(lean, l + std::clamp(wanted - l, -rate, rate));
    const std::int32_t value =
        std::clamp<std::int32_t>(api.read(spine) + api.var(lean), -32768, 32767);
    const std::int32_t now = to_ms(api.now());
    const bool moved = std::abs(value - api.var(sent)) >= step;
    const bool refresh = std::max(std::abs(value), std::abs(api.var(sent))) >= step &&
                         now - api.var(sent_ms) >= 1000;
    if (!moved && !refresh) return;
    api.set_var(sent, value);
    api.set_var(sent_ms, now);
    api.output(posture, static_cast<Value>(value));
  });
  return t;
}

// Roll-level agent (fault tolerance): while the robot walks with a lame leg lifted clear
// (the peer watch's status, and no leg lost: a lost leg may stand on the ground, and the
// body is lifted over it instead), the corner without it sags. The agent integrates the body's roll
// beyond a dead band into a roll correction, broadcast to every leg: each servo raises its
// foot by its sideways position times the correction's tangent (roll_rise), so the legs
// on the low side lengthen and the body comes level. Sent when it moved by posture_step; when every
// leg is back it returns to zero within about half a second.
std::shared_ptr<bl::AfsmType> make_roll_level(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("roll_level");
  const bl::InPort roll = t->input("roll");
  const bl::InPort legs_out = t->input("legs_out");
  const bl::OutPort correction = t->output("correction");
  const bl::VarId target = t->variable("target", 0);  // units::kAngle
  const bl::VarId sent = t->variable("sent", 0);
  t->every_tick();
  const double dead_band = p.roll_level_dead_band;
  const double step = p.roll_level_gain_per_s * p.tick_s;
  const double limit = p.roll_level_max;
  const auto resend = std::max<std::int32_t>(1, to_value(p.posture_step, units::kAngle));
  t->whenever(When::always(), [=](Api& api) {
    const double now = api.var(target) * units::kAngle;
    double next = 0.0;
    const Value out = api.read(legs_out);
    if ((out & 0x3f) == 0 && (out >> 6) != 0) {
      const double r = api.read(roll) * units::kAngle;
      const double err = std::abs(r) < dead_band ? 0.0 : r - std::copysign(dead_band, r);
      next = std::clamp(now + step * err, -limit, limit);
    } else {
      next = now - std::clamp(now, -step * limit, step * limit);
    }
    api.set_var(target, to_value(next, units::kAngle));
    if (std::abs(api.var(target) - api.var(sent)) < resend &&
        !(api.var(target) == 0 && api.var(sent) != 0))
      return;
    api.set_var(sent, api.var(target));
    api.output(correction, static_cast<Value>(api.var(target)));
  });
  return t;
}

// Corner-shift agent (fault tolerance): while one corner leg is out (the peer watch's
// status: lame or lost), every foot is shifted towards that leg's end of
// the body (corner_shift_front_m, corner_shift_rear_m), so that the centre of mass, which the
// missing corner no longer supports, moves away from it (corner_shift). Ramped at
// corner_shift_rate_m_s: the supporting feet move together, and the body with them. Broadcast to
// every leg's servo, swing and support (a fore/aft offset of the foot targets) when it moved by
// corner_shift_step_m; back to zero when the leg is back. The peer watch sends its status only on
// change, so a fault-free run never hears it and nothing is sent.
std::shared_ptr<bl::AfsmType> make_corner_shift(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("corner_shift");
  const bl::InPort legs_out = t->input("legs_out");
  const bl::OutPort shift = t->output("shift");
  const bl::VarId now_at = t->variable("shift", 0);  // units::kPosition
  const bl::VarId sent = t->variable("sent", 0);
  t->every_tick();
  const double front = p.corner_shift_front_m;
  const double rear = p.corner_shift_rear_m;
  const auto rate =
      std::max<std::int32_t>(1, to_value(p.corner_shift_rate_m_s * p.tick_s, units::kPosition));
  const auto step = std::max<std::int32_t>(1, to_value(p.corner_shift_step_m, units::kPosition));
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t wanted =
        to_value(corner_shift(api.read(legs_out), front, rear), units::kPosition);
    const std::int32_t s = api.var(now_at);
    const std::int32_t next = s + std::clamp(wanted - s, -rate, rate);
    api.set_var(now_at, next);
    if (std::abs(next - api.var(sent)) < step && !(next == wanted && next != api.var(sent))) return;
    api.set_var(sent, next);
    api.output(shift, static_cast<Value>(next));
  });
  return t;
}

// Broadcast backup agent (figure 15): on an avoid-obstacle message from a leg (its side,
// +1 left, -1 right) it walks the robot back (against the commanded direction) for a
// number of stages, turning away
// from the obstacle's side, through the direction and turn agents (suppressing the
// commanded values), then restores the commanded direction and turn.
std::shared_ptr<bl::AfsmType> make_backup(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("backup");
  const bl::InPort avoid = t->input("avoid", {.allow_multiple_drivers = true});
  const bl::InPort direction_cmd = t->input("direction_cmd");
  const bl::InPort turn_cmd = t->input("turn_cmd");
  const bl::InPort stages = t->input("M");  // the gait's
  const bl::OutPort direction = t->output("direction");
  const bl::OutPort turn = t->output("turn");
  const bl::OutPort active_out = t->output("active");
  const bl::VarId until_ms = t->variable("until_ms", -1);
  const bl::VarId away = t->variable("turn", 0);
  const bl::VarId commanded_direction = t->variable("commanded_direction", 1);
  const bl::VarId commanded_turn = t->variable("commanded_turn", 0);
  t->every_tick();
  const Value turn_away = to_value(p.backup_turn, units::kTurn);
  const Value obstacle_turn = to_value(p.backup_obstacle_turn, units::kTurn);
  const ControllerParams params = p;
  t->whenever(When::always(), [=](Api& api) {
    if (api.received(direction_cmd)) api.set_var(commanded_direction, api.read(direction_cmd));
    if (api.received(turn_cmd)) api.set_var(commanded_turn, api.read(turn_cmd));
    const std::int32_t now = to_ms(api.now());
    const bool active = api.var(until_ms) >= 0;
    if (!active && api.received(avoid) && api.read(avoid) != 0) {
      // The message's size says what was met (kAvoidObstacle: an obstacle too large to
      // step over, else a cliff), which sets the steps and the turn's sharpness.
      const bool obstacle = std::abs(api.read(avoid)) >= kAvoidObstacle;
      // A support stroke lasts M-2 stages (the tripod's before any M is heard).
      const int m = api.read(stages) > 2 ? api.read(stages) : 4;
      const double strokes = obstacle ? params.backup_obstacle_strokes : params.backup_strokes;
      api.set_var(until_ms, now + to_ms(bl::seconds(strokes * (m - 2) * params.stage_s)));
      const Value turn_by = obstacle ? obstacle_turn : turn_away;
      // Backing up with a positive turn swings the nose to the right (the left stride is
      // the shorter one): away from an obstacle met on the left.
      api.set_var(away, api.read(avoid) > 0 ? turn_by : static_cast<Value>(-turn_by));
      api.output(active_out, 1);
    }
    if (api.var(until_ms) < 0) return;
    if (now >= api.var(until_ms)) {
      api.set_var(until_ms, -1);
      api.output(direction, static_cast<Value>(api.var(commanded_direction)));
      api.output(turn, static_cast<Value>(api.var(commanded_turn)));
      api.output(active_out, 0);
      return;
    }
    api.output(direction, static_cast<Value>(api.var(commanded_direction) < 0 ? 1 : -1));
    api.output(turn, static_cast<Value>(api.var(away)));
  });
  return t;
}

}  // namespace hannibal::controller::agents
