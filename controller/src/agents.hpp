// Internal to controller/: the AFSM types of Hannibal's network (paper §6, §7), split into
// the leg agents (leg_agents.cpp), the legs' rough-terrain agents (rough_terrain_agents.cpp)
// and the body agents (body_agents.cpp), and the helpers they share. describe_network
// (hannibal_network.cpp) instantiates and wires them.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/controller/hannibal_network.hpp"

namespace hannibal::controller::agents {

using Ns = std::int64_t;
inline constexpr Ns kMs = 1'000'000;
// The avoid-obstacle message (figure 15) is the side of the leg that met the hazard (+1
// left, -1 right), times this for an obstacle too large to step over (a cliff: times 1).
inline constexpr std::int32_t kAvoidObstacle = 2;
// A leg's hello (oscillator.hello): at the run's first tick, or later (a restart, a pause).
inline constexpr std::int32_t kHelloAtStart = 1;
inline constexpr std::int32_t kHelloLate = 2;
// The most stage boundaries one advance message carries (a stall of 20 minutes at 0.6 s).
inline constexpr std::int32_t kMaxAdvance = 2000;

inline Ns ns(double s) {
  return static_cast<Ns>(std::llround(s * 1e9));
}
// Times kept in AFSM variables (int32) are milliseconds: 24 days of range.
inline std::int32_t to_ms(behavior::Duration t) {
  return static_cast<std::int32_t>(t.count() / kMs);
}
inline double ms_to_s(std::int32_t ms) {
  return static_cast<double>(ms) * 1e-3;
}
inline double now_s(const behavior::Api& api) {
  return static_cast<double>(api.now().count()) * 1e-9;
}

// Anterior extreme position of a leg for the current direction and turn (m along x from
// the foot's neutral point; side +1 left, -1 right). Backward walking swaps AEP and PEP.
double aep(const ControllerParams& p, int side, behavior::Value direction, behavior::Value turn);
// How much higher the servo puts a foot at `offset` along its stride for the body's
// posture message (the hips' frame pitched nose down by it: the ground lies higher ahead).
double posture_rise(const model::RobotModel& m, int leg, double offset, behavior::Value posture);
// How much higher the servo puts a foot for the roll-level agent's correction (the hips'
// frame rolled by it: the left side, +y, higher for a positive correction).
double roll_rise(const model::RobotModel& m, int leg, behavior::Value roll);
// The foot's height above its nominal stance under that posture (m), from the joint pots
// (the P1 position of figures 12 and 13): positive = higher.
double foot_height(const model::RobotModel& m, int leg, behavior::Value lift, behavior::Value swing,
                   behavior::Value ext, behavior::Value posture);

// Where a step expects the ground (m above the nominal ground): at the last foothold if
// that was lower (stepping down a decline, the next foothold is lower too), else at the
// nominal ground. The step agent, step-in-hole and find-foothold must agree on it.
inline double expected_ground(double last_foothold_m) {
  return std::min(0.0, last_foothold_m);
}

// The common clock's grid (§6.1): every leg's stages start at multiples of the stage.
// The index of the stage `now` is in, and whether it is within `lead` of its end (when a
// leg that must hold the others sends its hold, so that it crosses the bus in time).
inline std::int32_t stage_index(const behavior::Api& api, Ns stage) {
  return static_cast<std::int32_t>(api.now().count() / stage);
}
// The index of the stage `lag` before now was in (0 before the run's start): what a clock
// that comes that late through loops belongs to.
inline std::int32_t stage_index_before(const behavior::Api& api, Ns stage, Ns lag) {
  return static_cast<std::int32_t>(std::max<Ns>(0, api.now().count() - lag) / stage);
}
inline bool in_hold_window(const behavior::Api& api, Ns stage, Ns lead) {
  return stage - api.now().count() % stage <= lead;
}
// What a hold sent now says (hold_stamp): the next boundary, the one the hold window is before.
inline behavior::Value hold_for_next_boundary(const behavior::Api& api, Ns stage) {
  return hold_stamp(stage_index(api, stage) + 1);
}
// Clock 1 or 2: the recovery phase is excited (figure 10).
// An obstacle's face, not the ground: the foot pushed back (push, a magnitude) more than
// twice as hard as it is pushed up. Only an upward load is the ground's: a foot raised
// against a face is pulled down by the face's friction. Any unit, the same for both.
inline bool pushed_from_side(double push, double load) {
  return push > 2.0 * std::max(load, 0.0);
}

inline bool in_recovery(int clock) {
  return clock == 1 || clock == 2;
}

// A leg's heartbeat (failure recognition, one a stage): there (1), or lame (2), and whether
// its foot is down in the stage that begins (+4), so that the others know how a leg that
// then falls silent left its foot.
inline constexpr int kHeartbeatThere = 1;
inline constexpr int kHeartbeatLame = 2;
inline constexpr int kHeartbeatFootDown = 4;

inline bool heartbeat_lame(int beat) {
  return (beat & kHeartbeatLame) != 0;
}

inline bool heartbeat_foot_down(int beat) {
  return (beat & kHeartbeatFootDown) != 0;
}

// Find-foothold's search pattern (figure 13): the target's shift from the AEP at each
// of its kSearchTargets attempts (back, further back, forward, further forward: the
// ground behind the hole first, so that a narrow hole is measured in two steps), and the
// farthest forward of them (the cliff sensor's reach: nothing there, nothing ahead).
inline constexpr int kSearchTargets = 4;
inline double search_offset(const ControllerParams& p, int attempt) {
  static constexpr std::array<double, kSearchTargets> kSteps{-1.0, -2.0, 1.0, 2.0};
  // Per-tick code: no throwing `at`; the index is made non-negative for any attempt.
  const int n = ((attempt % kSearchTargets) + kSearchTargets) % kSearchTargets;
  return kSteps[static_cast<std::size_t>(n)] * p.foothold_search_step_m;
}
inline double farthest_search_offset(const ControllerParams& p) {
  return 2.0 * p.foothold_search_step_m;
}

// Leg agents (leg_agents.cpp), one instance of each per leg.
std::shared_ptr<behavior::AfsmType> make_stage_clock(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_oscillator(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_ground_contact(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_lift(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_swing(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_step(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_support(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_servo(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_coupling(const ControllerParams& p);

// Rough-terrain leg agents (rough_terrain_agents.cpp), figures 12–15.
std::shared_ptr<behavior::AfsmType> make_swing_collision(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_step_high(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_lift_body(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_step_in_hole(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_find_foothold(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_cliff(const ControllerParams& p);

// Fault tolerance (fault_agents.cpp): each leg's failure recognition, every host's peer
// watch, and the gait the body walks with legs out (M; the peer watch's status bits).
std::shared_ptr<behavior::AfsmType> make_failure_recognition(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_peer_watch(const ControllerParams& p);
int five_legged_stages(int commanded, behavior::Value legs_out) noexcept;
// The one leg out (lost or lame) in a peer watch's status, 0..5; -1 for none or several.
int the_leg_out(behavior::Value legs_out) noexcept;
// The fore/aft shift (m, + forward) of every foot with one corner leg out (lost or lame):
// towards that leg's end of the body, `front` or `rear` far; 0 otherwise.
double corner_shift(behavior::Value legs_out, double front, double rear) noexcept;
// The leg that leads the slow wave with one corner leg out (lost or lame): the leg across
// from it, the other leg at that end; -1 otherwise (the most posterior leg in stage 1
// leads, figure 7).
int slow_wave_lead(behavior::Value legs_out) noexcept;
// The turn trim (units::kTurn) the turn agent adds to the commanded turn with legs out:
// away from the side of a middle leg out (lame_trim or lost_trim, ControllerParams'
// lame_turn_trim and lost_turn_trim); 0 otherwise.
behavior::Value five_legged_turn_trim(behavior::Value legs_out, double lame_trim,
                                      double lost_trim) noexcept;

// Body agents (body_agents.cpp).
std::shared_ptr<behavior::AfsmType> make_speed();
std::shared_ptr<behavior::AfsmType> make_activate_phasing(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_broadcast_agent(const std::string& name);
std::shared_ptr<behavior::AfsmType> make_turn(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_spine_level(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_backup(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_lean(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_roll_level(const ControllerParams& p);
std::shared_ptr<behavior::AfsmType> make_corner_shift(const ControllerParams& p);

}  // namespace hannibal::controller::agents
