// Fault tolerance (paper §2.3, §3: complementary sensors and failure recognition; §6: a
// broken leg is compensated): each leg recognises its own failures on its own host, every
// host notices a peer that has gone quiet on the bus, and the body walks a slower gait
// while a leg is out.
#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>

#include "agents.hpp"
#include "hannibal/model/kinematics.hpp"
#include "hannibal/model/robot_model.hpp"

namespace hannibal::controller::agents {

namespace bl = hannibal::behavior;
using bl::Api;
using bl::Value;
using bl::When;

namespace {

std::int32_t ticks(const ControllerParams& p, double s) {
  return std::max<std::int32_t>(1, static_cast<std::int32_t>(std::lround(s / p.tick_s)));
}

// The slowest gait a robot with legs out walks at least (kGaits: M per gait).
constexpr int kRippleStages = 6;
constexpr int kSlowWaveStages = 12;
// The clock's stages 1 and 2 are the recovery stroke, from 3 on the support.
constexpr int kFirstSupportStage = 3;
// The joints' order in the recognition's ports (lift, swing, extension).
constexpr std::size_t kLift = 0;
constexpr std::size_t kSwing = 1;
constexpr std::size_t kExtension = 2;
static_assert(kGaits[0].m == kSlowWaveStages && kGaits[1].m == kRippleStages);

}  // namespace

int the_leg_out(Value legs_out) noexcept {
  const unsigned out =
      (static_cast<unsigned>(legs_out) | (static_cast<unsigned>(legs_out) >> 6)) & 0x3fU;
  if (out == 0 || (out & (out - 1)) != 0) return -1;
  return std::countr_zero(out);
}

int five_legged_stages(int commanded, Value legs_out) noexcept {
  if (commanded <= 0) return commanded;
  const int lost = legs_out & 0x3f;
  const int lame = (legs_out >> 6) & 0x3f;
  if (lost == 0 && lame == 0) return commanded;
  // A lost leg holds whatever pose it had (it may drag on the ground): the slow wave, one
  // leg in the air at a time. One lame middle leg is lifted clear: the five-legged gait
  // (kFiveLegged, two legs in the air at a time, S per three stages). A lame corner leg
  // leaves no foot at that end of its side: with two legs in the air the centre of mass
  // leaves the support polygon (a rear leg out: the body tipped back over the middle legs
  // whenever the rear leg left lifted), so the slow wave, with the feet shifted towards
  // that end (corner_shift). More than one: the ripple.
  if (lost != 0) return std::max(commanded, kSlowWaveStages);
  const int out = the_leg_out(legs_out);
  if (out >= 0)
    return std::max(commanded, model::is_corner_leg(out) ? kSlowWaveStages : kFiveLeggedStages);
  return std::max(commanded, kRippleStages);
}

double corner_shift(Value legs_out, double front, double rear) noexcept {
  const int out = the_leg_out(legs_out);
  if (!model::is_corner_leg(out)) return 0.0;
  // A front leg out (L1, R1): the feet forward (by default not at all,
  // corner_shift_front_m); a rear one (L3, R3): back.
  return model::leg_row(out) == 0 ? front : -rear;
}

int slow_wave_lead(Value legs_out) noexcept {
  const int out = the_leg_out(legs_out);
  if (!model::is_corner_leg(out)) return -1;
  // The other leg at that end of the body, which is in the other tripod.
  return model::leg_across(out);
}

Value five_legged_turn_trim(Value legs_out, double lame_trim, double lost_trim) noexcept {
  const int out = the_leg_out(legs_out);
  // Middle legs only: measured there (a corner leg out walks the slow wave with the feet
  // shifted, corner_shift: -4° to +10° over the flat fault campaign).
  if (out != 1 && out != 4) return 0;
  const bool lost = (legs_out & (1 << out)) != 0;
  const double trim = lost ? lost_trim : lame_trim;
  // A positive turn shortens the left stride (turns left): a left leg out turns the robot
  // left, so the trim is negative there.
  return to_value(out < 3 ? -trim : trim, units::kTurn);
}

// Failure recognition of one leg. Its actuators against their commands: a joint whose pot
// stays far from the command it was sent (a locked or limp joint, a stuck pot) while the
// leg walks makes the leg lame. A lame leg holds itself lifted clear at its neutral point
// (suppressing the servo's joint targets) and keeps its step and rough-terrain agents from
// holding or recruiting the others. It rejoins when its joints follow that pose again.
// Its heartbeat, at every stage boundary of the common clock (§6.1: the same sim-time
// grid on every leg, held or not, walking or standing) and when it turns lame or
// recovers, tells every host that it is there and whether it is lame (2) or not (1). Its contact
// sensors against each other: the ankle and the F1 load sensor should agree; where they do not, the
// phase is the third vote, and a sensor outvoted long enough is masked for the ground-contact
// sensor. Its joint pots against what a joint can do: a pot that keeps jumping further
// between two readings than its joint can move (a noisy pot) is masked, its readers get
// the joint's command in its place, and it no longer counts in the actuator check.
std::shared_ptr<bl::AfsmType> make_failure_recognition(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("failure_recognition");
  const bl::InPort clock = t->input("clock", {.type = "clock"});
  const bl::InPort stages = t->input("stages");  // the gait's M (the clock's last value)
  const std::array<bl::InPort, 3> pos = {t->input("lift_pos"), t->input("swing_pos"),
                                         t->input("ext_pos")};
  const std::array<bl::InPort, 3> cmd = {t->input("lift_cmd"), t->input("swing_cmd"),
                                         t->input("ext_cmd")};
  const bl::InPort ankle = t->input("ankle");
  const bl::InPort load = t->input("load");
  const bl::InPort hforce = t->input("hforce");
  // The rough-terrain agents at work: a foot searching for a foothold (figure 13), a foot
  // raised at an obstacle's face (figure 14).
  const bl::InPort searching = t->input("searching");
  const bl::InPort stepping_high = t->input("stepping_high");
  const bl::OutPort heartbeat = t->output("heartbeat");
  const bl::OutPort mask_out = t->output("mask");
  const std::array<bl::OutPort, 3> pose = {t->output("lift"), t->output("swing"), t->output("ext")};
  const bl::OutPort quiet = t->output("quiet");
  const bl::OutPort lame_active = t->output("lame_active");
  const bl::OutPort masked_active = t->output("masked_active");
  // Which: the ankle, the F1 load sensor, any of the pots.
  const bl::OutPort ankle_masked_active = t->output("ankle_masked_active");
  const bl::OutPort load_masked_active = t->output("load_masked_active");
  const bl::OutPort pots_masked_active = t->output("pots_masked_active");
  // A masked pot's stand-in, every tick.
  const std::array<bl::OutPort, 3> pot_in_place = {t->output("lift_pot"), t->output("swing_pot"),
                                                   t->output("ext_pot")};
  const bl::VarId lame = t->variable("lame", 0);
  // The support stage a leg turned lame in: it lifts clear when its clock leaves it (-1: posed).
  const bl::VarId pose_after = t->variable("pose_after", -1);
  // The joints whose count made the leg lame (bit j: joint j), where their pots were then, and
  // which of them have moved since by more than their limit: a lame leg rejoins only when each
  // of them has been seen to move (a joint locked at its lame pose does not, yet is "at" it).
  const bl::VarId failed_joints = t->variable("failed_joints", 0);
  const bl::VarId moved_joints = t->variable("moved_joints", 0);
  const std::array<bl::VarId, 3> pot_at_lame = {t->variable("lift_pot_at_lame", 0),
                                                t->variable("swing_pot_at_lame", 0),
                                                t->variable("ext_pot_at_lame", 0)};
  const std::array<bl::VarId, 3> bad_ticks = {t->variable("lift_bad_ticks", 0),
                                              t->variable("swing_bad_ticks", 0),
                                              t->variable("ext_bad_ticks", 0)};
  const bl::VarId good_ticks = t->variable("good_ticks", 0);
  const bl::VarId mask = t->variable("mask", 0);  // bit 0: ankle masked, bit 1: load
  // Votes against each contact sensor, by what it said when outvoted: unloaded (a dead
  // sensor) or loaded (one stuck on, biased).
  const std::array<bl::VarId, 2> ankle_votes = {t->variable("ankle_unloaded_votes", 0),
                                                t->variable("ankle_loaded_votes", 0)};
  const std::array<bl::VarId, 2> load_votes = {t->variable("load_unloaded_votes", 0),
                                               t->variable("load_loaded_votes", 0)};
  const bl::VarId last_clock = t->variable("last_clock", 0);
  const bl::VarId entered_ms = t->variable("entered_ms", 0);
  const bl::VarId last_stage = t->variable("last_stage", -1);
  const bl::VarId pot_mask = t->variable("pot_mask", 0);  // bit j: joint j's pot masked
  const std::array<bl::VarId, 3> pot_votes = {t->variable("lift_pot_votes", 0),
                                              t->variable("swing_pot_votes", 0),
                                              t->variable("ext_pot_votes", 0)};
  const std::array<bl::VarId, 3> pot_last = {t->variable("lift_pot_last", 0),
                                             t->variable("swing_pot_last", 0),
                                             t->variable("ext_pot_last", 0)};
  const std::array<bl::VarId, 3> pot_moved_ms = {t->variable("lift_pot_moved_ms", -1),
                                                 t->variable("swing_pot_moved_ms", -1),
                                                 t->variable("ext_pot_moved_ms", -1)};
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const std::int32_t persist = ticks(p, p.failure_persist_s);
  const std::int32_t recover = ticks(p, p.recover_s);
  // A disagreement adds 4 votes, an agreement in a known phase takes one away from the
  // votes it answers (both loaded: neither is dead; both unloaded: neither is stuck on): a
  // dead sensor disagrees only while the foot is loaded (half the tripod's period) and
  // still gets there; the brief disagreements of every touch-down and lift-off do not.
  const std::int32_t votes_to_mask = 4 * ticks(p, p.sensor_persist_s);
  const std::array<double, 3> lsb = {units::kAngle, units::kAngle, units::kExtension};
  const std::array<double, 3> limit = {p.joint_error_lift, p.joint_error_swing,
                                       p.joint_error_extension};
  const std::int32_t pot_votes_to_mask = 4 * ticks(p, p.pot_persist_s);
  // The votes are capped at the masking count; a masked sensor is believed again once they
  // have fallen to this.
  const auto unmask_at = [&](std::int32_t to_mask) {
    return static_cast<std::int32_t>(std::lround(p.unmask_votes_fraction * to_mask));
  };
  const std::int32_t votes_to_unmask = unmask_at(votes_to_mask);
  const std::int32_t pot_votes_to_unmask = unmask_at(pot_votes_to_mask);
  const std::array<double, 3> pot_slack = {p.pot_slack_angle, p.pot_slack_angle,
                                           p.pot_slack_extension};
  const std::int32_t tick_ms = to_ms(bl::seconds(p.tick_s));
  const Value ankle_on = to_value(2.0 * p.contact_ankle_m, units::kAnkle);
  const Value load_on = to_value(2.0 * p.contact_load_n, units::kLoad);
  const Value side_push_on = to_value(p.collision_force_n, units::kLoad);
  const Value touching = to_value(p.touching_force_n, units::kLoad);
  // The contact sensors' and the pots' masks: the ground-contact sensor hears the first, the
  // telemetry's `masked` behaviour is either.
  const auto set_masks = [=](Api& api, std::int32_t contact, std::int32_t pots) {
    const std::int32_t was_contact = api.var(mask);
    const bool was_any = was_contact != 0 || api.var(pot_mask) != 0;
    const bool was_pots = api.var(pot_mask) != 0;
    if (contact != was_contact) {
      api.set_var(mask, contact);
      api.output(mask_out, static_cast<Value>(contact));
      if ((contact & 1) != (was_contact & 1)) api.output(ankle_masked_active, contact & 1);
      if ((contact & 2) != (was_contact & 2)) api.output(load_masked_active, (contact & 2) >> 1);
    }
    api.set_var(pot_mask, pots);
    if ((pots != 0) != was_pots) api.output(pots_masked_active, pots != 0 ? 1 : 0);
    if ((contact != 0 || pots != 0) != was_any) api.output(masked_active, was_any ? 0 : 1);
  };
  t->whenever(When::always(), [=](Api& api) {
    const int c = api.read(clock);
    const std::int32_t now = to_ms(api.now());
    const bool is_lame = api.var(lame) != 0;
    if (c != api.var(last_clock)) {
      api.set_var(last_clock, c);
      api.set_var(entered_ms, now);
    }
    // From the first boundary on (at t = 0 the hellos say every leg is there).
    const std::int32_t stage_now = stage_index(api, stage);
    if (stage_now != api.var(last_stage)) {
      // The clock read here is the stage that ends (a tick late); the heartbeat tells
      // whether the foot is down in the stage that begins: its support, or standing (clock
      // 0); a lame leg's is lifted clear. (A hold that keeps the clock at this boundary is
      // not foreseen: a foot held in the air at the end of its recovery says down.)
      const int m = std::max(static_cast<int>(api.read(stages)), kFirstSupportStage);
      const bool down = !is_lame && (c == 0 || !in_recovery(c % m + 1));
      if (api.var(last_stage) >= 0)
        api.output(heartbeat,
                   (is_lame ? kHeartbeatLame : kHeartbeatThere) | (down ? kHeartbeatFootDown : 0));
      api.set_var(last_stage, stage_now);
    }
    // Actuators: how far the worst joint is from what it was sent, in units of its limit.
    // The lame pose: the foot lifted clear by the lift joint and the leg drawn in fully, so
    // that it clears the ground whichever joint failed (a locked lift still draws it up).
    // With its pot masked, the extension is taken to follow (the stand-in's value).
    const double extension = (api.var(pot_mask) & (1 << kExtension)) != 0
                                 ? params.model.extension.min
                                 : api.read(pos[kExtension]) * units::kExtension;
    const model::LegJoints lifted = lame_pose(params, api.param(leg), extension);
    // Each joint's ticks in a row further than its limit from its command while walking;
    // while lame, how far the worst is from the lame pose.
    double worst = 0.0;
    bool failed = false;
    // A foot pushed from the side (an obstacle's face, figure 14) explains its joints'
    // error: the count waits, neither growing nor starting again. Not where the push is the
    // failed joint's own doing:
    // - a lift below its command in the recovery with the foot pushed from below as much (not
    //   pushed_from_side, the swing-collision sensor's test): nothing the foot touches pulls
    //   it down but a face's friction, and a lift gone limp drops the foot onto the ground it
    //   should be clear of, where it drags, pushed back as hard as at a face (with the load
    //   masked: unknown);
    // - the swing joint in the support stroke, unless the foot is held up at a face
    //   (step-high): a swing joint that does not follow drags its foot sideways along the
    //   ground the whole support (the other legs carry the body on).
    const int side = std::abs(api.read(hforce));
    const bool pushed = side > side_push_on;
    const bool lift_dragged = pushed && in_recovery(c) && (api.var(mask) & 2) == 0 &&
                              !pushed_from_side(side, api.read(load));
    const bool swing_dragged = c >= kFirstSupportStage && api.read(stepping_high) == 0;
    for (std::size_t j = 0; j < 3; ++j) {
      const double target = is_lame ? lifted[j] : api.read(cmd[j]) * lsb[j];
      if ((api.var(pot_mask) & (1 << j)) != 0) {
        // Its stand-in: where the joint was sent. The pot itself is no evidence any more.
        api.output(pot_in_place[j], to_value(target, lsb[j]));
        continue;
      }
      const double error = std::abs(api.read(pos[j]) * lsb[j] - target) / limit[j];
      worst = std::max(worst, error);
      const bool sagging = j == kLift && api.read(pos[j]) * lsb[j] < target - limit[j];
      const bool own_push = (lift_dragged && sagging) || (j == kSwing && swing_dragged);
      if (pushed && !own_push) continue;
      const bool bad = params.fault_tolerance && c > 0 && error > 1.0;
      // In the support an extension shorter than sent counts its error (a tick k limits off
      // counts k): a limp extension under load collapses at its stop within 0.2 s, 5 limits
      // off, and the corner sinks with it; 0.5 s of that pitched the body 17° to 29° before
      // it was lame. Not in the recovery: a foot pressed onto the ground it searches below (a
      // dead load sensor on the rough course) is short too, and weighted there turned L2 lame.
      const bool collapsing =
          j == kExtension && c >= kFirstSupportStage && api.read(pos[j]) * lsb[j] < target;
      const std::int32_t weight = collapsing ? static_cast<std::int32_t>(error) : 1;
      api.set_var(bad_ticks[j], bad ? api.var(bad_ticks[j]) + weight : 0);
      if (!is_lame && api.var(bad_ticks[j]) >= persist) {
        failed = true;
        api.set_var(failed_joints, api.var(failed_joints) | (1 << j));
        api.set_var(pot_at_lame[j], api.read(pos[j]));
      }
    }
    if (!is_lame) {
      if (failed) {
        api.set_var(lame, 1);
        // Turned lame in the support, the foot stays down until the stage ends: lifted at
        // once, it left its tripod's two other feet, a line, while the other tripod was in
        // the air (measured with the push from below unexcused in the support too: L3's lift
        // limp at 6.2 s, lame in the support 0.54 s later, fell on its back; so did rear swing
        // joints locked at 5 to 7 s; R3's extension limp at 5 s and L3's at 6.2 s fell before).
        api.set_var(pose_after, c >= kFirstSupportStage ? c : -1);
        api.set_var(good_ticks, 0);
        api.set_var(moved_joints, 0);
        api.output(heartbeat, kHeartbeatLame);
        api.output(lame_active, 1);
      }
    } else {
      // A joint locked where the lame pose puts it seems to follow it: R1's swing locked at
      // 5.5 s, 0.07 rad from the pose, rejoined after recover_s and was lame again 1.2 s later,
      // over and over (7 spells in 20 s, the spine reset each time), and fell. Only a failed
      // joint that has moved since is evidence that it follows (a masked pot is none).
      for (std::size_t j = 0; j < 3; ++j) {
        const int bit = 1 << static_cast<int>(j);
        if ((api.var(failed_joints) & bit) == 0 || (api.var(pot_mask) & bit) != 0) continue;
        if (std::abs(api.read(pos[j]) - api.var(pot_at_lame[j])) * lsb[j] > limit[j])
          api.set_var(moved_joints, api.var(moved_joints) | bit);
      }
      const int must_move = api.var(failed_joints) & ~api.var(pot_mask);
      const bool followed = (api.var(moved_joints) & must_move) == must_move;
      api.set_var(good_ticks, worst < 0.5 && followed ? api.var(good_ticks) + 1 : 0);
      if (api.var(good_ticks) >= recover) {
        api.set_var(lame, 0);
        api.set_var(failed_joints, 0);
        for (const bl::VarId v : bad_ticks) api.set_var(v, 0);
        api.output(heartbeat, kHeartbeatThere);
        api.output(lame_active, 0);
      }
    }
    if (api.var(lame) != 0 && api.var(pose_after) >= 0 && c != api.var(pose_after))
      api.set_var(pose_after, -1);
    if (api.var(lame) != 0) {
      if (api.var(pose_after) < 0) {
        api.output(pose[0], to_value(lifted.lift, units::kAngle));
        api.output(pose[1], to_value(lifted.swing, units::kAngle));
        api.output(pose[2], to_value(lifted.extension, units::kExtension));
      }
      api.output(quiet, 1);
    }
    // Pots: a reading further from the last than the joint can move since is a jump. A masked
    // pot is still checked: one that has stopped jumping is believed again.
    for (std::size_t j = 0; j < 3; ++j) {
      if (!params.fault_tolerance) continue;
      const int bit = 1 << static_cast<int>(j);
      const Value reading = api.read(pos[j]);
      const bool first = api.var(pot_moved_ms[j]) < 0;
      if (!first && reading == api.var(pot_last[j])) continue;
      const double dt_s = ms_to_s(std::max(now - api.var(pot_moved_ms[j]), tick_ms));
      const double moved = std::abs(reading - api.var(pot_last[j])) * lsb[j];
      const double can_move =
          params.pot_speed_margin * params.model.limits(j).max_velocity * dt_s + pot_slack[j];
      api.set_var(pot_last[j], reading);
      api.set_var(pot_moved_ms[j], now);
      if (first) continue;
      api.set_var(pot_votes[j], moved > can_move
                                    ? std::min(api.var(pot_votes[j]) + 4, pot_votes_to_mask)
                                    : std::max(0, api.var(pot_votes[j]) - 1));
      const bool masked = (api.var(pot_mask) & bit) != 0;
      if (!masked && api.var(pot_votes[j]) >= pot_votes_to_mask) {
        set_masks(api, api.var(mask), api.var(pot_mask) | bit);
        api.set_var(bad_ticks[j], 0);
      } else if (masked && api.var(pot_votes[j]) <= pot_votes_to_unmask) {
        set_masks(api, api.var(mask), api.var(pot_mask) & ~bit);
        api.set_var(bad_ticks[j], 0);
      }
    }
    // Contact sensors: the phase says where the foot should be (support: loaded; stage 1
    // after half the stage: in the air; stage 2 held past its end, the clock waiting at the
    // boundary for support: down on the ground; not a foot held up at an obstacle's face),
    // -1 when it cannot say; then a searching foot pushed sideways touches something. The held
    // stage 2 counts because a sensor that denies the foot its contact (a dead load sensor) keeps
    // the leg there and would never be outvoted in support.
    const double since_s = ms_to_s(now - api.var(entered_ms));
    const bool at_a_face = api.read(stepping_high) != 0;
    const int by_phase = c >= 3                                             ? 1
                         : c == 1 && since_s > 0.5 * params.stage_s         ? 0
                         : c == 2 && since_s > params.stage_s && !at_a_face ? 1
                                                                            : -1;
    const bool search_touches =
        api.read(searching) != 0 && !at_a_face && std::abs(api.read(hforce)) > touching;
    const int expected = by_phase < 0 && search_touches ? 1 : by_phase;
    if (!params.fault_tolerance || expected < 0) return;
    const int masked_now = api.var(mask);
    const bool ankle_loaded = api.read(ankle) > ankle_on;
    const bool load_loaded = api.read(load) > load_on;
    if (ankle_loaded != load_loaded) {
      const bool ankle_outvoted = ankle_loaded != (expected == 1);
      const bl::VarId outvoted =
          ankle_outvoted ? ankle_votes[ankle_loaded ? 1 : 0] : load_votes[load_loaded ? 1 : 0];
      // Where the phase says down, the sensor that says unloaded is not outvoted while the
      // other has votes for saying loaded in the air (stuck on, biased): the foot may be
      // unloaded (held over lower ground, or in support on a hill's trough), and a biased
      // ankle on the rough course had the F1 load sensor masked instead of itself; the
      // step agent, believing the ankle alone, then latched each foothold 1.8 cm higher in
      // the air (R2 at 10 s: -116 deg, 48 %; at 25 s: -56 deg, 76 %).
      // (A suspect already masked is discounted: its record protects nothing.)
      const bl::VarId other_loaded = ankle_outvoted ? load_votes[1] : ankle_votes[1];
      const int outvoted_bit = ankle_outvoted ? 1 : 2;
      const int other_bit = 3 - outvoted_bit;
      const bool suspect_says_loaded =
          expected == 1 && api.var(other_loaded) > 0 && (masked_now & other_bit) == 0;
      // With one masked, it is voted on, and the other only where the phase alone says it
      // is wrong: loaded in the air (biased or stuck on: the step agent would believe
      // touches there; not at an obstacle's face), or unloaded in a stage 2 held for its
      // support (dead: the clock would wait for it for ever). Unloaded in support is no
      // evidence on its own (lower ground, a hole searched).
      const bool alone_wrong = (expected == 0 && !at_a_face) || (by_phase == 1 && c == 2);
      if ((masked_now == 0 || (masked_now & outvoted_bit) != 0 || alone_wrong) &&
          !suspect_says_loaded)
        api.set_var(outvoted, std::min(api.var(outvoted) + 4, votes_to_mask));
    } else {
      const std::size_t answered = ankle_loaded ? 0 : 1;
      api.set_var(ankle_votes[answered], std::max(0, api.var(ankle_votes[answered]) - 1));
      api.set_var(load_votes[answered], std::max(0, api.var(load_votes[answered]) - 1));
    }
    const auto outvoted = [&](const std::array<bl::VarId, 2>& votes) {
      return api.var(votes[0]) >= votes_to_mask || api.var(votes[1]) >= votes_to_mask;
    };
    if (masked_now == 0) {
      const int masked = outvoted(ankle_votes) ? 1 : outvoted(load_votes) ? 2 : 0;
      if (masked != 0) {
        set_masks(api, masked, api.var(pot_mask));
      }
      return;
    }
    // The other one too (both masked: the step agent places the foot by position alone);
    // a masked one is believed again once its votes have fallen back: its fault cleared.
    int masked = masked_now;
    if ((masked & 1) == 0 && outvoted(ankle_votes)) masked |= 1;
    if ((masked & 2) == 0 && outvoted(load_votes)) masked |= 2;
    const auto fell_back = [&](const std::array<bl::VarId, 2>& votes) {
      return api.var(votes[0]) <= votes_to_unmask && api.var(votes[1]) <= votes_to_unmask;
    };
    if ((masked_now & 1) != 0 && fell_back(ankle_votes)) masked &= ~1;
    if ((masked_now & 2) != 0 && fell_back(load_votes)) masked &= ~2;
    if (masked != masked_now) {
      set_masks(api, masked, api.var(pot_mask));
    }
  });
  return t;
}

// Peer watch, on every host: which legs are out. Every leg sends a heartbeat at each stage
// boundary of the common clock (failure recognition); a leg is lost when some other leg's
// heartbeats crossed the bus lost_after_messages times since its last, and it still has not
// spoken lost_grace_s later (a message that crossed the bus a tick late is not a loss).
// Only heartbeats that crossed the bus are evidence: a leg's own reaches its peer watch on
// its own host whatever the bus does, and counting it took a live leg for lost whenever a
// loss burst blanked the bus for four stages (a 10-frame burst is more than a stage's
// traffic). Counted per pair, so message order within a tick does not matter; a new M
// restarts the counts but not the verdicts. A lost leg is back with its next heartbeat or
// its hello (a restarted process). Sends `status` on change: bits 0..5 lost legs, 6..11
// lame legs (read on the body only: the speed agent sends the leg out to the legs with M);
// and, while a leg is lost, recruits its host's lift-body agent.
std::shared_ptr<bl::AfsmType> make_peer_watch(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("peer_watch");
  std::array<bl::InPort, 6> beat{};
  std::array<bl::InPort, 6> hello{};
  for (std::size_t i = 0; i < 6; ++i) {
    beat[i] = t->input("heartbeat_" + std::string(kLegHosts[i]));
    hello[i] = t->input("hello_" + std::string(kLegHosts[i]));
  }
  const bl::InPort m_in = t->input("M");
  const bl::OutPort status = t->output("status");
  const bl::OutPort lost_active = t->output("lost_active");
  const bl::OutPort raise_body = t->output("raise_body");
  // since[j][k]: heartbeats from leg k since leg j's last.
  std::array<std::array<bl::VarId, 6>, 6> since{};
  std::array<bl::VarId, 6> overdue_ms{};
  for (std::size_t j = 0; j < 6; ++j) {
    for (std::size_t k = 0; k < 6; ++k)
      since[j][k] =
          t->variable("since_" + std::string(kLegHosts[j]) + "_" + std::string(kLegHosts[k]), 0);
    overdue_ms[j] = t->variable("overdue_ms_" + std::string(kLegHosts[j]), -1);
  }
  const bl::VarId lost = t->variable("lost", 0);
  const bl::VarId lame = t->variable("lame", 0);
  const bl::VarId down = t->variable("foot_down", 0);  // bit j: leg j's foot down at its last
  const bl::VarId sent = t->variable("status", 0);
  const bl::VarId last_m = t->variable("M", 0);
  const bl::ParamId own_leg = t->param("own_leg", -1);  // the host's leg; -1 on the body
  t->every_tick();
  const std::int32_t lost_after = std::max(2, p.lost_after_messages);
  const std::int32_t grace_ms = to_ms(bl::seconds(p.lost_grace_s));
  const bool enabled = p.fault_tolerance;
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t now = to_ms(api.now());
    if (api.received(m_in) && api.read(m_in) != api.var(last_m)) {
      api.set_var(last_m, api.read(m_in));
      for (std::size_t j = 0; j < 6; ++j) {
        for (std::size_t k = 0; k < 6; ++k) api.set_var(since[j][k], 0);
        api.set_var(overdue_ms[j], -1);
      }
    }
    int lost_mask = api.var(lost);
    int lame_mask = api.var(lame);
    int down_mask = api.var(down);
    // A leg's own message first: the heartbeats of one tick count once for each other.
    for (std::size_t j = 0; j < 6; ++j) {
      const int bit = 1 << j;
      if (api.received(beat[j])) {
        const int value = static_cast<int>(api.read(beat[j]));
        lame_mask = heartbeat_lame(value) ? (lame_mask | bit) : (lame_mask & ~bit);
        down_mask = heartbeat_foot_down(value) ? (down_mask | bit) : (down_mask & ~bit);
      } else if (!api.received(hello[j])) {
        continue;
      }
      for (std::size_t k = 0; k < 6; ++k) api.set_var(since[j][k], 0);
      api.set_var(overdue_ms[j], -1);
      lost_mask &= ~bit;
    }
    const std::int32_t own = api.param(own_leg);
    for (std::size_t j = 0; j < 6; ++j) {
      for (std::size_t k = 0; k < 6; ++k) {
        if (k == j || static_cast<std::int32_t>(k) == own || !api.received(beat[k])) continue;
        api.set_var(since[j][k], std::min(api.var(since[j][k]) + 1, lost_after));
        if (api.var(since[j][k]) >= lost_after && api.var(overdue_ms[j]) < 0)
          api.set_var(overdue_ms[j], now);
      }
      if (enabled && api.var(overdue_ms[j]) >= 0 && now - api.var(overdue_ms[j]) >= grace_ms)
        lost_mask |= 1 << j;
    }
    // A lost leg's lameness is forgotten: back, its heartbeat says again.
    lame_mask &= ~lost_mask;
    api.set_var(lost, lost_mask);
    api.set_var(lame, lame_mask);
    api.set_var(down, down_mask);
    // A lost leg holds whatever pose it had: the body is lifted so that a foot it left in
    // the air clears the ground rather than dragging (the lift-body agent, figure 14,
    // recruited). Not one it left down: its leg, rigid, would pin that corner while the
    // others raised the rest (an L1 killed in its support on the rough course pitched the
    // body 37 deg nose down, and it fell).
    if ((lost_mask & ~down_mask) != 0) api.output(raise_body, 1);
    const int now_status = lost_mask | (lame_mask << 6);
    if (now_status == api.var(sent)) return;
    const bool any_lost = lost_mask != 0;
    if (any_lost != ((api.var(sent) & 0x3f) != 0)) api.output(lost_active, any_lost ? 1 : 0);
    api.set_var(sent, now_status);
    api.output(status, static_cast<Value>(now_status));
  });
  return t;
}

}  // namespace hannibal::controller::agents

namespace hannibal::controller {

model::LegJoints lame_pose(const ControllerParams& p, int leg, double extension) noexcept {
  model::LegJoints q = model::lifted_joints(p.model, leg, 0.0, p.model.clearance, p.lame_lift_m);
  q.extension = p.model.extension.min;
  // The foot's height below the hip in the pose; with the extension at `extension` the lift
  // that puts it there (a longer leg raised further).
  const model::Vec3 foot = model::stance_foot_position(p.model, leg, 0.0, p.model.clearance);
  const double below_hip = foot.z + p.lame_lift_m - p.model.hip_position(leg).z;
  const double reach = std::max(extension, p.model.extension.min);
  const double raised = std::asin(std::clamp(below_hip / reach, -1.0, 1.0));
  q.lift = std::clamp(std::max(q.lift, raised), p.model.lift.min, p.model.lift.max);
  return q;
}

}  // namespace hannibal::controller
