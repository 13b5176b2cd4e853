// The leg agents of Hannibal's network (paper §6.1, figures 4, 5, 8, 9, 12).
#include <algorithm>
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

// Fore/aft stride of one side under a turn command: positive turns left, so the left
// legs shorten (and at +1 reverse) their stride while the right legs keep theirs.
double side_factor(int side, double turn) {
  if (side > 0) return turn > 0 ? 1.0 - 2.0 * turn : 1.0;
  return turn < 0 ? 1.0 + 2.0 * turn : 1.0;
}

// Anterior extreme position of a leg for the current direction and turn (m along x from
// the foot's neutral point). Backward walking swaps AEP and PEP.
double aep(const ControllerParams& p, int side, Value direction, Value turn) {
  const double dir = direction < 0 ? -1.0 : 1.0;
  return dir * side_factor(side, turn * units::kTurn) * p.stride_m / 2.0;
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// Keeps the time at which the leg entered its current clock value, on the common grid.
struct StageTracker {
  bl::InPort clock;
  bl::VarId value;
  bl::VarId entered_ms;
  bl::VarId previous;
};

StageTracker add_stage_tracker(bl::AfsmType& t, const ControllerParams& p) {
  StageTracker s{t.input("clock", {.type = "clock"}), t.variable("clock", 0),
                 t.variable("entered_ms", 0), t.variable("previous", 0)};
  const Ns stage = ns(p.stage_s);
  t.whenever(When::received(s.clock), [=](Api& api) {
    api.set_var(s.previous, api.var(s.value));
    api.set_var(s.value, api.read(s.clock));
    // The start of the current stage of the common clock (a re-init may come mid-stage).
    const Ns start = (api.now().count() / stage) * stage;
    api.set_var(s.entered_ms, static_cast<std::int32_t>(start / kMs));
  });
  return s;
}

}  // namespace

// ---- leg AFSM types -------------------------------------------------------------------

// The common clock of §6.1: every oscillator advances at the same sim-time boundaries, one
// stage (0.6 s) apart. Emits "advance" at each boundary; the hold inhibitor sits on it.
std::shared_ptr<bl::AfsmType> make_stage_clock(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("stage_clock");
  const bl::OutPort advance = t->output("advance");
  const bl::VarId last = t->variable("stage_index", -1);
  const Ns stage = ns(p.stage_s);
  t->every_tick();
  t->whenever(When::always(), [=](Api& api) {
    const auto idx = static_cast<std::int32_t>(api.now().count() / stage);
    if (idx != api.var(last)) {
      if (api.var(last) >= 0) api.output(advance, 1);
      api.set_var(last, idx);
    }
  });
  return t;
}

// The oscillator agent (figure 5): a clock 1..M. Re-initialised by the coupling agents,
// re-timed by the speed agent's M, advanced by the common clock unless held.
std::shared_ptr<bl::AfsmType> make_oscillator() {
  auto t = std::make_shared<bl::AfsmType>("oscillator");
  const bl::InPort advance = t->input("advance");
  const bl::InPort m_in = t->input("M");
  const bl::InPort reinit = t->input("reinit", {.type = "clock", .allow_multiple_drivers = true});
  const bl::OutPort clock_out = t->output("clock", {.type = "clock"});
  const bl::OutPort stage1 = t->output("stage1");
  const bl::OutPort hello = t->output("hello");
  const bl::VarId clock = t->variable("clock", 0);
  const bl::VarId m = t->variable("M", 0);
  // A (re)started leg announces itself so that the body re-sends M and re-phases it.
  t->whenever(When::start(), [=](Api& api) { api.output(hello, 1); });
  t->whenever(When::received(m_in), [=](Api& api) {
    const int new_m = std::max<int>(0, api.read(m_in));
    api.set_var(m, new_m);
    // A clock beyond the new M stays as it is: the coupling agent re-initialises it within
    // a tick or two, and wrapping it here would flash a one-tick recovery (a twitch). If no
    // re-init comes, the next advance wraps it.
    if (new_m == 0) {
      api.set_var(clock, 0);
      api.output(clock_out, 0);
    }
  });
  t->whenever(When::received(reinit), [=](Api& api) {
    if (api.var(m) <= 0) return;
    const int c = std::clamp<int>(api.read(reinit), 1, api.var(m));
    const bool changed = c != api.var(clock);
    api.set_var(clock, c);
    if (changed) {
      api.output(clock_out, static_cast<Value>(c));
      if (c == 1) api.output(stage1, 1);
    }
  });
  t->whenever(When::received(advance), [=](Api& api) {
    if (api.received(reinit) || api.var(m) <= 0 || api.var(clock) <= 0) return;
    const int c = api.var(clock) % api.var(m) + 1;
    api.set_var(clock, c);
    api.output(clock_out, static_cast<Value>(c));
    if (c == 1) api.output(stage1, 1);
  });
  return t;
}

// Ground-contact virtual sensor (figure 12): ankle displacement or vertical load.
std::shared_ptr<bl::AfsmType> make_ground_contact(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("ground_contact");
  const bl::InPort ankle = t->input("ankle");
  const bl::InPort load = t->input("load");
  const bl::OutPort contact = t->output("contact");
  const bl::VarId state = t->variable("contact", -1);
  const Value ankle_on = to_value(p.contact_ankle_m, units::kAnkle);
  const Value ankle_off = to_value(p.contact_ankle_m / 2.0, units::kAnkle);
  const Value load_on = to_value(p.contact_load_n, units::kLoad);
  const Value load_off = to_value(p.contact_load_n / 2.0, units::kLoad);
  t->whenever(When::any_received(), [=](Api& api) {
    const bool was = api.var(state) == 1;
    const bool on = was ? (api.read(ankle) > ankle_off || api.read(load) > load_off)
                        : (api.read(ankle) > ankle_on || api.read(load) > load_on);
    if (api.var(state) < 0 || on != was) {
      api.set_var(state, on ? 1 : 0);
      api.output(contact, on ? 1 : 0);
    }
  });
  return t;
}

// Lift agent (figure 4): stage 1 raises the foot.
std::shared_ptr<bl::AfsmType> make_lift(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("lift");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::OutPort height = t->output("height");
  t->every_tick();
  const double rise_s = 0.4 * p.stage_s;
  const double h = p.model.step_height;
  t->whenever(When::always(), [=](Api& api) {
    if (api.var(st.value) != 1) return;
    const double u = (now_s(api) - ms_to_s(api.var(st.entered_ms))) / rise_s;
    api.output(height, to_value(h * smoothstep(u), units::kPosition));
  });
  return t;
}

// Swing agent (figure 4): stages 1 and 2 swing the foot from where it was to the AEP.
std::shared_ptr<bl::AfsmType> make_swing(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("swing");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort swing_pos = t->input("swing_pos");
  const bl::InPort direction = t->input("direction");
  const bl::InPort turn = t->input("turn");
  const bl::OutPort x_out = t->output("x");
  const bl::VarId x_start = t->variable("x_start", 0);
  const bl::VarId t_start = t->variable("t_start_ms", 0);
  const bl::ParamId side = t->param("side", 1);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::received(st.clock), [=](Api& api) {
    const int c = api.var(st.value);
    const bool starts = c == 1 || (c == 2 && api.var(st.previous) != 1);
    if (!starts) return;
    const double x = model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle);
    api.set_var(x_start, to_value(x, units::kPosition));
    // Entering at stage 2 (a re-init) leaves one stage for the whole swing.
    const std::int32_t begin =
        api.var(st.entered_ms) - (c == 2 ? to_ms(bl::seconds(params.stage_s)) : 0);
    api.set_var(t_start, begin);
  });
  t->whenever(When::always(), [=](Api& api) {
    const int c = api.var(st.value);
    if (c != 1 && c != 2) return;
    const double target = aep(params, api.param(side), api.read(direction), api.read(turn));
    const double x0 = api.var(x_start) * units::kPosition;
    const double u = (now_s(api) - ms_to_s(api.var(t_start))) / (1.7 * params.stage_s);
    api.output(x_out, to_value(x0 + (target - x0) * smoothstep(u), units::kPosition));
  });
  return t;
}

// Step agent (figures 4, 12): stage 2 lowers the foot until the ground-contact sensor
// says it supports the body; if it does not by the end of the stage it holds every
// oscillator (its own included), so the robot waits rather than stepping on.
std::shared_ptr<bl::AfsmType> make_step(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("step");
  const StageTracker st = add_stage_tracker(*t, p);
  const bl::InPort contact = t->input("contact");
  const bl::OutPort height = t->output("height");
  const bl::OutPort hold = t->output("hold");
  const bl::VarId frozen = t->variable("frozen_height", 0);
  const bl::VarId is_frozen = t->variable("is_frozen", 0);
  t->every_tick();
  const ControllerParams params = p;
  const Ns stage = ns(p.stage_s);
  const Ns lead = ns(p.hold_lead_s);
  t->whenever(When::received(st.clock), [=](Api& api) { api.set_var(is_frozen, 0); });
  t->whenever(When::always(), [=](Api& api) {
    if (api.var(st.value) != 2) return;
    const bool touching = api.read(contact) != 0;
    const double since = now_s(api) - ms_to_s(api.var(st.entered_ms));
    // The leg reaches the AEP and the ground at the end of stage 2 (§6.1), when the
    // supporting legs finish their stroke; touching down earlier would fight them.
    const double lower_s = 0.85 * params.stage_s;
    double h = 0.0;
    if (since < lower_s) {
      h = params.model.step_height * (1.0 - smoothstep(since / lower_s));
    } else {
      // Past the nominal ground: keep reaching down (a hole, a lower step).
      const double reach = (since - lower_s) / (0.5 * params.stage_s);
      h = -params.step_search_depth_m * std::min(1.0, reach);
    }
    // The first touch latches: the foot stays where it found support for the rest of
    // the step (a load that flickers as the body shifts must not restart the search).
    if (touching && since > 0.3 * params.stage_s && api.var(is_frozen) == 0) {
      api.set_var(is_frozen, 1);
      api.set_var(frozen, to_value(std::min(h, 0.0), units::kPosition));
    }
    if (api.var(is_frozen) != 0) h = api.var(frozen) * units::kPosition;
    api.output(height, to_value(h, units::kPosition));
    // Just before a boundary of the common clock: no support yet means everyone holds.
    const Ns to_boundary = stage - api.now().count() % stage;
    if (api.var(is_frozen) == 0 && to_boundary <= lead) api.output(hold, 1);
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
  const bl::OutPort x_out = t->output("x");
  const bl::OutPort height = t->output("height");
  const bl::VarId x_start = t->variable("x_start", 0);
  const bl::VarId x_end = t->variable("x_end", 0);
  const bl::ParamId side = t->param("side", 1);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::received(st.clock), [=](Api& api) {
    const int c = api.var(st.value);
    const int prev = api.var(st.previous);
    const int m = api.read(m_in);
    const double measured =
        model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle);
    double x0 = measured;
    if (c >= 3 && prev == c - 1 && prev >= 3) {
      x0 = api.var(x_end) * units::kPosition;  // continue the power stroke where it was
    } else if (c == 3 && prev == 2) {
      x0 = aep(params, api.param(side), api.read(direction), api.read(turn));
    }
    double x1 = x0;
    if (c >= 3 && m > 2) {
      const double a = aep(params, api.param(side), api.read(direction), api.read(turn));
      const double pep = -a;
      const double increment = 2.0 * a / (m - 2);  // S/(M-2), signed towards the PEP
      x1 = x0 - increment;
      // Never past the PEP (a transition may start a stroke late).
      x1 = a >= 0 ? std::max(x1, pep) : std::min(x1, pep);
    }
    api.set_var(x_start, to_value(x0, units::kPosition));
    api.set_var(x_end, to_value(x1, units::kPosition));
  });
  t->whenever(When::always(), [=](Api& api) {
    const int c = api.var(st.value);
    if (c == 1 || c == 2) return;
    const double x0 = api.var(x_start) * units::kPosition;
    const double x1 = api.var(x_end) * units::kPosition;
    const double u =
        std::clamp((now_s(api) - ms_to_s(api.var(st.entered_ms))) / params.stage_s, 0.0, 1.0);
    api.output(x_out, to_value(x0 + (x1 - x0) * u, units::kPosition));
    api.output(height, 0);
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
  const bl::OutPort lift = t->output("lift");
  const bl::OutPort swing = t->output("swing");
  const bl::OutPort ext = t->output("ext");
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::always(), [=](Api& api) {
    const double fx = api.read(x) * units::kPosition;
    const double foot_x = params.model.hip_position(api.param(leg)).x + fx;
    const double fh =
        api.read(height) * units::kPosition + foot_x * std::tan(api.read(posture) * units::kAngle);
    const model::LegJoints q =
        model::lifted_joints(params.model, api.param(leg), fx, params.model.clearance, fh);
    api.output(lift, to_value(q.lift, units::kAngle));
    api.output(swing, to_value(q.swing, units::kAngle));
    api.output(ext, to_value(q.extension, units::kExtension));
  });
  return t;
}

// Coupling agent (figures 8, 9): re-phases every leg's oscillator relative to its own.
std::shared_ptr<bl::AfsmType> make_coupling() {
  auto t = std::make_shared<bl::AfsmType>("coupling");
  const bl::InPort new_m = t->input("newM");
  const bl::InPort own_clock = t->input("own_clock", {.type = "clock"});
  std::array<bl::OutPort, 6> outs{};
  for (std::size_t i = 0; i < 6; ++i)
    outs[i] = t->output(std::string(kLegHosts[i]) + "clock", {.type = "clock"});
  const bl::ParamId leg = t->param("leg", 0);
  t->whenever(When::received(new_m), [=](Api& api) {
    const int m = api.read(new_m);
    const int ref = api.param(leg);
    for (std::size_t i = 0; i < 6; ++i) {
      const int c = coupled_clock(m, ref, api.read(own_clock), static_cast<int>(i));
      if (c > 0) api.output(outs[i], static_cast<Value>(c));
    }
  });
  return t;
}

}  // namespace hannibal::controller::agents
