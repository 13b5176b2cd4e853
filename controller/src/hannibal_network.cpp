#include "hannibal/controller/hannibal_network.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "hannibal/model/kinematics.hpp"

namespace hannibal::controller {

namespace bl = hannibal::behavior;
using bl::Api;
using bl::Value;
using bl::When;

behavior::Value to_value(double x, double lsb) noexcept {
  if (!std::isfinite(x)) return 0;
  const double c = std::round(x / lsb);
  return static_cast<Value>(std::clamp(c, -32768.0, 32767.0));
}

int coupled_clock(int m, int ref, int ref_clock, int leg) noexcept {
  for (const GaitTable& g : kGaits) {
    if (g.m != m) continue;
    const int rc = std::clamp(ref_clock, 1, m);
    const int offset = g.clock[static_cast<std::size_t>(leg)] - g.clock[static_cast<std::size_t>(ref)];
    return ((offset + rc - 1) % m + m) % m + 1;
  }
  return 0;
}

namespace names {
std::string leg_sensor(std::string_view leg, std::string_view what) { return std::string(leg) + "." + std::string(what); }
std::string leg_actuator(std::string_view leg, std::string_view what) {
  return std::string(leg) + "." + std::string(what);
}
}  // namespace names

namespace {

using Ns = std::int64_t;
constexpr Ns kMs = 1'000'000;

Ns ns(double s) { return static_cast<Ns>(std::llround(s * 1e9)); }
// Times kept in AFSM variables (int32) are milliseconds: 24 days of range.
std::int32_t to_ms(bl::Duration t) { return static_cast<std::int32_t>(t.count() / kMs); }
double ms_to_s(std::int32_t ms) { return static_cast<double>(ms) * 1e-3; }
double now_s(const Api& api) { return static_cast<double>(api.now().count()) * 1e-9; }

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

// Keeps the time at which the leg entered its current clock value, on the common grid.
struct StageTracker {
  bl::InPort clock;
  bl::VarId value;
  bl::VarId entered_ms;
  bl::VarId previous;
};

StageTracker add_stage_tracker(bl::AfsmType& t, const ControllerParams& p) {
  StageTracker s{t.input("clock", {.type = "clock"}), t.variable("clock", 0), t.variable("entered_ms", 0),
                 t.variable("previous", 0)};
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
    const std::int32_t begin = api.var(st.entered_ms) - (c == 2 ? to_ms(bl::seconds(params.stage_s)) : 0);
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
    const double measured = model::offset_for_swing(params.model, api.read(swing_pos) * units::kAngle);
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
    const double u = std::clamp((now_s(api) - ms_to_s(api.var(st.entered_ms))) / params.stage_s, 0.0, 1.0);
    api.output(x_out, to_value(x0 + (x1 - x0) * u, units::kPosition));
    api.output(height, 0);
  });
  return t;
}

// Leg servo (Genghis's Beta Pos / Alpha Pos): foot targets to joint targets.
std::shared_ptr<bl::AfsmType> make_servo(const ControllerParams& p) {
  auto t = std::make_shared<bl::AfsmType>("servo");
  const bl::InPort x = t->input("x", {.allow_multiple_drivers = true});
  const bl::InPort height = t->input("height", {.allow_multiple_drivers = true});
  const bl::OutPort lift = t->output("lift");
  const bl::OutPort swing = t->output("swing");
  const bl::OutPort ext = t->output("ext");
  const bl::ParamId leg = t->param("leg", 0);
  t->every_tick();
  const ControllerParams params = p;
  t->whenever(When::always(), [=](Api& api) {
    const double fx = api.read(x) * units::kPosition;
    const double fh = api.read(height) * units::kPosition;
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
  for (std::size_t i = 0; i < 6; ++i) outs[i] = t->output(std::string(kLegHosts[i]) + "clock", {.type = "clock"});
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

}  // namespace

behavior::NetworkBuilder describe_network(const ControllerParams& p) {
  bl::NetworkBuilder b;
  const auto stage_clock = make_stage_clock(p);
  const auto oscillator = make_oscillator();
  const auto ground_contact = make_ground_contact(p);
  const auto lift = make_lift(p);
  const auto swing = make_swing(p);
  const auto step = make_step(p);
  const auto support = make_support(p);
  const auto servo = make_servo(p);
  const auto coupling = make_coupling();

  const std::string body(kBodyHost);

  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    const int side = leg[0] == 'L' ? 1 : -1;
    auto on_leg = [&](const char* layer, std::vector<std::pair<std::string, std::int32_t>> params = {}) {
      return bl::AfsmOptions{.host = leg, .behavior = {}, .layer = layer, .params = std::move(params)};
    };
    for (std::string_view s : names::kLegSensors) b.sensor(names::leg_sensor(leg, s), {.host = leg});
    for (std::string_view a : {"lift_cmd", "swing_cmd", "ext_cmd", "clock"}) {
      b.actuator(names::leg_actuator(leg, a), {.host = leg});
    }
    b.afsm(leg + ".stage_clock", stage_clock, on_leg("walking"));
    b.afsm(leg + ".oscillator", oscillator, on_leg("walking"));
    b.afsm(leg + ".ground_contact", ground_contact, on_leg("walking"));
    b.afsm(leg + ".lift", lift, on_leg("walking"));
    b.afsm(leg + ".swing", swing, on_leg("walking", {{"side", side}}));
    b.afsm(leg + ".step", step, on_leg("walking"));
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
           {.host = leg, .behavior = leg + ".coupling", .layer = {}, .params = {{"leg", static_cast<std::int32_t>(i)}}});

    // The hold inhibitor on the common clock's advance (figure 12).
    b.inhibitor(leg + ".hold", leg + ".stage_clock.advance", bl::seconds(p.hold_period_s));
    b.connect(leg + ".stage_clock.advance", leg + ".oscillator.advance");
    for (const char* agent : {".lift", ".swing", ".step", ".support"}) {
      b.connect(leg + ".oscillator.clock", leg + agent + ".clock");
    }
    b.connect(leg + ".oscillator.clock", {leg + ".coupling_agent.own_clock", names::leg_actuator(leg, "clock")});
    b.connect(leg + ".oscillator.stage1", body + ".activate_phasing.stage1_" + leg);
    b.connect(leg + ".oscillator.hello", body + ".speed.rejoin");
    b.connect(names::leg_sensor(leg, "ankle"), leg + ".ground_contact.ankle");
    b.connect(names::leg_sensor(leg, "load"), leg + ".ground_contact.load");
    b.connect(leg + ".ground_contact.contact", leg + ".step.contact");
    b.connect(names::leg_sensor(leg, "swing_pos"), {leg + ".swing.swing_pos", leg + ".support.swing_pos"});
    b.connect(leg + ".swing.x", leg + ".servo.x");
    b.connect(leg + ".support.x", leg + ".servo.x");
    b.connect(leg + ".lift.height", leg + ".servo.height");
    b.connect(leg + ".step.height", leg + ".servo.height");
    b.connect(leg + ".support.height", leg + ".servo.height");
    b.connect(leg + ".servo.lift", names::leg_actuator(leg, "lift_cmd"));
    b.connect(leg + ".servo.swing", names::leg_actuator(leg, "swing_cmd"));
    b.connect(leg + ".servo.ext", names::leg_actuator(leg, "ext_cmd"));
  }
  // Inter-leg wires: every step agent can hold every oscillator (one broadcast message),
  // every coupling agent re-initialises every oscillator.
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    std::vector<std::string> holds;
    for (std::string_view other : kLegHosts) holds.push_back(std::string(other) + ".hold");
    for (const auto& h : holds) b.connect(leg + ".step.hold", h, {.broadcast = true});
    for (std::string_view other : kLegHosts) {
      b.connect(leg + ".coupling_agent." + std::string(other) + "clock", std::string(other) + ".oscillator.reinit");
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
  auto on_body = [&](const char* layer) { return bl::AfsmOptions{.host = body, .behavior = {}, .layer = layer, .params = {}}; };
  b.afsm(body + ".speed", make_speed(), on_body("gaits"));
  b.afsm(body + ".activate_phasing", make_activate_phasing(p), on_body("gaits"));
  b.afsm(body + ".direction", make_broadcast_agent("direction"), on_body("steering"));
  b.afsm(body + ".turn", make_broadcast_agent("turn"), on_body("steering"));
  b.afsm(body + ".spine_level", make_spine_level(p), on_body("posture"));
  b.connect(std::string(names::kBodyGait), body + ".speed.gait");
  b.connect(std::string(names::kBodyDirection), body + ".direction.command");
  b.connect(std::string(names::kBodyTurn), body + ".turn.command");
  b.connect(std::string(names::kBodyPitch), body + ".spine_level.pitch");
  b.connect(body + ".spine_level.spine", std::string(names::kBodySpine));
  b.connect(body + ".speed.newM", {body + ".activate_phasing.newM", std::string(names::kBodyStages)});
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string leg(kLegHosts[i]);
    b.connect(body + ".speed.M", {leg + ".oscillator.M", leg + ".support.M"}, {.broadcast = true});
    b.connect(body + ".direction.out", {leg + ".swing.direction", leg + ".support.direction"}, {.broadcast = true});
    b.connect(body + ".turn.out", {leg + ".swing.turn", leg + ".support.turn"}, {.broadcast = true});
    b.connect(body + ".activate_phasing.activate_" + leg, leg + ".coupling_agent.newM");
  }
  return b;
}

behavior::Network build_for_host(const ControllerParams& params, std::string_view host) {
  return describe_network(params).build({.hosts = {std::string(host)}, .cross_host = bl::CrossHostWires::immediate});
}

behavior::Network build_centralised(const ControllerParams& params, behavior::CrossHostWires cross) {
  return describe_network(params).build({.hosts = {}, .cross_host = cross});
}

}  // namespace hannibal::controller
