// Augmented finite state machines: the type (ports, states, timers, variables, parameters,
// `whenever` rules) and the small API a rule gets while its AFSM runs.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "hannibal/behavior/types.hpp"

namespace hannibal::behavior {

/// Port, state, timer, variable and parameter handles. They index into the AfsmType that
/// returned them; using a handle of another type is caught at run time (the access is
/// ignored and the rule's run is counted as a fault).
struct InPort {
  std::uint16_t index = 0;
};
struct OutPort {
  std::uint16_t index = 0;
};
struct StateId {
  std::uint16_t index = 0;
  friend constexpr bool operator==(StateId, StateId) = default;
};
struct TimerId {
  std::uint16_t index = 0;
};
struct VarId {
  std::uint16_t index = 0;
};
struct ParamId {
  std::uint16_t index = 0;
};

/// Options of a port. `type` is an optional tag ("angle", "clock", ...): a wire between two
/// tagged ports with different tags is a WiringError. An input accepts one normal wire
/// unless `allow_multiple_drivers` (suppressor wires do not count as drivers).
struct PortOptions {
  std::string type{};
  bool allow_multiple_drivers = false;
};

/// The condition of a `whenever` rule. Rules of an AFSM are evaluated in declaration order
/// each time the AFSM runs; a state change made by one rule is seen by the next.
class When {
 public:
  enum class Kind : std::uint8_t { always, received, any_received, timer, start, activated };

  /// Every run of the AFSM (an AFSM runs when woken: see AfsmType::every_tick()).
  [[nodiscard]] static When always() { return When{Kind::always, 0}; }
  /// `(received? port)`: a message arrived on the port during this tick.
  [[nodiscard]] static When received(InPort p) { return When{Kind::received, p.index}; }
  /// A message arrived on any input during this tick.
  [[nodiscard]] static When any_received() { return When{Kind::any_received, 0}; }
  /// The timer expired on this tick.
  [[nodiscard]] static When timer(TimerId t) { return When{Kind::timer, t.index}; }
  /// The AFSM's first run (tick 1, or the first tick its behaviour is active).
  [[nodiscard]] static When start() { return When{Kind::start, 0}; }
  /// The AFSM's behaviour became active on this tick.
  [[nodiscard]] static When activated() { return When{Kind::activated, 0}; }
  /// Additionally require the AFSM to be in state `s` when the rule is evaluated.
  [[nodiscard]] When in_state(StateId s) const {
    When w = *this;
    w.state_ = static_cast<std::int32_t>(s.index);
    return w;
  }

  [[nodiscard]] Kind kind() const { return kind_; }
  [[nodiscard]] std::uint16_t arg() const { return arg_; }
  [[nodiscard]] std::int32_t state_filter() const { return state_; }

 private:
  When(Kind k, std::uint16_t a) : kind_(k), arg_(a) {}
  Kind kind_;
  std::uint16_t arg_;
  std::int32_t state_ = -1;
};

class Api;
namespace detail {
class Runtime;
struct Compiled;
/// What an Api needs of its AFSM's type: the counts that check handles (the base of the
/// runtime's record of the type, pointed to by the Api during a run).
struct TypeShape {
  std::uint32_t n_in = 0, n_out = 0, n_states = 0, n_timers = 0, n_vars = 0, n_params = 0;
};
/// Where an AFSM's state, registers, variables, parameters and timers are in the context's
/// arrays, and its behaviour (the head of its schedule record, pointed to by the Api during
/// a run).
struct AfsmAt {
  std::uint32_t index = 0;  ///< the AFSM (its state slot)
  std::uint32_t reg_base = 0, var_base = 0, param_base = 0, timer_base = 0;
  std::uint32_t gate = 0xFFFFFFFFU;  ///< its behaviour's gate (none: ~0)
  std::uint8_t gate_mode = 0;  ///< 0: no behaviour or always active, 1: dynamic, 2: never active
};
template <class Fn>
struct RuleFn;
void call_action(const void* action, Api& api);
}  // namespace detail

/// What a rule may do while its AFSM runs. Obtained only as the argument of a rule.
/// Outputs are buffered during the run and sent, through the output's inhibitors and
/// wires, when the run ends; writing the same output twice in a run keeps the last value
/// (one message per output per tick).
class Api {
 public:
  static constexpr std::uint32_t kMaxOutputs = 64;

  // --- input registers -------------------------------------------------------------
  /// Last message held by the register (0 before any message).
  [[nodiscard]] Value read(InPort p) const {
    if (p.index >= shape_->n_in) return bad();
    return regs_[at_->reg_base + p.index].value;
  }
  /// True when a message arrived on the port during this tick.
  [[nodiscard]] bool received(InPort p) const {
    if (p.index >= shape_->n_in) return bad() != 0;
    return regs_[at_->reg_base + p.index].tick == tick_;
  }
  [[nodiscard]] bool any_received() const {
    const detail::RegSlot* in = regs_ + at_->reg_base;
    for (std::uint32_t i = 0, n = shape_->n_in; i < n; ++i)
      if (in[i].tick == tick_) return true;
    return false;
  }

  // --- outputs ---------------------------------------------------------------------
  void output(OutPort p, Value v) {
    if (p.index >= shape_->n_out) {
      fault_ = true;
      return;
    }
    out_val_[p.index] = v;
    out_mask_ |= std::uint64_t{1} << p.index;
  }

  // --- state -----------------------------------------------------------------------
  [[nodiscard]] StateId state() const { return StateId{afsms_[at_->index].state}; }
  [[nodiscard]] bool in(StateId s) const { return afsms_[at_->index].state == s.index; }
  void set_state(StateId s) {
    if (s.index >= shape_->n_states) {
      fault_ = true;
      return;
    }
    afsms_[at_->index].state = s.index;
  }

  // --- timers ----------------------------------------------------------------------
  /// Starts (or restarts) the timer with its declared period: it expires on the first tick
  /// whose time is >= now + period.
  void start_timer(TimerId t);
  void start_timer(TimerId t, Duration period);
  void stop_timer(TimerId t);
  [[nodiscard]] bool timer_expired(TimerId t) const {
    if (t.index >= shape_->n_timers) return bad() != 0;
    return timers_[at_->timer_base + t.index].fired == tick_;
  }
  [[nodiscard]] bool timer_running(TimerId t) const {
    if (t.index >= shape_->n_timers) return bad() != 0;
    return timers_[at_->timer_base + t.index].deadline != kNever;
  }

  // --- variables and parameters ----------------------------------------------------
  [[nodiscard]] std::int32_t var(VarId v) const {
    if (v.index >= shape_->n_vars) return bad();
    return vars_[at_->var_base + v.index];
  }
  void set_var(VarId v, std::int32_t x) {
    if (v.index >= shape_->n_vars) {
      fault_ = true;
      return;
    }
    vars_[at_->var_base + v.index] = x;
  }
  /// Per-instance constant (NetworkBuilder AfsmOptions::params).
  [[nodiscard]] std::int32_t param(ParamId p) const {
    if (p.index >= shape_->n_params) return bad();
    return params_[at_->param_base + p.index];
  }

  // --- time ------------------------------------------------------------------------
  [[nodiscard]] Duration now() const { return Duration{now_}; }
  [[nodiscard]] std::uint32_t tick() const { return tick_; }
  /// (an AFSM is marked as started when its first run ends)
  [[nodiscard]] bool first_run() const { return afsms_[at_->index].started == 0; }
  /// A behaviour that is always active rose on tick 1, which is every member's first run.
  [[nodiscard]] bool activated() const {
    return at_->gate_mode == 1 ? gate_rise_[at_->gate] == tick_ : first_run();
  }

  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

 private:
  friend class detail::Runtime;
  template <class Fn>
  friend struct detail::RuleFn;
  friend void detail::call_action(const void* action, Api& api);
  Api() = default;
  [[nodiscard]] Value bad() const {
    fault_ = true;
    return 0;
  }

  // The runtime keeps one Api for a tick: the context's arrays and the time are set once,
  // the running AFSM (at_, shape_) and the run's outputs and fault flag for each run.
  const detail::RegSlot* regs_ = nullptr;
  detail::AfsmSlot* afsms_ = nullptr;
  const std::uint32_t* gate_rise_ = nullptr;
  std::int32_t* vars_ = nullptr;
  const std::int32_t* params_ = nullptr;
  const detail::TimerSlot* timers_ = nullptr;
  detail::Runtime* rt_ = nullptr;
  std::int64_t now_ = 0;
  std::uint32_t tick_ = 0;
  const detail::AfsmAt* at_ = nullptr;
  const detail::TypeShape* shape_ = nullptr;
  std::uint64_t out_mask_ = 0;
  mutable bool fault_ = false;  ///< set by a misused handle or a rule returning fault
  Value out_val_[kMaxOutputs];
};

/// A rule's action. Plain lambdas returning void or Status are accepted by whenever().
using Action = std::function<Status(Api&)>;

namespace detail {
/// What whenever() stores in a rule's Action: the callable, returning Status whatever it
/// returns. `call` runs it given `target` of the Action, so the runtime calls the rule
/// through one plain function pointer instead of std::function's dispatch; a fault is
/// recorded in the Api (as a misused handle is), so a void rule returns nothing to test.
template <class Fn>
struct RuleFn {
  Fn fn;
  Status operator()(Api& api) {
    if constexpr (std::is_void_v<std::invoke_result_t<Fn&, Api&>>) {
      std::invoke(fn, api);
      return Status::ok;
    } else {
      return std::invoke(fn, api);
    }
  }
  static void call(const void* self, Api& api) {
    // the Action is not a const object; rules() only hands it out as const
    auto& rule = *static_cast<RuleFn*>(const_cast<void*>(self));  // NOLINT(*-const-cast)
    if constexpr (std::is_void_v<std::invoke_result_t<Fn&, Api&>>) {
      std::invoke(rule.fn, api);
    } else if (std::invoke(rule.fn, api) == Status::fault) {
      api.fault_ = true;
    }
  }
  static const void* target(const Action& a) { return a.target<RuleFn>(); }
};
}  // namespace detail

/// An AFSM type: the static declaration of ports, states, timers, variables, parameters
/// and rules, shared by every instance (NetworkBuilder::afsm). The first declared state is
/// the initial one (a type with no state has one implicit state "idle").
class AfsmType {
 public:
  explicit AfsmType(std::string name);

  InPort input(std::string name, PortOptions opts = {});
  OutPort output(std::string name, PortOptions opts = {});
  StateId state(std::string name);
  TimerId timer(std::string name, Duration default_period = Duration::zero());
  VarId variable(std::string name, std::int32_t initial = 0);
  ParamId param(std::string name, std::int32_t default_value = 0);

  /// Run on every tick (a "continually sending" process such as Genghis's Leg Down).
  /// Otherwise the AFSM runs only on a tick where a message reaches one of its inputs, one
  /// of its timers expires, its behaviour becomes active, or on its first run; as in the
  /// paper, "the internal state of an AFSM can change either by the expiration of a timer
  /// or by the arrival of an incoming message".
  AfsmType& every_tick(bool on = true) {
    every_tick_ = on;
    return *this;
  }

  /// `(whenever condition body)`. `action` is `Status(Api&)` or `void(Api&)`; it must not
  /// throw and should not allocate (it runs inside the noexcept, allocation-free step).
  template <class F>
  AfsmType& whenever(When when, F&& action, std::string rule_name = {}) {
    using Fn = std::decay_t<F>;
    using Wrapped = detail::RuleFn<Fn>;
    bool empty = false;  // as std::function: a null pointer or an empty function is no action
    if constexpr (std::is_pointer_v<std::remove_reference_t<F>> ||
                  std::is_member_pointer_v<std::remove_reference_t<F>>) {
      empty = action == nullptr;
    } else if constexpr (std::is_same_v<Fn, Action>) {
      empty = !action;
    }
    if (empty) return add_rule(when, Action{}, {}, std::move(rule_name));
    return add_rule(when, Action{Wrapped{std::forward<F>(action)}},
                    RuleCall{&Wrapped::call, &Wrapped::target}, std::move(rule_name));
  }

  /// How the runtime calls a rule's action directly: `call(target(action), api)` (a fault
  /// returned is recorded in the Api).
  struct RuleCall {
    void (*call)(const void* fn, Api& api) = nullptr;
    const void* (*target)(const Action& action) = nullptr;
  };

  struct Port {
    std::string name;
    PortOptions opts;
  };
  struct Timer {
    std::string name;
    Duration period;
  };
  struct Named {
    std::string name;
    std::int32_t value;
  };
  struct Rule {
    std::string name;
    When when;
    Action action;
    RuleCall direct{};  ///< set by whenever()
  };

  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] const std::vector<Port>& inputs() const { return inputs_; }
  [[nodiscard]] const std::vector<Port>& outputs() const { return outputs_; }
  [[nodiscard]] const std::vector<std::string>& states() const { return states_; }
  [[nodiscard]] const std::vector<Timer>& timers() const { return timers_; }
  [[nodiscard]] const std::vector<Named>& variables() const { return vars_; }
  [[nodiscard]] const std::vector<Named>& params() const { return params_; }
  [[nodiscard]] const std::vector<Rule>& rules() const { return rules_; }
  [[nodiscard]] bool is_every_tick() const { return every_tick_; }

 private:
  AfsmType& add_rule(When when, Action action, RuleCall direct, std::string rule_name);
  void check_new_name(const std::string& what, const std::string& n) const;

  std::string name_;
  std::vector<Port> inputs_;
  std::vector<Port> outputs_;
  std::vector<std::string> states_;
  std::vector<Timer> timers_;
  std::vector<Named> vars_;
  std::vector<Named> params_;
  std::vector<Rule> rules_;
  bool every_tick_ = false;
};

}  // namespace hannibal::behavior
