// Network (immutable definition, compiled) and Context (all mutable state).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/behavior/types.hpp"

namespace hannibal::behavior {

namespace detail {
struct Compiled;
class Runtime;
}  // namespace detail

/// A sensor value injected at the start of a tick.
struct SensorInput {
  SensorId sensor;
  Value value = 0;
};

/// What the caller hands to a tick. Injection order at the start of a tick: messages on
/// delayed wires from the previous tick, then `bus` in order, then `sensors` in order; all
/// of them are stamped with the tick's time and reach their registers (through
/// suppressors), suppressors, inhibitors and behaviours before any AFSM runs.
struct StepInputs {
  std::span<const BusMessage> bus{};
  std::span<const SensorInput> sensors{};
};

/// Counters of one tick (StepReport) or cumulated over a context's life (Context::totals).
struct Counters {
  std::uint64_t runs = 0;             ///< AFSM runs
  std::uint64_t messages = 0;         ///< messages written into registers
  std::uint64_t suppressed = 0;       ///< messages dropped by a suppressor
  std::uint64_t inhibited = 0;        ///< output messages dropped by an inhibitor
  std::uint64_t transmitted = 0;      ///< bus messages put in the transmit list
  std::uint64_t received_bus = 0;     ///< bus messages injected into local nodes
  std::uint64_t ignored_bus = 0;      ///< bus messages for an unknown port or another host
  std::uint64_t ignored_sensors = 0;  ///< sensor inputs for an unknown or remote sensor
  std::uint64_t tx_overflow = 0;      ///< transmit list full (a sensor injected twice a tick)
  std::uint64_t faults = 0;           ///< rule runs that returned Status::fault or misused Api
  friend bool operator==(const Counters&, const Counters&) = default;
};

struct StepReport {
  Counters counters;
  AfsmId first_fault{};  ///< first AFSM whose rule faulted in this tick, if any
};

/// One entry of the optional message trace.
struct TraceEvent {
  enum class Kind : std::uint8_t { delivered, suppressed, inhibited, transmitted, received };
  std::uint32_t tick = 0;
  std::uint32_t wire = 0;  ///< WireId::index
  std::uint32_t target =
      0;  ///< RegisterId / suppressor / inhibitor / behaviour index, or bus dst host
  Value value = 0;
  Kind kind = Kind::delivered;
  std::uint8_t target_kind = 0;  ///< 0 register, 1 suppressor, 2 inhibitor, 3 behaviour, 4 bus
  friend bool operator==(const TraceEvent&, const TraceEvent&) = default;
};

struct ContextOptions {
  /// Capacity of the per-tick message trace ring buffer; 0 (default) disables tracing.
  std::size_t trace_capacity = 0;
};

/// All mutable state of one network: registers, AFSM states, variables, timers,
/// suppressor/inhibitor windows, behaviour activation, delayed messages, the transmit list
/// and counters. Plain value: copy it to fork a run, compare it with ==, print it with
/// Network::to_text(). Created by Network::make_context(); step() never allocates.
/// Equality ignores the trace buffer and the internal layout of the timer wheel.
class Context {
 public:
  Context() = default;

  /// Number of ticks executed.
  [[nodiscard]] std::uint32_t tick() const { return tick_; }
  /// Time of the last executed tick.
  [[nodiscard]] Duration time() const { return Duration{now_}; }

  /// Bus messages written during the last tick, in a deterministic order.
  [[nodiscard]] std::span<const BusMessage> transmit() const { return {tx_.data(), tx_count_}; }

  /// Last value held by an input register or actuator.
  [[nodiscard]] Value value(RegisterId r) const { return regs_[r.index].value; }
  /// True when a message reached the register during the last tick.
  [[nodiscard]] bool received(RegisterId r) const {
    return tick_ != 0 && regs_[r.index].tick == tick_;
  }
  /// Index of the AFSM's current state in its type's states().
  [[nodiscard]] std::uint16_t state(AfsmId a) const { return afsm_[a.index].state; }
  [[nodiscard]] bool active(BehaviorId b) const { return gate_active_[b.index] != 0; }
  /// Last computed activation level of the behaviour.
  [[nodiscard]] std::int32_t activation(BehaviorId b) const { return gate_level_[b.index]; }

  [[nodiscard]] const Counters& totals() const { return totals_; }
  /// Wire faults in force (Network::set_wire_fault).
  [[nodiscard]] std::size_t wire_fault_count() const { return wire_fault_count_; }

  /// The trace ring buffer, oldest first (copies; not for use inside a control loop).
  [[nodiscard]] std::vector<TraceEvent> trace() const;
  [[nodiscard]] std::uint64_t trace_dropped() const {
    return trace_total_ > trace_.size() ? trace_total_ - trace_.size() : 0;
  }
  void clear_trace() {
    trace_head_ = 0;
    trace_total_ = 0;
  }

  bool operator==(const Context& o) const;

 private:
  friend class Network;
  friend class detail::Runtime;

  std::uint64_t network_serial_ = 0;
  std::int64_t now_ = 0;
  std::uint32_t tick_ = 0;
  // registers (AFSM inputs then actuators)
  detail::BigVector<detail::RegSlot> regs_;
  // AFSMs
  detail::BigVector<detail::AfsmSlot> afsm_;
  detail::BigVector<std::int32_t> vars_;
  // timers
  detail::BigVector<detail::TimerSlot> timers_;
  detail::BigVector<std::uint32_t> wheel_;  ///< timer wheel: first timer of each bucket
  // suppressors / inhibitors: end of the current window (exclusive)
  detail::BigVector<std::int64_t> sup_until_;
  detail::BigVector<std::int64_t> inh_until_;
  // behaviours
  detail::BigVector<std::int32_t> gate_accum_;
  detail::BigVector<std::int32_t> gate_level_;
  detail::BigVector<std::uint8_t> gate_active_;
  detail::BigVector<std::uint32_t> gate_rise_;
  detail::BigVector<std::int64_t> gate_last_above_;
  // scheduling
  detail::BigVector<std::uint64_t> wake_;
  // delayed wires
  detail::BigVector<Value> pend_val_;
  detail::BigVector<std::uint8_t> pend_flag_;
  detail::BigVector<std::uint32_t> pend_list_;
  std::uint32_t pend_count_ = 0;
  // bus transmit list
  detail::BigVector<BusMessage> tx_;
  std::uint32_t tx_count_ = 0;
  Counters totals_{};
  // wire faults: kMaxWireFaults slots, the first wire_fault_count_ in force; the tick
  // looks at them only while one is
  detail::BigVector<detail::WireFaultSlot> wire_faults_;
  std::uint32_t wire_fault_count_ = 0;
  // trace
  std::vector<TraceEvent> trace_;
  std::size_t trace_head_ = 0;
  std::uint64_t trace_total_ = 0;
};

/// An immutable, compiled network. Cheap to copy (shared definition). Thread-safe for
/// concurrent step() calls on different contexts.
class Network {
 public:
  Network() = default;

  [[nodiscard]] Context make_context(const ContextOptions& opts = {}) const;

  /// Advances the context's clock by `dt` (>= 0) and runs one tick at the new time:
  /// injects delayed, bus and sensor messages, fires expired timers, then evaluates
  /// behaviours and runs woken AFSMs once each in the fixed topological order. Messages
  /// written during the tick reach downstream AFSMs in the same tick, except along
  /// delayed wires (loops) and bus ports. Deterministic, noexcept, allocation-free.
  StepReport step(Context& ctx, Duration dt, const StepInputs& in = {}) const noexcept;
  StepReport step(Context& ctx, double dt_seconds, const StepInputs& in = {}) const noexcept {
    return step(ctx, seconds(dt_seconds), in);
  }

  // --- lookup --------------------------------------------------------------------
  [[nodiscard]] std::optional<AfsmId> find_afsm(std::string_view name) const;
  /// "afsm.port" or an actuator name.
  [[nodiscard]] std::optional<RegisterId> find_register(std::string_view name) const;
  [[nodiscard]] std::optional<SensorId> find_sensor(std::string_view name) const;
  [[nodiscard]] std::optional<BehaviorId> find_behavior(std::string_view name) const;
  /// Bus port of the wire whose source is `wire` ("afsm.port" or sensor).
  [[nodiscard]] std::optional<BusPortId> find_bus_port(std::string_view wire) const;
  [[nodiscard]] std::optional<HostId> find_host(std::string_view name) const;
  /// The wire whose source is `source` ("afsm.port" or a sensor), local or not.
  [[nodiscard]] std::optional<WireId> find_wire(std::string_view source) const;
  /// Whether this network runs the wire's source: only there can the wire be faulted.
  [[nodiscard]] bool runs_source_of(WireId wire) const;

  // --- wire faults ----------------------------------------------------------------
  enum class WireFaultResult : std::uint8_t {
    applied,
    not_local,  ///< the wire's source runs on another host (its network applies it)
    full,       ///< kMaxWireFaults wires are faulted already
    invalid,    ///< unknown wire, or a value out of range (noise amplitude <= 0, delay)
  };
  /// Puts a fault on the wire (replacing the one it had) from the next step on: on every
  /// message its source sends from then, wherever it goes. Noexcept, allocation-free.
  WireFaultResult set_wire_fault(Context& ctx, WireId wire, const WireFault& fault) const noexcept;
  /// Removes the wire's fault (messages a delay still held are lost); false if it had none.
  bool clear_wire_fault(Context& ctx, WireId wire) const noexcept;
  /// Whether the wire of bus port `p` has a fault in force in `ctx`.
  [[nodiscard]] bool bus_port_faulted(const Context& ctx, BusPortId p) const noexcept;

  [[nodiscard]] RegisterId reg(std::string_view name) const;       ///< throws std::out_of_range
  [[nodiscard]] SensorId sensor(std::string_view name) const;      ///< throws std::out_of_range
  [[nodiscard]] AfsmId afsm(std::string_view name) const;          ///< throws std::out_of_range
  [[nodiscard]] BehaviorId behavior(std::string_view name) const;  ///< throws std::out_of_range

  [[nodiscard]] const std::string& name_of(AfsmId a) const;
  [[nodiscard]] const std::string& name_of(RegisterId r) const;
  [[nodiscard]] const std::string& name_of(BehaviorId b) const;
  [[nodiscard]] const std::string& wire_name(WireId w) const;
  [[nodiscard]] const std::string& bus_port_name(BusPortId p) const;
  [[nodiscard]] const std::string& host_name(HostId h) const;
  [[nodiscard]] const std::string& state_name(const Context& ctx, AfsmId a) const;

  [[nodiscard]] std::size_t register_count() const;
  [[nodiscard]] std::vector<std::string> register_names() const;  ///< index order
  [[nodiscard]] std::vector<std::string> hosts()
      const;  ///< every host of the description, id order
  [[nodiscard]] std::vector<HostId> local_hosts() const;  ///< hosts this network runs
  [[nodiscard]] std::size_t bus_port_count() const;
  /// Whether the sender resends the port's messages that the bus did not acknowledge
  /// (WireOptions::resend_unacknowledged); false for a port that does not exist.
  [[nodiscard]] bool resends_unacknowledged(BusPortId p) const noexcept;

  // --- introspection -------------------------------------------------------------
  [[nodiscard]] std::size_t afsm_count() const;
  [[nodiscard]] std::size_t wire_count() const;
  [[nodiscard]] std::map<std::string, std::size_t> afsm_count_by_behavior() const;  ///< "" = none
  [[nodiscard]] std::map<std::string, std::size_t> afsm_count_by_layer() const;     ///< "" = none
  [[nodiscard]] std::vector<std::string> active_behaviors(const Context& ctx) const;
  /// Names of the AFSMs and behaviour gates in execution order.
  [[nodiscard]] std::vector<std::string> schedule() const;
  /// Connections carrying a one-tick delay, as "source -> target" (explicitly delayed
  /// wires, loops closed automatically, and next_tick cross-host wires).
  [[nodiscard]] std::vector<std::string> delayed_connections() const;

  /// Graphviz DOT of the wiring: hosts and behaviours as clusters, AFSMs as boxes,
  /// suppressors and inhibitors as circled S and I nodes, delayed wires dashed, bus
  /// ports in bold blue.
  [[nodiscard]] std::string to_dot() const;

  /// Human-readable, complete dump of a context (one item per line, by name).
  [[nodiscard]] std::string to_text(const Context& ctx) const;
  /// Parses to_text() output back into a context of this network (trace not included).
  [[nodiscard]] Context context_from_text(std::string_view text) const;
  /// The trace, one event per line with names.
  [[nodiscard]] std::string format_trace(const Context& ctx) const;

  [[nodiscard]] bool valid() const { return impl_ != nullptr; }

 private:
  friend class NetworkBuilder;
  explicit Network(std::shared_ptr<const detail::Compiled> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const detail::Compiled> impl_;
};

}  // namespace hannibal::behavior
