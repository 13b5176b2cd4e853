#include "hannibal/controller/hannibal_network.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include "agents.hpp"

namespace hannibal::controller {

namespace bl = hannibal::behavior;
using bl::Value;

behavior::Value to_value(double x, double lsb) noexcept {
  if (!std::isfinite(x)) return 0;
  const double c = std::round(x / lsb);
  return static_cast<Value>(std::clamp(c, -32768.0, 32767.0));
}

int coupled_clock(int m, int ref, int ref_clock, int leg, int out) noexcept {
  const auto relative = [&](const std::array<int, 6>& clock) {
    const int rc = std::clamp(ref_clock, 1, m);
    const int offset = clock[static_cast<std::size_t>(leg)] - clock[static_cast<std::size_t>(ref)];
    return ((offset + rc - 1) % m + m) % m + 1;
  };
  if (m == kFiveLeggedStages) {
    return out >= 0 && out < 6 ? relative(kFiveLegged[static_cast<std::size_t>(out)]) : 0;
  }
  for (const GaitTable& g : kGaits) {
    if (g.m == m) return relative(g.clock);
  }
  return 0;
}

namespace names {
std::string leg_sensor(std::string_view leg, std::string_view what) {
  return std::string(leg) + "." + std::string(what);
}
std::string leg_actuator(std::string_view leg, std::string_view what) {
  return std::string(leg) + "." + std::string(what);
}
std::string behaviour_actuator(std::string_view host, std::string_view behaviour) {
  return std::string(host) + "." + std::string(behaviour) + "_active";
}
}  // namespace names

namespace {
// The joint pots: the first three leg sensors, in joint order (lift, swing, extension).
constexpr std::span<const std::string_view, 3> kPots(names::kLegSensors.data(), 3);
static_assert(kPots[0] == "lift_pos" && kPots[1] == "swing_pos" && kPots[2] == "ext_pos");
}  // namespace

behavior::NetworkBuilder describe_network(const ControllerParams& p) {
  bl::NetworkBuilder b;
  const auto stage_clock = agents::make_stage_clock(p);
  const auto oscillator = agents::make_oscillator(p);
  const auto ground_contact = agents::make_ground_contact(p);
  const auto lift = agents::make_lift(p);
  const auto swing = agents::make_swing(p);
  const auto step = agents::make_step(p);
  const auto support = agents::make_support(p);
  const auto servo = agents::make_servo(p);
  const auto coupling = agents::make_coupling(p);
  const auto swing_collision = agents::make_swing_collision(p);
  const auto step_high = agents::make_step_high(p);
  const auto lift_body = agents::make_lift_body(p);
  const auto step_in_hole = agents::make_step_in_hole(p);
  const auto find_foothold = agents::make_find_foothold(p);
  const auto cliff = agents::make_cliff(p);
  const auto failure_recognition = agents::make_failure_recognition(p);
  const auto peer_watch = agents::make_peer_watch(p);

  const std::string body(kBodyHost);

  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    const int side = leg[0] == 'L' ? 1 : -1;
    auto on_leg = [&](const char* layer,
                      std::vector<std::pair<std::string, std::int32_t>> params = {}) {
      return bl::AfsmOptions{
          .host = leg, .behavior = {}, .layer = layer, .params = std::move(params)};
    };
    for (std::string_view s : names::kLegSensors)
      b.sensor(names::leg_sensor(leg, s), {.host = leg});
    for (std::string_view a : {"lift_cmd", "swing_cmd", "ext_cmd", "clock"}) {
      b.actuator(names::leg_actuator(leg, a), {.host = leg});
    }
    b.afsm(leg + ".stage_clock", stage_clock, on_leg("walking"));
    b.afsm(leg + ".oscillator", oscillator, on_leg("walking"));
    b.afsm(leg + ".ground_contact", ground_contact, on_leg("walking"));
    b.afsm(leg + ".lift", lift, on_leg("walking"));
    b.afsm(leg + ".swing", swing, on_leg("walking", {{"side", side}}));
    b.afsm(leg + ".step", step, on_leg("walking", {{"leg", static_cast<std::int32_t>(i)}}));
    b.afsm(leg + ".support", support, on_leg("walking", {{"side", side}}));
    b.afsm(leg + ".servo", servo, on_leg("walking", {{"leg", static_cast<std::int32_t>(i)}}));
    b.behavior(leg + ".coupling", {.layer = "gaits",
                                   .kind = bl::BehaviorKind::agent,
                                   .activation = {.constant = 10,
                                                  .received_min = -30,
                                                  .received_max = 30,
                                                  .threshold = 10,
                                                  .continuance = bl::seconds(0.05)}});
    b.afsm(leg + ".coupling_agent", coupling,
           {.host = leg,
            .behavior = leg + ".coupling",
            .layer = {},
            .params = {{"leg", static_cast<std::int32_t>(i)}}});

    // The hold inhibitor on the common clock's advance (figure 12).
    b.inhibitor(leg + ".hold", leg + ".stage_clock.advance", bl::seconds(p.hold_period_s));
    b.connect(leg + ".stage_clock.advance", leg + ".oscillator.advance");
    for (const char* agent : {".lift", ".swing", ".step", ".support"}) {
      b.connect(leg + ".oscillator.clock", leg + agent + ".clock");
      b.connect(leg + ".oscillator.undo", leg + agent + ".undo");
    }
    b.connect(leg + ".oscillator.clock",
              {leg + ".coupling_agent.own_clock", names::leg_actuator(leg, "clock")});
    b.connect(leg + ".oscillator.stages",
              {leg + ".support.M", leg + ".failure_recognition.stages"});
    b.connect(leg + ".oscillator.stage1", body + ".activate_phasing.stage1_" + leg);
    b.connect(leg + ".oscillator.hello", body + ".speed.rejoin", {.broadcast = true});
    b.connect(leg + ".oscillator.hello", body + ".peer_watch.hello_" + leg, {.broadcast = true});
    for (std::string_view other : kLegHosts) {
      b.connect(leg + ".oscillator.hello", std::string(other) + ".peer_watch.hello_" + leg,
                {.broadcast = true});
    }
    b.connect(names::leg_sensor(leg, "ankle"), leg + ".ground_contact.ankle");
    b.connect(names::leg_sensor(leg, "load"), {leg + ".ground_contact.load", leg + ".step.load"});
    b.connect(names::leg_sensor(leg, "hforce"), leg + ".ground_contact.hforce");
    b.connect(leg + ".ground_contact.contact", leg + ".step.contact");
    // The readers of the joint pots (failure recognition aside): while the recognition has a
    // pot masked, they read its stand-in instead (fault tolerance, below).
    const std::array<std::vector<std::string>, 3> pot_readers = {
        std::vector<std::string>{leg + ".step.lift_pos", leg + ".step_high.lift_pos",
                                 leg + ".step_in_hole.lift_pos"},
        std::vector<std::string>{leg + ".step.swing_pos", leg + ".swing.swing_pos",
                                 leg + ".support.swing_pos", leg + ".cliff.swing_pos",
                                 leg + ".step_high.swing_pos", leg + ".step_in_hole.swing_pos"},
        std::vector<std::string>{leg + ".step.ext_pos", leg + ".step_high.ext_pos",
                                 leg + ".step_in_hole.ext_pos"}};
    for (std::size_t j = 0; j < 3; ++j) {
      for (const std::string& reader : pot_readers[j])
        b.connect(names::leg_sensor(leg, kPots[j]), reader);
    }
    b.connect(leg + ".step.foothold",
              {leg + ".lift.foothold", leg + ".support.foothold", leg + ".step_in_hole.foothold"});
    b.connect(leg + ".swing.x", leg + ".servo.x");
    b.connect(leg + ".support.x", leg + ".servo.x");
    b.connect(leg + ".lift.height", leg + ".servo.height");
    b.connect(leg + ".step.height", leg + ".servo.height");
    b.connect(leg + ".support.height", leg + ".servo.height");
    // Rough terrain (figures 12–14): the leg's own hazards, handled on its own host.
    b.afsm(leg + ".swing_collision", swing_collision,
           on_leg("rough_terrain", {{"leg", static_cast<std::int32_t>(i)}}));
    b.afsm(leg + ".step_high", step_high,
           on_leg("rough_terrain", {{"leg", static_cast<std::int32_t>(i)}, {"side", side}}));
    b.afsm(leg + ".lift_body", lift_body, on_leg("rough_terrain"));
    b.afsm(leg + ".step_in_hole", step_in_hole,
           on_leg("rough_terrain", {{"leg", static_cast<std::int32_t>(i)}}));
    b.afsm(leg + ".find_foothold", find_foothold, on_leg("rough_terrain"));
    b.afsm(leg + ".cliff", cliff,
           on_leg("rough_terrain", {{"leg", static_cast<std::int32_t>(i)}, {"side", side}}));
    b.connect(leg + ".oscillator.clock",
              {leg + ".swing_collision.clock", leg + ".step_high.clock",
               leg + ".step_in_hole.clock", leg + ".find_foothold.clock", leg + ".cliff.clock"});
    b.connect(names::leg_sensor(leg, "hforce"), leg + ".swing_collision.hforce");
    b.connect(names::leg_sensor(leg, "load"), leg + ".swing_collision.load");
    b.connect(names::leg_sensor(leg, "ankle"), leg + ".swing_collision.ankle");
    b.connect(leg + ".swing_collision.collision", leg + ".step_high.collision");
    b.connect(leg + ".swing.arrived", leg + ".step_high.arrived");
    // What the raised foot touches is the obstacle, no foothold (a tick late: a loop).
    b.connect(leg + ".step_high.face", leg + ".step.face", {.delayed = true});
    // Extend-elbow: step-high's height overrides the walking agents' while it is active.
    b.suppressor(leg + ".extend_elbow", leg + ".servo.height", bl::seconds(0.03));
    b.connect(leg + ".step_high.height", leg + ".extend_elbow");
    b.suppressor(leg + ".back_off", leg + ".servo.x", bl::seconds(0.03));
    b.connect(leg + ".step_high.x", leg + ".back_off");
    b.connect(leg + ".lift_body.raise",
              {leg + ".step.raise", leg + ".lift.raise", leg + ".support.raise",
               leg + ".step_high.raise", leg + ".step_in_hole.raise"});
    b.connect(leg + ".ground_contact.contact", leg + ".step_in_hole.contact");
    b.connect(leg + ".step_in_hole.hole", leg + ".find_foothold.hole");
    b.connect(leg + ".step_in_hole.on_ground", leg + ".swing_collision.on_ground");
    b.connect(leg + ".find_foothold.reinit", leg + ".oscillator.reinit");
    b.connect(leg + ".find_foothold.offset", {leg + ".swing.offset", leg + ".support.offset"});
    // Figure 17's cliff: a foothold a drop below is none; a target without one is a miss;
    // the cliff sensor sends the leg back to where it stood. The wires into find-foothold
    // are delayed a tick: they close loops (find-foothold re-inits the oscillator that
    // clocks the step and the cliff sensor), and the leg's other loops stay as they were.
    b.connect(leg + ".step.foothold", leg + ".find_foothold.foothold", {.delayed = true});
    b.connect(leg + ".find_foothold.missed", leg + ".cliff.missed");
    b.connect(leg + ".cliff.retreat", leg + ".find_foothold.retreat", {.delayed = true});
    b.connect(leg + ".find_foothold.hold_own", leg + ".hold", {.delayed = true});
    // Figure 15/16: a leg blocked by a large obstacle alerts the backup agent, unless a leg
    // is still searching for a foothold (the inhibitor, fed by every find-foothold's hold).
    b.inhibitor(leg + ".stability_first", leg + ".step_high.avoid", bl::seconds(p.hold_period_s));
    b.connect(leg + ".step_high.avoid", body + ".backup.avoid");
    // ... and so does a leg over a cliff (figure 17), with the same priority.
    b.inhibitor(leg + ".cliff_stability_first", leg + ".cliff.avoid", bl::seconds(p.hold_period_s));
    b.connect(leg + ".cliff.avoid", body + ".backup.avoid");
    // Which behaviours are active, for the telemetry (behaviour_events).
    for (std::string_view what : names::kLegBehaviours)
      b.actuator(names::behaviour_actuator(leg, what), {.host = leg});
    b.connect(leg + ".step.holding", names::behaviour_actuator(leg, "hold"));
    for (const char* agent : {"find_foothold", "step_high", "lift_body"})
      b.connect(leg + "." + agent + ".active", names::behaviour_actuator(leg, agent));

    // Fault tolerance: the leg's failure recognition and its peer watch. The servo's
    // targets reach the recognition a tick later (the lame pose suppresses them: a loop).
    b.afsm(leg + ".failure_recognition", failure_recognition,
           on_leg("fault_tolerance", {{"leg", static_cast<std::int32_t>(i)}}));
    b.afsm(leg + ".peer_watch", peer_watch,
           on_leg("fault_tolerance", {{"own_leg", static_cast<std::int32_t>(i)}}));
    b.connect(leg + ".oscillator.clock", leg + ".failure_recognition.clock");
    for (std::string_view sensor :
         {"lift_pos", "swing_pos", "ext_pos", "ankle", "load", "hforce"}) {
      b.connect(names::leg_sensor(leg, sensor),
                leg + ".failure_recognition." + std::string(sensor));
    }
    b.connect(leg + ".failure_recognition.mask",
              {leg + ".ground_contact.mask", leg + ".swing_collision.mask", leg + ".step.mask"});
    // (A tick late: the mask reaches the rough-terrain agents through the contact sensors.)
    b.connect(leg + ".find_foothold.active", leg + ".failure_recognition.searching",
              {.delayed = true});
    b.connect(leg + ".step_high.active", leg + ".failure_recognition.stepping_high",
              {.delayed = true});
    // A masked pot: the recognition's stand-in suppresses it at each reader, a tick late
    // (the stand-in is the servo's command, which the readers' targets make: a loop).
    for (std::size_t j = 0; j < 3; ++j) {
      const std::string pot(kPots[j]);
      const std::string joint = pot.substr(0, pot.find('_'));
      for (const std::string& reader : pot_readers[j]) {
        std::string name = reader;
        std::replace(name.begin(), name.end(), '.', '_');
        const std::string stand_in = leg + ".masked_" + name.substr(leg.size() + 1);
        b.suppressor(stand_in, reader, bl::seconds(0.03));
        b.connect(leg + ".failure_recognition." + joint + "_pot", stand_in, {.delayed = true});
      }
    }
    for (std::string_view joint : {"lift", "swing", "ext"}) {
      const std::string actuator = names::leg_actuator(leg, std::string(joint) + "_cmd");
      b.connect(leg + ".servo." + std::string(joint), actuator);
      b.connect(leg + ".servo." + std::string(joint),
                leg + ".failure_recognition." + std::string(joint) + "_cmd", {.delayed = true});
      // A lame leg's pose overrides the walking targets.
      b.suppressor(leg + ".lame_" + std::string(joint), actuator, bl::seconds(0.03));
      b.connect(leg + ".failure_recognition." + std::string(joint),
                leg + ".lame_" + std::string(joint));
    }
    // ... and it neither holds nor recruits the others.
    for (const char* out : {"step.hold", "find_foothold.hold", "step_high.recruit",
                            "step_high.avoid", "cliff.avoid"}) {
      std::string name = out;
      std::replace(name.begin(), name.end(), '.', '_');
      const std::string inhibitor = leg + ".lame_quiet_" + name;
      b.inhibitor(inhibitor, leg + "." + out, bl::seconds(0.03));
      b.connect(leg + ".failure_recognition.quiet", inhibitor);
    }
    b.connect(leg + ".failure_recognition.lame_active", names::behaviour_actuator(leg, "lame"));
    b.connect(leg + ".failure_recognition.masked_active", names::behaviour_actuator(leg, "masked"));
    for (const char* which : {"ankle_masked", "load_masked", "pots_masked"})
      b.connect(leg + ".failure_recognition." + which + "_active",
                names::behaviour_actuator(leg, which));
    b.connect(leg + ".peer_watch.lost_active", names::behaviour_actuator(leg, "peer_lost"));
    b.connect(leg + ".peer_watch.raise_body", leg + ".lift_body.request");
  }
  // Every leg's heartbeat reaches every peer watch (one broadcast message a stage). The
  // peer watch counts heartbeats, so one the bus lost is sent again (its sender sees no ACK).
  constexpr bl::WireOptions kHeartbeat{.broadcast = true, .resend_unacknowledged = true};
  for (std::string_view leg : kLegHosts) {
    const std::string from = std::string(leg) + ".failure_recognition.heartbeat";
    b.connect(from, body + ".peer_watch.heartbeat_" + std::string(leg), kHeartbeat);
    for (std::string_view other : kLegHosts)
      b.connect(from, std::string(other) + ".peer_watch.heartbeat_" + std::string(leg), kHeartbeat);
  }
  // Inter-leg wires: every step agent can hold every oscillator (one broadcast message),
  // every coupling agent re-initialises every oscillator. A hold the bus lost is sent again:
  // the legs that heard it would wait and the others step on, splitting the gait; a copy
  // that comes after its boundary undoes the advance (hold_stamp).
  constexpr bl::WireOptions kHold{.broadcast = true, .resend_unacknowledged = true};
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    std::vector<std::string> holds;
    holds.reserve(kLegHosts.size());
    for (std::string_view other : kLegHosts) holds.push_back(std::string(other) + ".hold");
    for (const auto& h : holds) b.connect(leg + ".step.hold", h, kHold);
    // ... and undo the boundary's advance where the hold came after it (hold_stamp, in
    // hannibal_network.hpp). Its own leg's copy is in time unless the wire itself is late (a
    // wire fault): a tick late, it closes no loop.
    for (std::string_view other : kLegHosts) {
      const std::string to = std::string(other) + ".oscillator.late_hold";
      if (other == leg) {
        b.connect(leg + ".step.hold", to, {.delayed = true});
      } else {
        b.connect(leg + ".step.hold", to, kHold);
        b.connect(leg + ".find_foothold.hold", to, kHold);
      }
    }
    // A coupling agent re-phases the others once per activation: one the bus lost would
    // leave that leg out of the gait until the next, so it is sent again.
    for (std::string_view other : kLegHosts) {
      b.connect(leg + ".coupling_agent." + std::string(other) + "clock",
                std::string(other) + ".oscillator.reinit", {.resend_unacknowledged = true});
    }
    // A searching leg holds the others (figure 13), and, stability first (figure 16), every
    // leg's avoid-obstacle message until it has a foothold; a colliding one recruits every
    // leg's lift-body agent (figure 14).
    for (std::string_view other : kLegHosts) {
      if (other != leg) {
        b.connect(leg + ".find_foothold.hold", std::string(other) + ".hold", kHold);
      }
      b.connect(
          leg + ".find_foothold.hold",
          {std::string(other) + ".stability_first", std::string(other) + ".cliff_stability_first"},
          kHold);
      b.connect(leg + ".step_high.recruit", std::string(other) + ".lift_body.request",
                {.broadcast = true});
    }
  }

  // The body.
  b.sensor(std::string(names::kBodyGait), {.host = body});
  b.sensor(std::string(names::kBodyDirection), {.host = body});
  b.sensor(std::string(names::kBodyTurn), {.host = body});
  b.sensor(std::string(names::kBodyPitch), {.host = body});
  b.sensor(std::string(names::kBodyRoll), {.host = body});
  b.actuator(std::string(names::kBodySpine), {.host = body});
  b.actuator(std::string(names::kBodyStages), {.host = body});
  auto on_body = [&](const char* layer) {
    return bl::AfsmOptions{.host = body, .behavior = {}, .layer = layer, .params = {}};
  };
  b.afsm(body + ".speed", agents::make_speed(), on_body("gaits"));
  b.afsm(body + ".activate_phasing", agents::make_activate_phasing(p), on_body("gaits"));
  b.afsm(body + ".direction", agents::make_broadcast_agent("direction"), on_body("steering"));
  b.afsm(body + ".turn", agents::make_turn(p), on_body("steering"));
  b.afsm(body + ".spine_level", agents::make_spine_level(p), on_body("posture"));
  b.connect(std::string(names::kBodyGait), body + ".speed.gait");
  // The body's peer watch tells the speed agent which legs are out (five-legged gait).
  b.afsm(body + ".peer_watch", peer_watch, on_body("fault_tolerance"));
  b.connect(body + ".peer_watch.status",
            {body + ".speed.legs_out", body + ".roll_level.legs_out", body + ".turn.legs_out",
             body + ".corner_shift.legs_out", body + ".activate_phasing.legs_out",
             body + ".spine_level.legs_out"});
  b.connect(body + ".speed.M", {body + ".peer_watch.M", body + ".backup.M"});
  b.actuator(names::behaviour_actuator(body, "peer_lost"), {.host = body});
  b.actuator(names::behaviour_actuator(body, "five_legged"), {.host = body});
  b.connect(body + ".peer_watch.lost_active", names::behaviour_actuator(body, "peer_lost"));
  b.connect(body + ".speed.five_legged", names::behaviour_actuator(body, "five_legged"));
  b.afsm(body + ".roll_level", agents::make_roll_level(p), on_body("fault_tolerance"));
  b.connect(std::string(names::kBodyRoll), body + ".roll_level.roll");
  for (std::string_view leg : kLegHosts)
    b.connect(body + ".roll_level.correction", std::string(leg) + ".servo.roll",
              {.broadcast = true});
  b.afsm(body + ".corner_shift", agents::make_corner_shift(p), on_body("fault_tolerance"));
  for (std::string_view leg : kLegHosts)
    b.connect(body + ".corner_shift.shift",
              {std::string(leg) + ".servo.shift", std::string(leg) + ".swing.shift",
               std::string(leg) + ".support.shift"},
              {.broadcast = true, .resend_unacknowledged = true});
  b.connect(std::string(names::kBodyDirection), body + ".direction.command");
  b.connect(std::string(names::kBodyTurn), body + ".turn.command");
  b.connect(std::string(names::kBodyPitch), body + ".spine_level.pitch");
  b.connect(body + ".spine_level.spine", std::string(names::kBodySpine));
  // M in force to the telemetry; the activation (M with the leg out) to activate-phasing.
  b.connect(body + ".speed.M", std::string(names::kBodyStages));
  b.connect(body + ".speed.newM", body + ".activate_phasing.newM");
  // Delayed: the restart closes a loop (speed -> newM -> activate_phasing), and cutting it
  // here keeps newM within the tick.
  b.connect(body + ".activate_phasing.restart", body + ".speed.rejoin", {.delayed = true});
  // Posture on slopes (§2.2, §2.3, figure 17): the spine agent keeps the legs vertical
  // from the inclinometer and the spine pot; the lean agent adds the lean and broadcasts
  // the hips' frame pitch to every leg's servo.
  b.sensor(std::string(names::kBodySpinePos), {.host = body});
  b.afsm(body + ".lean", agents::make_lean(p), on_body("rough_terrain"));
  b.actuator(names::behaviour_actuator(body, "lean"), {.host = body});
  // The broadcast backup agent (figure 15) sits before the direction and turn agents.
  b.afsm(body + ".backup", agents::make_backup(p), on_body("rough_terrain"));
  b.connect(std::string(names::kBodyDirection), body + ".backup.direction_cmd");
  b.connect(std::string(names::kBodyTurn), body + ".backup.turn_cmd");
  b.suppressor(body + ".backup_direction", body + ".direction.command", bl::seconds(0.03));
  b.suppressor(body + ".backup_turn", body + ".turn.command", bl::seconds(0.03));
  b.connect(body + ".backup.direction", body + ".backup_direction");
  b.connect(body + ".backup.turn", body + ".backup_turn");
  b.actuator(names::behaviour_actuator(body, "backup"), {.host = body});
  b.connect(body + ".backup.active", names::behaviour_actuator(body, "backup"));
  b.connect(body + ".lean.leaning", names::behaviour_actuator(body, "lean"));
  b.connect(std::string(names::kBodySpinePos), body + ".spine_level.spine_pos");
  b.connect(std::string(names::kBodyPitch), body + ".lean.pitch");
  b.connect(body + ".spine_level.spine", body + ".lean.spine");
  for (std::string_view leg : kLegHosts)
    b.connect(body + ".lean.posture",
              {std::string(leg) + ".servo.posture", std::string(leg) + ".step.posture",
               std::string(leg) + ".step_high.posture", std::string(leg) + ".step_in_hole.posture"},
              {.broadcast = true});

  // The body's commands are sent only when they change (the start of a gait is one M and
  // one activation), so one the bus lost would leave the legs on the old value until the
  // next change: the body sends a lost one again, as it does not hear its ACK.
  constexpr bl::WireOptions kCommand{.broadcast = true, .resend_unacknowledged = true};
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    b.connect(body + ".speed.M", {leg + ".oscillator.M", leg + ".peer_watch.M"}, kCommand);
    b.connect(
        body + ".direction.out",
        {leg + ".swing.direction", leg + ".support.direction", leg + ".swing_collision.direction",
         leg + ".step_high.direction", leg + ".cliff.direction", leg + ".lift_body.direction"},
        kCommand);
    b.connect(body + ".turn.out", {leg + ".swing.turn", leg + ".support.turn", leg + ".cliff.turn"},
              kCommand);
    b.connect(body + ".activate_phasing.activate_" + leg, leg + ".coupling_agent.newM",
              {.resend_unacknowledged = true});
  }
  return b;
}

behavior::Network build_for_host(const ControllerParams& params, std::string_view host) {
  return describe_network(params).build(
      {.hosts = {std::string(host)}, .cross_host = bl::CrossHostWires::immediate});
}

behavior::Network build_centralised(const ControllerParams& params,
                                    behavior::CrossHostWires cross) {
  return describe_network(params).build({.hosts = {}, .cross_host = cross});
}

}  // namespace hannibal::controller
