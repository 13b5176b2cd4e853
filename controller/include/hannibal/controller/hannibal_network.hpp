// Hannibal's behaviour network (paper §6, figures 4–9 and 12), written once for the whole
// robot on the subsumption runtime. Every AFSM is assigned to a host: "body" or one of the
// legs "L1".."R3". The leg and body processes each build the part for their own host;
// every wire between two hosts becomes a bus port and crosses the I²C bus emulator. The
// same description built for all hosts at once is the centralised controller (as on the
// real Hannibal, one processor), used by the in-process mode and by tests.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/model/robot_model.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::controller {

inline constexpr const auto& kLegHosts =
    model::kLegNames;  // host names are node names (model/node.hpp)
inline constexpr std::string_view kBodyHost = "body";

// Fixed-point scales of the 16-bit messages inside the network (paper §2.5: every message
// is a 16-bit integer).
namespace units {
inline constexpr double kPosition = 1e-4;  // m per count: foot targets (±3.2 m)
inline constexpr double kAngle = 3.14159265358979323846 / 32768.0;  // rad per count
inline constexpr double kExtension = 1e-5;                          // m per count: extension joint
inline constexpr double kLoad = 0.01;                               // N per count: strain gauges
inline constexpr double kAnkle = 1e-6;  // m per count: ankle pad compression
inline constexpr double kTurn = 1e-3;   // turn command per count (-1000..1000)
}  // namespace units

inline constexpr double kDegree = 3.14159265358979323846 / 180.0;  // rad

// Saturating conversion of a physical value to a message.
behavior::Value to_value(double x, double lsb) noexcept;

struct ControllerParams {
  model::RobotModel model = model::kHannibal;
  double stage_s = 0.6;  // oscillator clock stage (paper §6.1)
  double tick_s = 0.01;  // control tick
  // How long after a tick its command acts (lockstep.actuation_delay_ticks · tick).
  double actuation_delay_s = 0.01;
  double stride_m = 0.10;  // |PEP - AEP|
  // Ground-contact virtual sensor thresholds (figure 12: ankle, vertical force).
  double contact_ankle_m = 0.0004;
  double contact_load_n = 1.0;
  // Contact is lost only below this fraction of a threshold (hysteresis against flicker).
  static constexpr double kContactReleaseFraction = 0.5;
  // ... and the vertical load at least this fraction of the horizontal force (a foot
  // pressed against an obstacle's face is loaded from the side).
  double contact_side_ratio = 0.25;
  // The step agent decides this long before a stage boundary whether the other legs must
  // hold (the hold message has to cross the bus before the boundary).
  double hold_lead_s = 0.02;
  // How long one hold message inhibits an oscillator's advance.
  double hold_period_s = 0.05;
  // The step agent pushes a foot this far below the nominal stance looking for ground.
  double step_search_depth_m = 0.05;
  // The swing reaches the AEP this many stages after stage 1 starts, before the step agent
  // lowers the foot (a foot lowered while it still swings catches small obstacles).
  double swing_stages = 1.5;
  // The swing is at its target when the swing pot is this close to it.
  double arrived_tolerance_m = 0.008;
  // The step agent's profile (fraction of stage 2 when lowering starts; how long before the
  // end of stage 2 the foot reaches the nominal ground).
  double step_lower_from = 0.5;
  double touchdown_lead_s = 0.03;
  // It approaches the ground from this high over this long (a slow touch-down does not
  // bounce), and searches below it at this speed.
  double approach_m = 0.004;
  double approach_s = 0.05;
  double search_speed_m_s = 0.1;
  // A foot that touches down within this of the nominal ground stands on the nominal
  // ground; beyond it, on what it found (pressed this much further to load it).
  double flat_ground_tolerance_m = 0.008;
  double foothold_preload_m = 0.002;
  // Rough terrain (§7.1, figures 13, 14, 17), h = model.clearance = 0.10 m.
  double collision_force_n = 1.5;      // swing collision: horizontal force against the swing
  double high_step_height_m = 0.045;   // step-high: the foot up to just over h/3 (figure 17)
  double step_high_retract_m = 0.015;  // step-high first backs the foot off the obstacle
  double small_obstacle_m = 0.036;     // h/3 and a margin: colliding above it recruits lift-body
  double recruit_period_s = 0.1;       // a colliding step-high re-sends its request this often
  double lift_body_m = 0.04;           // lift-body raises the body this much (to 5h/6 with it)
  double lift_body_rate_m_s = 0.15;    // how fast
  double lift_body_hold_s = 1.5;       // and keeps it up this long after the last request
  double avoid_after_s = 0.2;       // step-high blocked at its top this long: too large (figure 15)
  double blocked_headway_m = 0.02;  // ... blocked: the foot got no further than this
  // A foot that step-high cannot raise any further below its top (no higher by
  // arrived_tolerance_m for this long) is as high as it goes: a collision there is blocked
  // too. (The corner it would lift is what the body rests on: with L2 lame on the rough
  // course, L3 at the 3-cm block, pressed against its face, held every clock for 30 s.)
  double step_high_stall_s = 1.0;
  // The backup agent walks backwards this many support strokes (M-2 stages each: every
  // gait backs up as far and turns as much; 8 stages of the tripod) ...
  double backup_strokes = 4;
  double backup_turn = 0.5;  // turning away this sharply (turn command units)
  // ... and from an obstacle too large to step over (a gentler turn: at 0.5 the stride of
  // the side turned towards is none, and the robot hardly moved back from the face).
  double backup_obstacle_strokes = 4;
  double backup_obstacle_turn = 0.25;
  // h/4 below the expected ground: step-in-hole, and a foothold found that deep is none
  // (find-foothold searches on; at the farthest target, a cliff).
  double hole_depth_m = 0.025;
  double hole_confirm_s = 0.15;  // ... for this long (a lower step is found sooner)
  // While find-foothold searches, a foothold more than this below the expected ground is a
  // foot resting on the hole's edge (a foot whose centre is over the hole sits on the
  // corner, lower; loaded, it slides in): none, the search goes on (figures 13, 17).
  double edge_foothold_drop_m = 0.008;
  double foothold_search_step_m = 0.035;  // find-foothold moves the target this far, then 2x
  double search_lift_first_s = 0.25;      // and lifts the foot this long before it swings
  // A hole whose nearest ground behind and ahead (the search's targets, 3.5 cm apart) are
  // at most this far apart is crossed: figure 17's gap of up to 3/4 stride. The targets
  // bound a 7 cm gap within 10.5 cm and a 12 cm one beyond it; a wider hole, or one with no
  // ground ahead within the leg's reach, is treated as a cliff.
  double crossable_gap_span_m = 0.105;
  // A decline is not a hole (figure 17: 5-20 deg, lean back). On a 20 deg decline the first
  // foothold past its edge lies h/4 below the flat 7 cm on. Three footholds of the search,
  // all too low, whose heights fall ahead evenly (the two grades within decline_grade_spread
  // of each other) at a grade between these (figure 17's range, widened by the pots' error
  // under a pitched body) are a slope: the third is the ground. Below a cliff the ground
  // is level, and a foot on its corner is no point of a line through the lower ground.
  double decline_min_grade = 0.07;  // tan 4 deg
  double decline_max_grade = 0.47;  // tan 25 deg
  double decline_grade_spread = 0.08;

  // Posture on slopes (paper §2.2, §2.3, §7, figure 17). Angles in rad, pitch in REP 103
  // (positive = nose down). The spine agent keeps the legs vertical: it turns the spine
  // (and, through the posture message, the legs with it) by legs_vertical_gain_per_s rad
  // per second per rad of the legs' pitch in the world beyond the dead band.
  double legs_vertical_gain_per_s = 3.0;
  double legs_vertical_dead_band = 0.5 * kDegree;
  // While a leg is lame the body's pitch is the fault's as much as the ground's: a limp
  // extension collapses its corner under load within 0.2 s (the body pitched 17° to 29°), and
  // the agent, turning the spine after it with the legs that carry the body unable to follow
  // the posture message, pitched the body further (the spine at its stop, 26°: R3's limp
  // extension at 5.5, 7.5 and 10 s fell nose up). When a leg turns lame the spine goes back to
  // where it was before (its target low-passed over spine_settled_s: what the slope asked for),
  // and while a leg is lame it turns at lame_spine_gain times legs_vertical_gain_per_s, which
  // still levels the legs on a slope within a few seconds. Measured on R3's limp extension at
  // 5.5, 7.5 and 10 s and L1's on the rough course at 10 and 25 s: at the full gain after the
  // reset 2 of the 5 fell (on their backs), held there (gain 0) L1's at 10 s on the course
  // fell at the blocks, and brought back to zero instead of where it had settled both on the
  // course fell.
  double spine_settled_s = 2.0;
  double lame_spine_gain = 0.1;
  // The lean agent (figure 17): the ground's pitch under the body, low-passed over
  // slope_filter_s, starts a lean when the slope reaches lean_onset (5°: no lean below)
  // and ends it when the slope falls under lean_release (the hysteresis that stops it
  // chattering at the threshold). It leans forward (nose down relative to the slope) on
  // an incline and back on a decline, by these angles, reached at lean_rate_per_s.
  double slope_filter_s = 1.0;
  double lean_onset = 5.0 * kDegree;
  double lean_release = 4.0 * kDegree;
  double lean_forward = 4.0 * kDegree;
  double lean_back = 4.0 * kDegree;
  double lean_rate_per_s = 4.0 * kDegree;
  // The posture message (spine + lean) is resent only when it moved by this much.
  double posture_step = 0.1 * kDegree;

  // Fault tolerance on (failure recognition, the peer watch's verdicts). Off only in the
  // controller unit tests' rigs, which hold the joint pots by hand (a leg whose joints
  // never follow its commands is lame) and often run one leg alone (its peers are silent).
  bool fault_tolerance = true;
  // Failure recognition, on each leg's own host (paper §2.3, §3: complementary sensors and
  // failure recognition). A joint whose pot stays further than joint_error_* from its
  // command for failure_persist_s in a row while the leg walks (locked, limp, or a stuck
  // pot) makes the leg lame; a lame leg whose joints follow within half that for
  // recover_s rejoins. A foot pushed from the side (collision_force_n) stops the count,
  // except the swing joint's in the support stroke away from an obstacle's face (a
  // locked swing joint drags its foot sideways the whole support) and a lift's below its
  // command in the recovery with the foot loaded from below as much (a limp lift drags its
  // foot on the ground). Measured on the shipped scenarios, a healthy joint is off by more
  // than these for at most 0.2 s (lift), 0.41 s (swing: a foot stopped by an obstacle)
  // and 0.3 s (extension) in a row; a lift locked mid-walk, for about 1 s.
  double joint_error_lift = 0.02;        // rad
  double joint_error_swing = 0.2;        // rad
  double joint_error_extension = 0.015;  // m
  double failure_persist_s = 0.5;
  double recover_s = 1.0;
  // The ankle and the F1 load sensor each say whether the foot is loaded; where they
  // disagree, the phase (support: on the ground; stage 1 after lift-off: in the air) is
  // the third vote. A sensor outvoted for this long (a leaky count) is masked, and the
  // ground-contact sensor uses its complement alone.
  double sensor_persist_s = 1.0;
  // Where the phase cannot say (a foot searching for a foothold, figure 13, re-initialised
  // before its stage 2 can be held), a searching foot pushed sideways by at least this
  // force touches something: the sensor that says it is not loaded is outvoted. Neither
  // vote counts for a foot raised at an obstacle's face (step-high, figure 14).
  double touching_force_n = 1.0;
  // A joint pot is checked against what a joint can do: a reading that moved further since
  // its last change than pot_speed_margin times the joint's largest velocity allows (plus
  // pot_slack_angle / pot_slack_extension of sensor noise and quantisation) is a jump. A
  // jump adds 4 votes, a plausible change takes one away; at 4 * pot_persist_s / tick_s
  // votes the pot is masked: the leg's readers take its servo command instead (the joint
  // follows its command while the leg is not lame), and it no longer counts in the
  // actuator check. Measured on the shipped scenarios, a healthy joint moves at most 1.05
  // times its largest velocity over a tick (a foot's impact), and no pot is masked.
  double pot_speed_margin = 1.5;
  double pot_slack_angle = 0.01;       // rad
  double pot_slack_extension = 0.002;  // m
  double pot_persist_s = 0.5;
  // A masked sensor is still voted on (a contact sensor against its complement and the
  // phase, a pot for its jumps), its votes capped at the masking count; it is believed again
  // once they have fallen to this fraction of it: a fault that cleared (2 s of agreeing
  // readings for a contact sensor: for a dead one both loaded, about 4 s of tripod walking;
  // for one stuck on both unloaded late in stage 1, about 17 s; 1 s of plausible changes
  // for a pot). Only what a faulty sensor would
  // not say takes its votes away (a dead one loaded with its complement, one stuck on
  // unloaded, a noisy pot still), so one still faulty is not believed again.
  double unmask_votes_fraction = 0.5;
  // A lame leg is held lifted clear this far above its nominal stance at its neutral point,
  // its extension drawn in fully (lame_pose: with an extension that stays out, a limp one
  // hanging at its stop, the lift raises the foot that high all the same).
  double lame_lift_m = 0.05;
  // With a leg out the body is levelled in roll: the roll beyond the dead band is
  // integrated at this gain into a correction of at most roll_level_max. The verdict comes
  // while a corner sunk on a limp extension still rolls the body: at 2/s the correction of
  // that roll (R1's at 7.5 s: 8 deg), lengthening the right legs' feet on the ground, with
  // the corner shift levered the body past level as the corner came up, onto its back
  // (roll +8 -> -11 deg, pitch +20 -> -40 deg); at 1/s it is not (20.5 deg at most).
  double roll_level_dead_band = 1.0 * kDegree;
  double roll_level_gain_per_s = 1.0;
  double roll_level_max = 12.0 * kDegree;
  // A corner leg out (lame or lost) leaves no foot at that end of its side, and with the
  // centre of mass at the body's centre no gait keeps it inside the support: the slow wave
  // (one leg in the air at a time) has it on an edge of the polygon whenever the other
  // leg at that end lifts, and the five-legged gait 3.3 cm outside. The body shifts every
  // foot towards that end (the feet back for a rear leg: the body forward over them;
  // corner_shift_rear_m, corner_shift_front_m), at corner_shift_rate_m_s, broadcast in
  // steps of corner_shift_step_m: with the slow wave and a corner leg out the centre of
  // mass is then 3.4 cm inside the support polygon (feet at their neutral points plus the
  // stroke), front or rear alike. The swing joint reaches 10 cm fore/aft; a 4 cm shift and
  // half the stride reach 9 cm. The front shift needs the slow wave led by the leg across
  // from the leg out (the activate-phasing agent): led by the most posterior leg, its first
  // period had the centre of mass outside whatever the shift (no shift: on the front edge
  // as the other front leg lifted, 0 and 2 cm forward fell; 4 cm: behind the rear edge as
  // a rear leg lifted). Measured (flat, tripod, 20 s; a lift or swing joint of L1 or R1
  // locked at 11 onsets from 5 to 10 s or limp at 3, R1's stuck pots, L1's limp extension,
  // L1 killed, each at 5 and 10 s: 62 runs): led by the most posterior leg, unshifted, 31
  // fell; led by the leg across, 4 cm forward, 1 (L1's lift limp at 5 s). On the 26 runs
  // at the fault campaign's onsets (5, 5.5, 6.2, 7, 10 s), 1 / 2 / 2.5 / 3 / 3.5 / 4 cm:
  // 3 / 2 / 0 / 1 / 0 / 0 fell.
  double corner_shift_rear_m = 0.04;
  double corner_shift_front_m = 0.04;
  double corner_shift_rate_m_s = 0.15;
  double corner_shift_step_m = 0.001;
  // Walking on five legs the robot turns towards the leg out (a lame middle leg lifted
  // clear: the side with one foot fewer slips more; a lost one: its frozen foot drags that
  // side back before the verdict). The body has no yaw sense (the inclinometer gives pitch
  // and roll), so the turn agent trims the commanded turn away from that side while a
  // middle leg is out: a stride asymmetry measured on flat ground (Onsets/FiveLeggedOnset.*),
  // in turn-command units (+1 reverses the left stride). Measured (tripod commanded, the 10
  // s after the fault, onsets 5 to 7 s, both lockstep settings): L2's lift locked,
  // +9.2..+17.9° untrimmed, -3.5..+8.1° with 0.12 (the distance 0.47 -> 0.42 m at 5 s); R2
  // killed, the slow wave, -12.5..-19.6° untrimmed, -0.1..-8.8° with 0.45 (it walks a tenth
  // of the stride a stage).
  // A lost leg's trim lasts lost_trim_s after the verdict: it turns back what the frozen
  // foot turned before it (a leg lost but walking on, partitioned from the bus, is turned
  // by it instead: R2 partitioned at 5 s, -3° untrimmed, +10° trimmed over the 15 s after).
  double lame_turn_trim = 0.12;
  double lost_turn_trim = 0.45;
  double lost_trim_s = 7.0;
  // A peer is lost when this many of some other leg's heartbeats (one a stage, 0.6 s) have
  // crossed the bus since the peer's last (a host's own do not count: they never cross
  // it), and it has not spoken for lost_grace_s after that: four stages
  // and the grace after it fell silent. Fewer would detect sooner, but a lossy bus drops
  // a leg's heartbeats several in a row (30 % loss: with three, 17 false losses in 20 s;
  // with five, 5).
  int lost_after_messages = 5;
  double lost_grace_s = 0.3;
  // Faults on behaviour wires (the scenario's `wire` faults; wire_faults.hpp): each host
  // applies those on the wires whose source it runs. Their noise derives from `seed`.
  std::vector<scenario::Fault> wire_faults{};
  std::uint64_t seed = 1;
};

// Names used to talk to a built network (sensors and actuators of each host).
namespace names {
std::string leg_sensor(std::string_view leg, std::string_view what);    // "L1.ankle"
std::string leg_actuator(std::string_view leg, std::string_view what);  // "L1.lift_cmd"
// The actuator that says a behaviour is active on a host: "L1.step_high_active".
std::string behaviour_actuator(std::string_view host, std::string_view behaviour);
inline constexpr std::array<std::string_view, 6> kLegSensors = {"lift_pos", "swing_pos", "ext_pos",
                                                                "load",     "hforce",    "ankle"};
inline constexpr std::array<std::string_view, 5> kLegActuators = {"lift_cmd", "swing_cmd",
                                                                  "ext_cmd", "clock", "recovery"};
inline constexpr std::string_view kBodyGait = "body.gait_cmd";            // M (0 = stand)
inline constexpr std::string_view kBodyDirection = "body.direction_cmd";  // +1 / -1
inline constexpr std::string_view kBodyTurn = "body.turn_cmd";            // units::kTurn
inline constexpr std::string_view kBodyPitch = "body.pitch";              // units::kAngle
inline constexpr std::string_view kBodyRoll = "body.roll";
inline constexpr std::string_view kBodySpinePos = "body.spine_pos";  // spine pot, units::kAngle
inline constexpr std::string_view kBodySpine = "body.spine_cmd";     // actuator, units::kAngle
inline constexpr std::string_view kBodyStages = "body.stages";       // actuator: M in force
// Actuators that say a behaviour is active (non-zero), for the telemetry (behaviour_events):
// a leg's, then the body's (peer_lost is on both).
// `masked` is any of a leg's sensors masked; `ankle_masked`, `load_masked` and `pots_masked`
// say which (a second sensor masked on a leg leaves `masked` as it was).
inline constexpr std::array<std::string_view, 10> kLegBehaviours = {
    "hold",   "find_foothold", "step_high",    "lift_body",   "lame",
    "masked", "peer_lost",     "ankle_masked", "load_masked", "pots_masked"};
inline constexpr std::array<std::string_view, 4> kBodyBehaviours = {"lean", "backup", "peer_lost",
                                                                    "five_legged"};
}  // namespace names

// The behaviours whose activity the telemetry records, in bit order of the behaviours
// masks (bit i: kBehaviours[i]). New behaviours take new bits at the end, so the masks of
// older runs keep their meaning.
inline constexpr std::array<std::string_view, 13> kBehaviours = {
    "hold",   "find_foothold", "step_high",   "lift_body",    "lean",        "backup",     "lame",
    "masked", "peer_lost",     "five_legged", "ankle_masked", "load_masked", "pots_masked"};
// The bit of a behaviour in the masks; kBehaviours.size() for an unknown name.
constexpr std::size_t behaviour_bit(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kBehaviours.size(); ++i)
    if (kBehaviours[i] == name) return i;
  return kBehaviours.size();
}
constexpr bool every_behaviour_has_a_bit() noexcept {
  for (std::string_view b : names::kLegBehaviours)
    if (behaviour_bit(b) >= kBehaviours.size()) return false;
  for (std::string_view b : names::kBodyBehaviours)
    if (behaviour_bit(b) >= kBehaviours.size()) return false;
  return true;
}
static_assert(every_behaviour_has_a_bit() && kBehaviours.size() <= 16,
              "every leg and body behaviour has a bit of the 16-bit behaviours mask");
// The mask bit of each of a host's behaviours (names::kLegBehaviours, kBodyBehaviours).
template <std::size_t N>
constexpr std::array<std::uint16_t, N> behaviour_masks(
    const std::array<std::string_view, N>& behaviours) noexcept {
  std::array<std::uint16_t, N> masks{};
  for (std::size_t i = 0; i < N; ++i)
    masks[i] = static_cast<std::uint16_t>(1U << behaviour_bit(behaviours[i]));
  return masks;
}
inline constexpr auto kLegBehaviourMasks = behaviour_masks(names::kLegBehaviours);
inline constexpr auto kBodyBehaviourMasks = behaviour_masks(names::kBodyBehaviours);

// Stages per period for the three gaits of figure 9 and the re-initialisation table of
// the coupling agents, indexed by leg (L1 L2 L3 R1 R2 R3), relative to L3 = 1.
struct GaitTable {
  int m;
  std::array<int, 6> clock;
};
inline constexpr std::array<GaitTable, 3> kGaits = {{
    {12, {9, 11, 1, 3, 5, 7}},  // slow wave
    {6, {3, 5, 1, 6, 2, 4}},    // ripple
    {4, {1, 3, 1, 3, 1, 3}},    // tripod
}};
// The five-legged gait (fault tolerance, the speed agent's M with one leg lame): the
// recovery still takes two stages, so with five legs and M = 5 two are in the air at a
// time and each strokes S per three stages, two thirds of the tripod's speed (the ripple:
// half). The three feet on the ground are never a stable triangle in every stage with a
// leg missing (two of them hold the centre of mass on a diagonal), so the order of the
// five is the one whose worst support polygon leaves the centre of mass least outside it
// over a period (2.5 cm for a middle leg out, 3.3 cm for a corner; the ripple on the same
// five: 2.8 cm and 4.9 cm). Clocks relative to each other, indexed by the leg out and then
// by leg (L1 L2 L3 R1 R2 R3); the leg out, lifted clear, keeps step with the leg across.
inline constexpr int kFiveLeggedStages = 5;
inline constexpr std::array<std::array<int, 6>, 6> kFiveLegged = {{
    {3, 1, 4, 3, 5, 2},  // L1 out
    {1, 5, 4, 3, 5, 2},  // L2 out
    {1, 4, 2, 3, 5, 2},  // L3 out
    {1, 3, 5, 1, 4, 2},  // R1 out
    {1, 3, 5, 4, 3, 2},  // R2 out
    {1, 3, 5, 4, 2, 5},  // R3 out
}};
// The lame pose of a leg (failure recognition): the foot lifted lame_lift_m above its nominal
// stance at its neutral point, the extension drawn in fully. `extension` is where the
// extension's pot says it is: a joint that does not follow its command (a limp extension
// hangs at its outer stop, a locked one stays where it stopped) would leave the foot lower
// than the pose means, on the ground (a lame leg's foot dragged along for the rest of the
// run), so the lift is raised until the foot is that high with the extension where it is.
model::LegJoints lame_pose(const ControllerParams& p, int leg, double extension) noexcept;

// Clock value for leg `leg` when leg `ref` is at `ref_clock` in gait `m`; 0 for an unknown m.
// The five-legged gait needs the leg out (`out`, 0..5; -1 without one: no such gait).
int coupled_clock(int m, int ref, int ref_clock, int leg, int out = -1) noexcept;

// The activation of a coupling agent (the body's speed agent -> activate-phasing agent ->
// one leg's coupling agent, one 16-bit bus frame): M in bits 0..7 and, with the
// five-legged gait, the leg out + 1 in bits 8..10. The body chooses M = 5 because a leg is
// out, so the leg out travels with it: every leg re-phases with the table the body chose,
// whatever its own host has heard so far. For the other gaits the value is M alone.
struct GaitActivation {
  int m = 0;     // stages per period; 0: none (stand, or not an activation)
  int out = -1;  // the leg out (0..5) of the five-legged gait; -1 otherwise
  friend constexpr bool operator==(const GaitActivation&, const GaitActivation&) = default;
};
inline constexpr int kActivationOutShift = 8;
static_assert(kGaits[0].m < (1 << kActivationOutShift),
              "the largest M (the slow wave's) fits the activation's low byte");
static_assert((6 << kActivationOutShift) + kFiveLeggedStages <= 0x7fff,
              "and the leg out the rest of the positive 16-bit message");
constexpr behavior::Value encode_gait_activation(int m, int out) noexcept {
  const int out_code = m == kFiveLeggedStages && out >= 0 && out < 6 ? out + 1 : 0;
  return static_cast<behavior::Value>(std::max(m, 0) | (out_code << kActivationOutShift));
}
// Strict: a value that encode_gait_activation cannot give (a flipped bit: a leg out with
// another gait, a five-legged gait without one, stray high bits) is no activation (m = 0),
// so a corrupted frame re-phases nothing, as an unknown M never did.
constexpr GaitActivation decode_gait_activation(behavior::Value v) noexcept {
  if (v <= 0) return {};
  const int m = v & ((1 << kActivationOutShift) - 1);
  const int out_code = v >> kActivationOutShift;
  if (out_code > 6 || (out_code != 0) != (m == kFiveLeggedStages)) return {};
  return {m, out_code - 1};
}

// A hold message (the step and find-foothold agents', figures 12, 13) names the boundary it
// is for: the index of the stage that the boundary begins, modulo kHoldStamps, plus one. Over
// a bus with latency a hold can reach some oscillators after that boundary and others (its
// own leg's) before it; an oscillator that has advanced at the boundary when the hold comes
// undoes the advance, so the late copies hold too rather than split the gait.
inline constexpr int kHoldStamps = 8;
constexpr behavior::Value hold_stamp(std::int32_t boundary_stage) noexcept {
  return static_cast<behavior::Value>(boundary_stage % kHoldStamps + 1);
}

// A coupling agent's re-initialisation (figures 8, 9) names the stage it was computed in:
// the clock in bits 0..7, and that stage's index modulo kReinitStamps, plus one, in bits
// 8..11 (0: no stamp, as find-foothold's own re-init has). The receiver adds the boundaries
// its oscillator has advanced at since, so that a re-init the bus delivers after a boundary
// puts the leg where the sender meant it, not a stage behind its peers.
inline constexpr int kReinitStamps = 8;
inline constexpr int kReinitStampShift = 8;
struct Reinit {
  int clock = 0;
  int stage = -1;  // the sender's stage index modulo kReinitStamps; -1: not stamped
};
constexpr behavior::Value encode_reinit(int clock, std::int32_t stage) noexcept {
  return static_cast<behavior::Value>((clock & 0xff) |
                                      ((stage % kReinitStamps + 1) << kReinitStampShift));
}
constexpr Reinit decode_reinit(behavior::Value v) noexcept {
  const int stamp = (v >> kReinitStampShift) & 0xf;
  return {v & 0xff, stamp >= 1 && stamp <= kReinitStamps ? stamp - 1 : -1};
}

// The whole description. Throws behavior::WiringError on a bad description.
behavior::NetworkBuilder describe_network(const ControllerParams& params);

// Convenience: build for one host ("body" or "L1".."R3"), or for all hosts (centralised)
// with cross-host wires either immediate or delayed by a tick (= the distributed timing).
behavior::Network build_for_host(const ControllerParams& params, std::string_view host);
behavior::Network build_centralised(
    const ControllerParams& params,
    behavior::CrossHostWires cross = behavior::CrossHostWires::immediate);

}  // namespace hannibal::controller
