// The leg agents of Hannibal's network (paper §6.1, figures 4, 5, 8, 9, 12).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>

#include "agents.hpp"
#include "hannibal/model/kinematics.hpp"

namespace hannibal::controller::agents {

namespace bl = hannibal::behavior;
using bl::Api;
using bl::Value;
using bl::When;

namespace {

// Fore/aft stride of one side under a turn command: positive turns left, so the left
// legs shorten (and at +1 reverse) their stride while the right legs keep theirs.
double side_factor(int side, double turn) {
  if (side > 0) return turn > 0 ? 1.0 - 2.0 * turn : 1.0;
  return turn < 0 ? 1.0 + 2.0 * turn : 1.0;
}

// How high the lift agent raises a foot that stood on `foothold` (m above the nominal
// ground): a step height above it, and never less than a step height above the nominal
// ground (a foot that stood in a dip).
double lifted_height(double foothold, double step) {
  return std::max(foothold, 0.0) + step;
}

// Where a touch latches the foothold (heights relative to the nominal stance; `ground` is
// the ground the step expected: the nominal one, or the last foothold if that was lower).
// Within the flat-ground tolerance of the nominal ground, that ground, also after a step
// down: the body's own sag must not ratchet the stance height. After a step down, never
// below the lower ground: a touch up to the tolerance under it is that ground (a touch read
// late, the foot already pressed down, would otherwise latch each foothold a little deeper
// than the last; so footholds falling by less than the tolerance per step read level), and
// one above it is where the foot is, less the preload (a search stepping back up a decline
// finds each foothold higher than the last by less than the tolerance). Otherwise where the
// foot is, less the preload: something higher, or a step down.
double latched_foothold(const ControllerParams& p, double measured, double nominal_ground,
                        double ground) {
  const double at_foot = measured - p.foothold_preload_m;
  if (std::abs(measured - nominal_ground) < p.flat_ground_tolerance_m) return nominal_ground;
  if (ground < nominal_ground && measured >= ground - p.flat_ground_tolerance_m) {
    return std::max(at_foot, ground);
  }
  return at_foot;
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// Keeps the time at which the leg entered its current clock value, on the common grid.
// An advance the oscillator undid (a late hold, make_oscillator) is forgotten: the leg is
// back in the stage it had, entered when it entered it, and `undone` says so to the
// agent's own clock handler, which then keeps what it set up for that stage.
struct StageTracker {
  bl::InPort clock;
  bl::InPort undo;
  bl::VarId value;
  bl::VarId entered_ms;
  bl::VarId previous;
  bl::VarId entered_before;  // the entered_ms and previous before the last change
  bl::VarId previous_before;
  bl::VarId undone;  // the last change was an undo
};

StageTracker add_stage_tracker(bl::AfsmType& t, const ControllerParams& p) {
  StageTracker s{t.input("clock", {.type = "clock"}),
                 t.input("undo"),
                 t.variable("clock", 0),
                 t.variable("entered_ms", 0),
                 t.variable("previous", 0),
                 t.variable("entered_before", 0),
                 t.variable("previous_before", 0),
                 t.variable("undone", 0)};
  const Ns stage = ns(p.stage_s);
  t.whenever(When::received(s.clock), [=](Api& api) {
    if (api.received(s.undo) && api.read(s.clock) == api.var(s.previous)) {
      api.set_var(s.value, api.var(s.previous));
      api.set_var(s.previous, api.var(s.previous_before));
      api.set_var(s.entered_ms, api.var(s.entered_before));
      api.set_var(s.undone, 1);
      return;
    }
    api.set_var(s.undone, 0);
    api.set_var(s.previous_before, api.var(s.previous));
    api.set_var(s.entered_before, api.var(s.entered_ms));
    api.set_var(s.previous, api.var(s.value));
    api.set_var(s.value, api.read(s.clock));
    // The start of the current stage of the common clock (a re-init may come mid-stage).
    const Ns start = (api.now().count() / stage) * stage;
    api.set_var(s.entered_ms, static_cast<std::int32_t>(start / kMs));
  });
  return s;
}

// What an agent's clock handler sets up for a stage, with the values it had before the last
// entry, so that an undone advance (StageTracker) puts them back: keep() on every entry,
// restore() on an undo.
template <std::size_t N>
struct StageSetup {
  std::array<bl::VarId, N> now;
  std::array<bl::VarId, N> before;
  void keep(Api& api) const {
    for (std::size_t i = 0; i < N; ++i) api.set_var(before[i], api.var(now[i]));
  }
  void restore(Api& api) const {
    for (std::size_t i = 0; i < N; ++i) api.set_var(now[i], api.var(before[i]));
  }
};

template <std::size_t N>
StageSetup<N> add_stage_setup(bl::AfsmType& t,
                              const std::array<std::pair<bl::VarId, const char*>, N>& vars) {
  StageSetup<N> s{};
  for (std::size_t i = 0; i < N; ++i) {
    s.now[i] = vars[i].first;
    s.before[i] = t.variable(std::string(vars[i].second) + "_before", 0);
  }
  return s;
}

}  // namespace

double aep(const ControllerParams& p, int side, Value direction, Value turn) {
  const double dir = direction < 0 ? -1.0 : 1.0;
  return dir * side_factor(side, turn * units::kTurn) * p.stride_m / 2.0;
}

double posture_rise(const model::RobotModel& m, int leg, double offset, Value posture) {
  return (m.hip_position(leg).x + offset) * std::tan(posture * units::kAngle);
}

double roll_rise(const model::RobotModel& m, int leg, Value roll) {
  if (roll == 0) return 0.0;
  const double y = m.hip_position(leg).y + model::side_sign(leg) * m.foot_reach;
  return y * std::tan(roll * units::kAngle);
}

double foot_height(const model::RobotModel& m, int leg, Value lift, Value swing, Value ext,
                   Value posture) {
  const model::LegJoints q{lift * units::kAngle, swing * units::kAngle, ext * units::kExtension};
  const double offset = model::offset_for_swing(m, q.swing);
  return model::forward_kinematics(m, leg, q).z -
         model::stance_foot_position(m, leg, offset, m.clearance).z -
         posture_rise(m, leg, offset, posture);
}

// ---- leg AFSM types -------------------------------------------------------------------

// The common clock of §6.1: every oscillator advances at the same sim-time boundaries, one
// stage (0.6 s) apart. Emits "advance" at each boundary, valued with the boundaries crossed
// since the last one: 1 on every tick grid, more after a stalled controller's jump in time
// (realtime), so that a leg whose peers were silent meanwhile comes back in their phase.
// The hold inhibitor sits on it.
std::shared_ptr<bl::AfsmType> make_stage_clock(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("stage_clock");
  const bl::OutPort advance = t->output("advance");
  const bl::VarId last = t->variable("stage_index", -1);
  const Ns stage = ns(p.stage_s);
  t->every_tick();
  t->whenever(When::always(), [=](Api& api) {
    const std::int32_t idx = stage_index(api, stage);
    if (idx != api.var(last)) {
      if (api.var(last) >= 0)
        api.output(advance, static_cast<Value>(std::clamp(idx - api.var(last), 1, kMaxAdvance)));
      api.set_var(last, idx);
    }
  });
  return t;
}

// The oscillator agent (figure 5): a clock 1..M. Re-initialised by the coupling agents,
// re-timed by the speed agent's M (while walking, from the re-init on), advanced by the
// common clock unless held.
std::shared_ptr<bl::AfsmType> make_oscillator(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("oscillator");
  const bl::InPort advance = t->input("advance");
  // Every leg's holds (step and find-foothold agents), stamped with their boundary.
  const bl::InPort late_hold = t->input("late_hold", {.allow_multiple_drivers = true});
  const bl::InPort m_in = t->input("M");
  const bl::InPort reinit = t->input("reinit", {.type = "clock", .allow_multiple_drivers = true});
  const bl::OutPort clock_out = t->output("clock", {.type = "clock"});
  const bl::OutPort stage1 = t->output("stage1");
  const bl::OutPort hello = t->output("hello");
  const bl::OutPort stages = t->output("stages");  // the M in force (the support agent's S/(M-2))
  const bl::OutPort undo = t->output("undo");      // with the clock: it goes back to what it was
  const bl::VarId clock = t->variable("clock", 0);
  // The stage the last advance began: the one a late hold undoes.
  const bl::VarId advanced_in = t->variable("advanced_in", -1);
  // Which of the last kReinitStamps boundaries it advanced at (bit: index modulo
  // kReinitStamps), up to the last one it heard of: what a stamped re-init is behind by.
  const bl::VarId advanced_bits = t->variable("advanced_bits", 0);
  const bl::VarId last_boundary = t->variable("last_boundary", -1);
  const bl::VarId held_boundary = t->variable("held_boundary", -1);  // the last hold's
  const Ns stage = ns(p.stage_s);
  const Ns tick = ns(p.tick_s);
  const bl::VarId m = t->variable("M", 0);
  const bl::VarId next_m = t->variable("next_M", 0);  // received, in force from the re-init
  // A re-init that came before the first M: at start-up the coupling agent's own copy is a
  // local wire and can overtake a first M the bus lost and sent again. Applied with that M
  // (the other legs' copies, over the bus, arrive after it too); otherwise the leg stood for
  // the whole run. Later re-inits while standing are ignored (a gait start re-phases).
  const bl::VarId early_reinit = t->variable("early_reinit", 0);
  const bl::VarId had_m = t->variable("had_M", 0);
  // A (re)started leg announces itself so that the body re-sends M and re-phases it: 1 at
  // the run's start, when the body's first M is on its way to it too; 2 when it starts
  // later (a restarted process, or one paused or late over the run's first ticks), when
  // the M it missed is not coming again unasked.
  t->whenever(When::start(), [=](Api& api) {
    api.output(hello, api.now() > bl::Duration::zero() ? kHelloLate : kHelloAtStart);
  });
  // The stage whose boundary the oscillator has heard: its advance comes a tick late (a loop).
  auto heard_stage = [=](const Api& api) { return stage_index_before(api, stage, tick); };
  // The boundaries up to `idx` (the stage now) since the last one recorded: the last
  // `advanced` of them advanced at, the others held.
  auto record_boundaries = [=](Api& api, std::int32_t idx, int advanced) {
    std::int32_t bits = api.var(advanced_bits);
    for (std::int32_t k = std::max(api.var(last_boundary) + 1, idx - kReinitStamps + 1); k <= idx;
         ++k) {
      const std::int32_t bit = 1 << (k % kReinitStamps);
      bits = idx - k < advanced ? bits | bit : bits & ~bit;
    }
    api.set_var(advanced_bits, bits);
    api.set_var(last_boundary, std::max(api.var(last_boundary), idx));
  };
  // The boundary's advance came, and no hold for it (one the hold inhibitor let past).
  auto advance_applies = [=](Api& api) {
    return api.received(advance) && api.var(held_boundary) != heard_stage(api);
  };
  // How many boundaries it advanced at since stage `sent` (modulo kReinitStamps) began.
  auto advanced_since = [=](Api& api, int sent) {
    const std::int32_t idx = heard_stage(api);
    record_boundaries(api, idx, 0);  // any boundaries since the last advance were held
    const int behind = ((idx - sent) % kReinitStamps + kReinitStamps) % kReinitStamps;
    if (behind > kReinitStamps / 2) return 0;  // a stage ahead of this host's (a late host)
    int n = 0;
    for (int k = 0; k < behind; ++k) {
      if ((api.var(advanced_bits) & (1 << ((idx - k) % kReinitStamps))) != 0) ++n;
    }
    return n;
  };
  // A hold for the boundary this stage began at that comes after its advance (the bus's
  // latency): a stage back, where the oscillators the hold reached in time stayed. (Its
  // stage-1 report, if it went to 1, was sent and stands.) One that comes with the advance,
  // past the hold inhibitor, holds it (advance_applies).
  t->whenever(When::received(late_hold), [=](Api& api) {
    const std::int32_t idx = heard_stage(api);
    const int stamp = api.read(late_hold) - 1;
    if (stamp < 0 || stamp >= kHoldStamps) return;
    const std::int32_t boundary =
        idx + ((stamp - idx % kHoldStamps) % kHoldStamps + kHoldStamps) % kHoldStamps;
    if (boundary > idx + 1) return;  // for a boundary past
    api.set_var(held_boundary, boundary);
    if (boundary != idx) return;
    // That boundary was held: a re-init that comes with this hold counts no advance there.
    api.set_var(advanced_bits, api.var(advanced_bits) & ~(1 << (idx % kReinitStamps)));
    // A re-init, or a stop, on this tick sets the clock anew.
    if (api.var(advanced_in) != idx || api.received(reinit) ||
        (api.received(m_in) && api.read(m_in) <= 0))
      return;
    api.set_var(advanced_in, -1);
    // One stage back (an advance over several, after a jump in time, keeps the others).
    const int m_now = std::max(1, static_cast<int>(api.var(m)));
    api.set_var(clock, (api.var(clock) + m_now - 2) % m_now + 1);
    api.output(undo, 1);
    api.output(clock_out, static_cast<Value>(api.var(clock)));
  });
  // Every boundary the common clock passed unheld is one a stamped re-init is behind by,
  // whether or not this leg walks yet (a leg still standing is phased by one).
  t->whenever(When::received(advance), [=](Api& api) {
    if (advance_applies(api))
      record_boundaries(api, heard_stage(api), std::clamp<int>(api.read(advance), 1, kMaxAdvance));
  });
  t->whenever(When::received(m_in), [=](Api& api) {
    const int new_m = std::max<int>(0, api.read(m_in));
    // A walking oscillator keeps counting to its old M until the coupling agent re-phases
    // it, so the old gait runs on while the activate-phasing agent waits for a leg to enter
    // stage 1 (at most a stage: every gait starts a recovery at least every other stage).
    // Counting to a larger M at once would hold every leg in support until some clock
    // reached 1 again: up to M(new) - M(old) stages (tripod -> slow wave stood for 4.8 s).
    // Stopping, and starting from standing, take effect at once.
    if (new_m != 0 && api.var(m) != 0) {
      api.set_var(next_m, new_m == api.var(m) ? 0 : new_m);
      return;
    }
    api.set_var(next_m, 0);
    api.set_var(m, new_m);
    api.output(stages, static_cast<Value>(new_m));
    api.set_var(advanced_in, -1);
    if (new_m == 0) {
      api.set_var(clock, 0);
      api.output(clock_out, 0);
      return;
    }
    api.set_var(had_m, 1);
    const Reinit early = decode_reinit(static_cast<Value>(api.var(early_reinit)));
    api.set_var(early_reinit, 0);
    if (early.clock > 0 && !api.received(reinit)) {
      int c = std::min(early.clock, new_m);
      if (early.stage >= 0) c = (c - 1 + advanced_since(api, early.stage)) % new_m + 1;
      api.set_var(clock, c);
      api.output(clock_out, static_cast<Value>(c));
      if (c == 1) api.output(stage1, 1);
    }
  });
  t->whenever(When::received(reinit), [=](Api& api) {
    if (api.var(next_m) > 0) {
      api.set_var(m, api.var(next_m));
      api.set_var(next_m, 0);
      api.output(stages, static_cast<Value>(api.var(m)));
    }
    const Reinit r = decode_reinit(api.read(reinit));
    if (api.var(m) <= 0) {
      if (api.var(had_m) == 0 && r.clock > 0) api.set_var(early_reinit, api.read(reinit));
      return;
    }
    int c = std::clamp<int>(r.clock, 1, api.var(m));
    if (r.stage >= 0) c = (c - 1 + advanced_since(api, r.stage)) % api.var(m) + 1;
    const bool changed = c != api.var(clock);
    api.set_var(clock, c);
    api.set_var(advanced_in, -1);
    if (changed) {
      api.output(clock_out, static_cast<Value>(c));
      if (c == 1) api.output(stage1, 1);
    }
  });
  t->whenever(When::received(advance), [=](Api& api) {
    if (api.received(reinit) || api.var(m) <= 0 || api.var(clock) <= 0) return;
    // A hold for this boundary that comes with its advance, past the hold inhibitor: held.
    if (!advance_applies(api)) return;
    const int stages_crossed = std::clamp<int>(api.read(advance), 1, kMaxAdvance);
    const int c = (api.var(clock) - 1 + stages_crossed) % api.var(m) + 1;
    api.set_var(advanced_in, heard_stage(api));
    api.set_var(clock, c);
    api.output(clock_out, static_cast<Value>(c));
    if (c == 1) api.output(stage1, 1);
  });
  return t;
}

// Ground-contact virtual sensor (figure 12): ankle displacement or vertical load, with the
// foot loaded more from below than from the side (a foot pressed against an obstacle's
// face compresses its ankle too, but stands on nothing). A sensor the failure recognition
// has masked is not used.
std::shared_ptr<bl::AfsmType> make_ground_contact(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("ground_contact");
  const bl::InPort ankle = t->input("ankle");
  const bl::InPort load = t->input("load");
  const bl::InPort hforce = t->input("hforce");
  const bl::InPort mask = t->input("mask");  // failure recognition: bit 0 ankle, bit 1 load
  const bl::OutPort contact = t->output("contact");
  const bl::VarId state = t->variable("contact", -1);
  const Value ankle_on = to_value(p.contact_ankle_m, units::kAnkle);
  const Value ankle_off =
      to_value(p.contact_ankle_m * ControllerParams::kContactReleaseFraction, units::kAnkle);
  const Value load_on = to_value(p.contact_load_n, units::kLoad);
  const Value load_off =
      to_value(p.contact_load_n * ControllerParams::kContactReleaseFraction, units::kLoad);
  const double p_side = p.contact_side_ratio;
  t->whenever(When::any_received(), [=](Api& api) {
    const bool was = api.var(state) == 1;
    const Value m = api.read(mask);
    // A masked load sensor cannot say where the load comes from either.
    const bool from_below = (m & 2) != 0 || api.read(load) >= p_side * std::abs(api.read(hforce));
    const bool ankle_pressed =
        (m & 1) == 0 && (was ? api.read(ankle) > ankle_off : api.read(ankle) > ankle_on);
    const bool load_pressed =
        (m & 2) == 0 && (was ? api.read(load) > load_off : api.read(load) > load_on);
    const bool pressed = ankle_pressed || load_pressed;
    const bool on = pressed && from_below;
    if (api.var(state) < 0 || on != was) {
      api.set_var(state, on ? 1 : 0);
      api.output(contact, on ? 1 : 0);
    }
  });
  return t;
}

// Lift agent (figure 4): stage 1 raises the foot a step height above the foothold it
// stood on (a foot that stood on a stone lifts from the stone).
std::shared_ptr<bl::AfsmType> make_lift(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("lift");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort foothold = t->input("foothold");
  const bl::InPort raise = t->input("raise");
  const bl::OutPort height = t->output("height");
  t->every_tick();
  const double rise_s = 0.4 * p.stage_s;
  const double step = p.model.step_height;
  t->whenever(When::always(), [=](Api& api) {
    if (api.var(st.value) != 1) return;
    const double u = (now_s(api) - ms_to_s(api.var(st.entered_ms))) / rise_s;
    // Heights are commanded relative to the nominal stance, so a raised body lowers them.
    // From where the support left the foot: on a higher foothold, or back at the nominal
    // stance after a lower one (the support agent shortens the leg to it).
    const double from = std::max(0.0, api.read(foothold) * units::kPosition);
    const double to = lifted_height(from, step);
    // Ease out: the foot leaves the ground at once when the stage starts (§6.1).
    const double e = 1.0 - std::pow(1.0 - std::clamp(u, 0.0, 1.0), 2.0);
    const double h = from + (to - from) * e - api.read(raise) * units::kPosition;
    api.output(height, to_value(h, units::kPosition));
  });
  return t;
}

// Swing agent (figure 4): stages 1 and 2 swing the foot from where it was to the AEP
// (shifted by the find-foothold agent's search offset, figure 13). It reports whether the
// foot is at its target (figure 14: that ends step-high).
std::shared_ptr<bl::AfsmType> make_swing(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("swing");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort direction = t->input("direction");
  const bl::InPort turn = t->input("turn");
  const bl::InPort search = t->input("offset");
  // The body's corner shift (fault tolerance): the servo adds it to every target, so the
  // foot's place from its pot is the shift further than in the walking agents' terms.
  const bl::InPort shift = t->input("shift");
  const bl::OutPort x_out = t->output("x");
  const bl::OutPort arrived = t->output("arrived");
  const bl::VarId x_start = t->variable("x_start", 0);
  const bl::VarId t_start = t->variable("t_start_ms", 0);
  const bl::VarId reported = t->variable("arrived", 0);
  const bl::ParamId side = t->param("side", 1);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::received(st.clock), [=](Api& api) {
    // Undone: a swing set up on entering 1 is set up anew when the leg enters 1 again.
    if (api.var(st.undone) != 0) return;
    const int c = api.var(st.value);
    const bool starts = c == 1 || (c == 2 && api.var(st.previous) != 1);
    if (!starts) return;
    const double x = model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle) -
                     api.read(shift) * units::kPosition;
    api.set_var(x_start, to_value(x, units::kPosition));
    // Entering at stage 2 (a re-init) leaves one stage for the whole swing.
    const std::int32_t begin =
        api.var(st.entered_ms) - (c == 2 ? to_ms(bl::seconds(params.stage_s)) : 0);
    api.set_var(t_start, begin);
    if (api.var(reported) != 0) {
      api.set_var(reported, 0);
      api.output(arrived, 0);
    }
  });
  t->whenever(When::always(), [=](Api& api) {
    const int c = api.var(st.value);
    if (!in_recovery(c)) return;
    const double dir = api.read(direction) < 0 ? -1.0 : 1.0;
    const double target = aep(params, api.param(side), api.read(direction), api.read(turn)) +
                          dir * api.read(search) * units::kPosition;
    const double x0 = api.var(x_start) * units::kPosition;
    // A search (figure 13) lifts the foot out of the hole before it swings: moved at once,
    // it would catch the hole's edge.
    const double wait = api.read(search) != 0 ? params.search_lift_first_s : 0.0;
    const double u = (now_s(api) - ms_to_s(api.var(t_start)) - wait) /
                     (params.swing_stages * params.stage_s - wait);
    api.output(x_out, to_value(x0 + (target - x0) * smoothstep(u), units::kPosition));
    // At the target: the swing pot says the foot is there (a foot stopped by an obstacle
    // is not, however late it is). Sent on change.
    const double moved = api.read(shift) * units::kPosition;
    const double at =
        model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle) - moved;
    // A target beyond the swing's range (a far search target) is reached at the joint's
    // limit: the servo stops there, and a foot waiting for more would hang.
    const double reachable =
        std::clamp(target, model::offset_for_swing(params.model, params.model.swing.min) - moved,
                   model::offset_for_swing(params.model, params.model.swing.max) - moved);
    const bool there = u >= 1.0 && std::abs(at - reachable) < params.arrived_tolerance_m;
    if (there != (api.var(reported) != 0)) {
      api.set_var(reported, there ? 1 : 0);
      api.output(arrived, there ? 1 : 0);
    }
  });
  return t;
}

// Step agent (figures 4, 12): stage 2 lowers the foot so that it reaches the nominal
// ground just before the end of the stage (the AEP is reached then, §6.1: touching down
// earlier would drag the foot against the supporting legs' stroke), then keeps reaching
// down (a hole, a lower step). The first touch of the ground-contact sensor latches the
// foothold at the foot's measured height (the P1 position, from the joint pots), so a foot
// that landed on something higher is not driven back down to the nominal ground. If the
// foot has no support by the end of the stage it holds every oscillator (its own
// included), so the robot waits rather than stepping on.
std::shared_ptr<bl::AfsmType> make_step(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("step");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort contact = t->input("contact");
  const bl::InPort lift_pos = t->input("lift_pos");
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort ext_pos = t->input("ext_pos");
  const bl::InPort raise = t->input("raise");
  const bl::InPort posture = t->input("posture");
  const bl::InPort face = t->input("face");  // step-high: the foot touches an obstacle's face
  const bl::InPort load = t->input("load");
  const bl::InPort mask = t->input("mask");  // failure recognition: bit 0 ankle, bit 1 load
  const bl::OutPort height = t->output("height");
  const bl::OutPort hold = t->output("hold");
  const bl::OutPort foothold = t->output("foothold");
  const bl::OutPort holding = t->output("holding");
  const bl::VarId frozen = t->variable("frozen_height", 0);
  const bl::VarId held = t->variable("holding", 0);
  const bl::VarId is_frozen = t->variable("is_frozen", 0);
  // The contact sensor has said "no contact" since the stage began: what it says next is a
  // touch. One that says "contact" all along, the foot lifted clear (an ankle stuck on or
  // biased, before failure recognition masks it), is believed only once the F1 load sensor
  // feels the foot loaded too (the pots cannot tell: the leg lifts the body instead).
  const bl::VarId was_clear = t->variable("was_clear", 0);
  const auto setup = add_stage_setup<3>(
      *t, {{{is_frozen, "is_frozen"}, {was_clear, "was_clear"}, {held, "holding"}}});
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const Ns lead = ns(p.hold_lead_s);
  const Value load_on = to_value(p.contact_load_n, units::kLoad);
  // The frozen height stays the last foothold until the next touch: the lift started from it.
  t->whenever(When::received(st.clock), [=](Api& api) {
    if (api.var(st.undone) != 0) {  // back in the stage as it was: a landed foot stays
      setup.restore(api);
      if (api.var(held) != 0) api.output(holding, 1);
      return;
    }
    setup.keep(api);
    api.set_var(is_frozen, 0);
    api.set_var(was_clear, 0);
    if (api.var(held) != 0) {
      api.set_var(held, 0);
      api.output(holding, 0);
    }
  });
  t->whenever(When::always(), [=](Api& api) {
    if (api.var(st.value) != 2) return;
    const bool touching = api.read(contact) != 0;
    const double since = now_s(api) - ms_to_s(api.var(st.entered_ms));
    // Heights are commanded relative to the nominal stance, lowered by a raised body.
    const double lowered = -api.read(raise) * units::kPosition;
    const double last = api.var(frozen) * units::kPosition;
    const double ground = lowered + expected_ground(last);
    const double top = lowered + lifted_height(last, params.model.step_height);
    const double lower_from = params.step_lower_from * params.stage_s;
    const double touch_at = params.stage_s - params.touchdown_lead_s - params.actuation_delay_s;
    const double approach_from = touch_at - params.approach_s;
    double h = top;
    if (since >= touch_at) {
      // Past the expected ground: keep reaching down (a hole, a lower step).
      h = ground -
          std::min(params.step_search_depth_m, params.search_speed_m_s * (since - touch_at));
    } else if (since >= approach_from) {
      // The last few millimetres slowly, so that the foot lands without bouncing.
      h = ground + params.approach_m * (touch_at - since) / params.approach_s;
    } else if (since >= lower_from) {
      const double u = (since - lower_from) / (approach_from - lower_from);
      h = top + (ground + params.approach_m - top) * smoothstep(u);
    }
    if (!touching) api.set_var(was_clear, 1);
    // With the load sensor masked, an ankle that never said clear is believed once the foot
    // is due at the expected ground; with both masked, the foot is placed there by position
    // alone (the pots, the third sense of figure 12).
    const Value m = api.read(mask);
    const bool at_ground = since >= touch_at;
    // (Not a foot still up where step-high held it: due at the ground and near it.)
    const bool blind = m == 3 && at_ground &&
                       foot_height(params.model, api.param(leg), api.read(lift_pos),
                                   api.read(swing_pos), api.read(ext_pos),
                                   api.read(posture)) <= ground + params.flat_ground_tolerance_m;
    if ((touching || blind) && since > 0.3 * params.stage_s && api.var(is_frozen) == 0 &&
        api.read(face) == 0) {
      if (api.var(was_clear) != 0 || blind ||
          ((m & 2) != 0 ? at_ground : api.read(load) > load_on)) {
        const double measured =
            foot_height(params.model, api.param(leg), api.read(lift_pos), api.read(swing_pos),
                        api.read(ext_pos), api.read(posture));
        const double landed = latched_foothold(params, measured, lowered, ground);
        api.set_var(is_frozen, 1);
        api.set_var(frozen, to_value(landed - lowered, units::kPosition));
        api.output(foothold, static_cast<Value>(api.var(frozen)));
      }
    }
    if (api.var(is_frozen) != 0) h = api.var(frozen) * units::kPosition + lowered;
    api.output(height, to_value(h, units::kPosition));
    // Just before a boundary of the common clock: no support yet means everyone holds.
    const bool holds = api.var(is_frozen) == 0 && in_hold_window(api, stage, lead);
    if (holds) api.output(hold, hold_for_next_boundary(api, stage));
    // Holding from the first hold until the foot has support (for the telemetry).
    const bool now_holding = api.var(is_frozen) == 0 && (holds || api.var(held) != 0);
    if (now_holding != (api.var(held) != 0)) {
      api.set_var(held, now_holding ? 1 : 0);
      api.output(holding, now_holding ? 1 : 0);
    }
  });
  return t;
}

// Support agent (figure 4): stages 3..M move the foot S/(M-2) towards the PEP per stage,
// so all supporting legs propel the body in synchrony. While standing (clock 0) it holds.
std::shared_ptr<bl::AfsmType> make_support(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("support");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort m_in = t->input("M");
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort direction = t->input("direction");
  const bl::InPort turn = t->input("turn");
  const bl::InPort foothold = t->input("foothold");
  const bl::InPort raise = t->input("raise");
  const bl::InPort search = t->input("offset");
  const bl::InPort shift = t->input("shift");  // the body's corner shift (as the swing's)
  const bl::OutPort x_out = t->output("x");
  const bl::OutPort height = t->output("height");
  const bl::VarId x_start = t->variable("x_start", 0);
  const bl::VarId x_end = t->variable("x_end", 0);
  // The direction and turn the swing placed the foot for, and the direction of the current
  // stroke. A foot strokes only in the direction it was placed for: after a reversal (the
  // backup agent, figure 15) it stands until its next recovery. Its tripod mates stand at
  // the new PEP and cannot stroke; a foot stroking alone would only slide.
  const bl::VarId swung_direction = t->variable("swung_direction", 0);
  const bl::VarId swung_turn = t->variable("swung_turn", 0);
  const bl::VarId stroke_direction = t->variable("stroke_direction", 0);
  const bl::VarId standing = t->variable("standing", 0);
  const auto setup = add_stage_setup<4>(*t, {{{x_start, "x_start"},
                                              {x_end, "x_end"},
                                              {standing, "standing"},
                                              {stroke_direction, "stroke_direction"}}});
  const bl::ParamId side = t->param("side", 1);
  t->every_tick();
  const ControllerParams params = p;
  // Two directions known (0: none received yet) and opposite.
  auto reversed = [](std::int32_t a, std::int32_t b) {
    return a != 0 && b != 0 && (a < 0) != (b < 0);
  };
  t->whenever(When::received(st.clock), [=](Api& api) {
    if (api.var(st.undone) != 0) {  // back in the stage's stroke as it was
      setup.restore(api);
      return;
    }
    setup.keep(api);
    const int c = api.var(st.value);
    const int prev = api.var(st.previous);
    const int m = api.read(m_in);
    const double measured =
        model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle) -
        api.read(shift) * units::kPosition;
    double x0 = measured;
    if (in_recovery(c)) api.set_var(standing, 0);
    if (c >= 3 && prev == c - 1 && prev >= 3) {
      x0 = api.var(x_end) * units::kPosition;  // continue the power stroke where it was
    } else if (c == 3 && prev == 2) {
      const Value swung = static_cast<Value>(api.var(swung_direction));
      const double dir = swung < 0 ? -1.0 : 1.0;
      x0 = aep(params, api.param(side), swung, static_cast<Value>(api.var(swung_turn))) +
           dir * api.read(search) * units::kPosition;  // where the swing and find-foothold put it
      if (reversed(swung, api.read(direction))) api.set_var(standing, 1);
    }
    double x1 = x0;
    if (c >= 3 && m > 2 && api.var(standing) == 0) {
      const double a = aep(params, api.param(side), api.read(direction), api.read(turn));
      const double pep = -a;
      const double increment = 2.0 * a / (m - 2);  // S/(M-2), signed towards the PEP
      x1 = x0 - increment;
      // Never past the PEP (a transition may start a stroke late).
      x1 = a >= 0 ? std::max(x1, pep) : std::min(x1, pep);
    }
    api.set_var(x_start, to_value(x0, units::kPosition));
    api.set_var(x_end, to_value(x1, units::kPosition));
    api.set_var(stroke_direction, api.read(direction));
  });
  t->whenever(When::always(), [=](Api& api) {
    const int c = api.var(st.value);
    if (in_recovery(c)) {
      api.set_var(swung_direction, api.read(direction));
      api.set_var(swung_turn, api.read(turn));
      return;
    }
    const double u =
        std::clamp((now_s(api) - ms_to_s(api.var(st.entered_ms))) / params.stage_s, 0.0, 1.0);
    if (c >= 3 && reversed(api.var(stroke_direction), api.read(direction))) {
      // Reversed mid-stroke: the foot stands where it is.
      const double x0 = api.var(x_start) * units::kPosition;
      const Value here =
          to_value(x0 + (api.var(x_end) * units::kPosition - x0) * u, units::kPosition);
      api.set_var(x_start, here);
      api.set_var(x_end, here);
      api.set_var(standing, 1);
      api.set_var(stroke_direction, api.read(direction));
    }
    const double x0 = api.var(x_start) * units::kPosition;
    const double x1 = api.var(x_end) * units::kPosition;
    api.output(x_out, to_value(x0 + (x1 - x0) * u, units::kPosition));
    // The foot stays on a foothold higher than the nominal ground (a stone, a step up); on
    // a lower one (a step down, a decline) the leg shortens to the nominal stance over
    // the support phase, so that the body comes down with the ground. Lift-body raises
    // the body above either.
    double stance = api.read(foothold) * units::kPosition;
    const int m = api.read(m_in);
    if (stance < 0.0 && m > 2 && c >= 3) {
      const double progress = std::clamp(((c - 3) + u) / (m - 2), 0.0, 1.0);
      stance *= 1.0 - progress;
    }
    api.output(height, to_value(stance - api.read(raise) * units::kPosition, units::kPosition));
  });
  return t;
}

// Leg servo (Genghis's Beta Pos / Alpha Pos): foot targets to joint targets. The body's
// posture message (body_agents.cpp, make_lean) is the pitch of the hips' frame relative
// to the ground, positive nose down: the ground then lies higher ahead in that frame, so
// the foot is raised by its fore/aft position (hip plus stride offset) times the tangent.
// Without a posture message the offset is zero.
std::shared_ptr<bl::AfsmType> make_servo(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("servo");
  const bl::InPort x = t->input("x", {.allow_multiple_drivers = true});
  const bl::InPort height = t->input("height", {.allow_multiple_drivers = true});
  const bl::InPort posture = t->input("posture");
  const bl::InPort roll = t->input("roll");    // the roll-level agent's correction
  const bl::InPort shift = t->input("shift");  // the corner-shift agent's fore/aft shift
  const bl::OutPort lift = t->output("lift");
  const bl::OutPort swing = t->output("swing");
  const bl::OutPort ext = t->output("ext");
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::always(), [=](Api& api) {
    const double fx = (api.read(x) + api.read(shift)) * units::kPosition;
    const double fh = api.read(height) * units::kPosition +
                      posture_rise(params.model, api.param(leg), fx, api.read(posture)) +
                      roll_rise(params.model, api.param(leg), api.read(roll));
    const model::LegJoints q =
        model::lifted_joints(params.model, api.param(leg), fx, params.model.clearance, fh);
    api.output(lift, to_value(q.lift, units::kAngle));
    api.output(swing, to_value(q.swing, units::kAngle));
    api.output(ext, to_value(q.extension, units::kExtension));
  });
  return t;
}

// Coupling agent (figures 8, 9): re-phases every leg's oscillator relative to its own. The
// activation carries the five-legged gait's leg out with M (encode_gait_activation): the
// table is the one the body chose M by, not what this leg's host has heard of its peers.
std::shared_ptr<bl::AfsmType> make_coupling(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("coupling");
  const Ns stage = ns(p.stage_s);
  const Ns tick = ns(p.tick_s);
  const bl::InPort new_m = t->input("newM");
  const bl::InPort own_clock = t->input("own_clock", {.type = "clock"});
  std::array<bl::OutPort, 6> outs{};
  for (std::size_t i = 0; i < 6; ++i)
    outs[i] = t->output(std::string(kLegHosts[i]) + "clock", {.type = "clock"});
  const bl::ParamId leg = t->param("leg", 0);
  t->whenever(When::received(new_m), [=](Api& api) {
    const GaitActivation activation = decode_gait_activation(api.read(new_m));
    const int ref = api.param(leg);
    // The own clock comes a tick late (a loop) from an oscillator that hears each boundary a
    // tick late: it is the clock of the stage two ticks ago.
    const std::int32_t clock_stage = stage_index_before(api, stage, 2 * tick);
    for (std::size_t i = 0; i < 6; ++i) {
      const int c = coupled_clock(activation.m, ref, api.read(own_clock), static_cast<int>(i),
                                  activation.out);
      if (c > 0) api.output(outs[i], encode_reinit(c, clock_stage));
    }
  });
  return t;
}

}  // namespace hannibal::controller::agents
