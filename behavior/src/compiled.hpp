// Internal: the compiled form of a network, written by the compiler (compiler.hpp) and read
// by network.cpp and network_info.cpp. Not installed.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "hannibal/behavior/afsm.hpp"
#include "hannibal/behavior/builder.hpp"
#include "hannibal/behavior/network.hpp"

namespace hannibal::behavior::detail {

inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
inline constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
inline constexpr std::int64_t kLongAgo = std::numeric_limits<std::int64_t>::min() / 4;

/// none: an output's first destination when it has none (unconnected or bus only).
enum class DestKind : std::uint8_t { reg = 0, sup = 1, inh = 2, gate = 3, delay = 4, none = 5 };

/// One local destination of a wire (16 bytes: a unit's wires share few cache lines). The
/// wire itself (for the trace) is known to the caller.
struct Dest {
  DestKind kind = DestKind::reg;
  std::uint16_t chain_count = 0;  ///< suppressors to check above the register
  /// reg: where its suppressor chain starts in `chain`; sup / inh / gate: its index (a
  /// suppressor's chain starts at reg_chain_begin[reg]); delay: the delay slot
  std::uint32_t target = kNone;
  std::uint32_t reg = kNone;   ///< register written (reg and sup kinds)
  std::uint32_t wake = kNone;  ///< rank of the node to wake
};
static_assert(sizeof(Dest) == 16);

struct TxInfo {
  BusPortId port = 0;
  HostId src = 0;
  HostId dst = 0;
};

/// What a message on a source reaches: 32 bytes read on every emission, holding its first
/// destination (most wires have one: an emission reads no second table); further ones are
/// in `dests`, the rarer inhibitors and bus transmissions in OutSide, read only when
/// `extra` says so.
struct OutInfo {
  static constexpr std::uint32_t kSide = 1;  ///< has inhibitors or bus transmissions (out_side)
  static constexpr std::uint32_t kMore = 2;  ///< has destinations after `first`
  Dest first{.kind = DestKind::none};
  std::uint32_t wire = kNone;                  ///< kNone: the output is not connected
  std::uint32_t more_begin = 0, more_end = 0;  ///< further destinations, in `dests`
  std::uint32_t extra = 0;  ///< kSide | kMore; 0: `first` is all an emission reaches
};
static_assert(sizeof(OutInfo) == 32);

struct OutSide {
  std::uint32_t inh_begin = 0, inh_end = 0;
  std::uint32_t tx_begin = 0, tx_end = 0;
};

/// A rule as the tick runs it: its condition, and its action called as `call(fn, api)`
/// (the callable inside the type's Action, or the Action itself).
struct RuleRt {
  When::Kind kind = When::Kind::always;
  bool plain = false;  ///< received, in any state: the common case, tested first
  std::uint16_t arg = 0;
  std::int32_t state = -1;
  void (*call)(const void* fn, Api& api) = nullptr;  ///< a fault returned is set in the Api
  const void* fn = nullptr;
};

/// An AFSM type: the counts (TypeShape, read by the Api), timers, rules and state names.
struct TypeRt : TypeShape {
  std::shared_ptr<const AfsmType> def;
  bool every_tick = false;
  std::vector<Duration> timer_period;
  std::vector<RuleRt> rules;
  std::vector<std::string> state_names;
};

struct AfsmRt {
  std::uint32_t type = 0;
  std::uint32_t reg_base = 0;
  std::uint32_t out_base = 0;
  std::uint32_t var_base = 0;
  std::uint32_t timer_base = 0;
  std::uint32_t param_base = 0;
  std::uint32_t gate = kNone;
  std::uint32_t rank = 0;
  std::uint8_t gate_mode = 0;  ///< as AfsmAt::gate_mode
};

struct GateRt {
  std::int32_t constant = 0, lo = 0, hi = 0, threshold = 0;
  std::int64_t continuance = 0;
  bool dynamic = false;       ///< has activation wires: evaluated every tick
  bool static_active = true;  ///< for non-dynamic gates
  std::uint32_t members_begin = 0, members_end = 0;
  std::uint32_t rank = kNone;
};

/// One entry of the schedule, by rank: what a run of the node reads first, in one record
/// (for an AFSM a copy of its AfsmRt fields, so a run touches no second table).
struct NodeRt : AfsmAt {       // AfsmAt::index: the AFSM, or the gate
  std::uint8_t kind = 0;       ///< 0 AFSM, 1 gate
  const TypeRt* ty = nullptr;  ///< &Compiled::types[type] (AFSMs)
  std::uint32_t type = 0;
  std::uint32_t out_base = 0;
  std::uint32_t dest_begin = kNone;  ///< the first of its outputs' further destinations
  // state its outputs are likely to touch (kNone: none), for prefetching
  std::uint32_t inh = kNone;   ///< an inhibitor on one of its outputs
  std::uint32_t sup = kNone;   ///< a suppressor its wires reach or pass
  std::uint32_t slot = kNone;  ///< a delay slot of its wires
};

/// Description of one connection kept for DOT and introspection.
struct EdgeMeta {
  std::uint32_t wire = 0;
  std::uint32_t index = kNone;  ///< local register / suppressor / inhibitor / gate index
  std::string remote;           ///< target name when the target is not local
  DestKind kind = DestKind::reg;
  bool local = true;  ///< target runs in this network
  bool delayed = false;
  bool bus = false;  ///< crosses hosts
};

struct SupMeta {
  std::string name;
  std::int64_t period = 0;
  std::uint32_t reg = kNone;  ///< local register index
  std::string on;             ///< what it is placed on
};

struct InhMeta {
  std::string name;
  std::int64_t period = 0;
  std::uint32_t out = kNone;  ///< local source index
};

struct Compiled {
  std::uint64_t serial = 0;

  // run-time tables ---------------------------------------------------------------
  std::vector<TypeRt> types;
  BigVector<AfsmRt> afsms;  ///< local AFSMs, in schedule order
  BigVector<NodeRt> nodes;  ///< by rank
  BigVector<GateRt> gates;  ///< local behaviours, by name
  BigVector<std::uint32_t> gate_members;
  BigVector<OutInfo> outs;      ///< local AFSM outputs, then local sensors
  BigVector<OutSide> out_side;  ///< by source, as outs
  BigVector<Dest> dests;        ///< sources' destinations after their first (OutInfo::more_*)
  BigVector<TxInfo> txs;
  BigVector<std::uint32_t> chain;  ///< suppressor indices, closest to the register first
  BigVector<std::uint32_t> reg_chain_begin, reg_chain_count;  ///< per register
  BigVector<std::uint32_t> inh_list;  ///< inhibitor indices, per output range
  BigVector<std::int64_t> sup_period, inh_period;
  BigVector<Dest> delay_dests;                              ///< by delay slot
  BigVector<std::uint32_t> delay_wire;                      ///< by delay slot
  BigVector<std::uint32_t> port_dest_begin, port_dest_end;  ///< by bus port
  BigVector<Dest> port_dests;
  BigVector<std::uint32_t> sensor_out;  ///< sensor index -> local source index or kNone
  BigVector<std::int32_t> params;
  BigVector<std::int32_t> var_init;
  BigVector<std::uint32_t> timer_owner;  ///< timer -> AFSM
  BigVector<std::uint32_t> timer_rank;   ///< timer -> rank of its AFSM
  BigVector<std::int64_t> timer_period;  ///< timer -> its declared period (ns)
  BigVector<std::uint64_t> continuous;   ///< wake mask applied every tick
  BigVector<std::uint64_t> all_afsms;    ///< wake mask of the first tick
  BigVector<std::uint8_t> local_host;    ///< by HostId
  std::uint32_t n_regs = 0;
  std::uint32_t n_vars = 0;
  std::uint32_t n_timers = 0;
  std::uint32_t n_sups = 0, n_inhs = 0;
  std::uint32_t n_words = 0;
  std::uint32_t tx_capacity = 0;
  bool prefetch = false;  ///< large network: run the prefetch pipeline in the tick

  // names and meta ----------------------------------------------------------------
  std::vector<std::string> afsm_names;
  std::vector<HostId> afsm_host_id;
  std::uint32_t n_afsm_regs = 0;         ///< registers [0, n) are AFSM inputs, then actuators
  std::vector<std::uint32_t> reg_owner;  ///< AFSM index, kNone for actuators
  std::vector<std::string> sensor_names;
  std::vector<std::string> gate_names, gate_layer;
  std::vector<BehaviorKind> gate_kind;
  std::vector<std::uint32_t> afsm_layer_id;  ///< index in layer_names
  std::vector<std::string> layer_names;

  [[nodiscard]] const std::string& afsm_host(std::uint32_t a) const {
    return host_names[afsm_host_id[a]];
  }
  [[nodiscard]] const std::string& edge_target(const EdgeMeta& e) const {
    if (!e.local) return e.remote;
    switch (e.kind) {
      case DestKind::reg: return names().reg[e.index];
      case DestKind::sup: return sups[e.index].name;
      case DestKind::inh: return inhs[e.index].name;
      case DestKind::gate:
      case DestKind::delay:
      case DestKind::none: break;  // edges name what they reach, never a delay slot
    }
    return gate_names[e.index];
  }
  std::vector<std::string> wire_names;     ///< every wire of the description
  std::vector<std::uint32_t> wire_port;    ///< wire -> bus port or kNone
  std::vector<std::uint32_t> port_wire;    ///< bus port -> wire
  std::vector<std::uint8_t> port_resend;   ///< bus port -> 1: resent when not acknowledged
  std::vector<std::uint32_t> out_of_wire;  ///< wire -> local source or kNone
  std::uint32_t n_afsm_outs = 0;           ///< sources [0, n) are AFSM outputs, then local sensors
  std::vector<std::uint32_t>
      local_sensor_names;  ///< local sensor k (source n_afsm_outs + k) -> sensor index
  std::vector<std::string> host_names;
  std::vector<EdgeMeta> edges;  ///< per wire, sorted by wire
  std::vector<std::uint32_t> wire_edge_begin, wire_edge_end;
  std::vector<std::string> wire_src_host;
  std::vector<SupMeta> sups;
  std::vector<InhMeta> inhs;
  std::vector<std::string> actuator_names;
  std::vector<std::string> actuator_host;
  std::vector<std::string> sensor_host;

  std::unordered_map<std::string, std::uint32_t> sensor_index, host_index;

  /// Register and source names, built on first use (millions of strings in a large network).
  struct Names {
    std::vector<std::string> reg, out;
  };
  const Names& names() const {
    std::call_once(names_once_, [this] {
      auto n = std::make_unique<Names>();
      n->reg.reserve(n_regs);
      n->out.reserve(outs.size());
      for (std::uint32_t a = 0; a < afsms.size(); ++a) {
        const auto& ty = types[afsms[a].type];
        for (const auto& p : ty.def->inputs()) n->reg.push_back(afsm_names[a] + "." + p.name);
      }
      for (const auto& act : actuator_names) n->reg.push_back(act);
      for (std::uint32_t a = 0; a < afsms.size(); ++a) {
        const auto& ty = types[afsms[a].type];
        for (const auto& p : ty.def->outputs()) n->out.push_back(afsm_names[a] + "." + p.name);
      }
      for (const auto k : local_sensor_names) n->out.push_back(sensor_names[k]);
      names_ = std::move(n);
    });
    return *names_;
  }

  /// Name -> index maps, built on first use (they are the costliest part of a large build).
  struct Lookup {
    std::unordered_map<std::string_view, std::uint32_t> afsm, reg, gate, wire;
  };
  const Lookup& lookup() const {
    std::call_once(lookup_once_, [this] {
      auto l = std::make_unique<Lookup>();
      auto fill = [](auto& m, const std::vector<std::string>& names) {
        m.reserve(names.size());
        for (std::uint32_t i = 0; i < names.size(); ++i) m.emplace(std::string_view(names[i]), i);
      };
      fill(l->afsm, afsm_names);
      fill(l->reg, names().reg);
      fill(l->gate, gate_names);
      fill(l->wire, wire_names);
      lookup_ = std::move(l);
    });
    return *lookup_;
  }

 private:
  mutable std::once_flag names_once_;
  mutable std::unique_ptr<Names> names_;
  mutable std::once_flag lookup_once_;
  mutable std::unique_ptr<Lookup> lookup_;
};

/// Executes one tick on a context. Lives on the stack of Network::step().
class Runtime {
 public:
  Runtime(const Compiled& c, Context& x) noexcept : c_(c), x_(x), h_(hot(c, x)) {}
  StepReport tick(Duration dt, const StepInputs& in) noexcept;
  void arm_timer(std::uint32_t timer, std::int64_t deadline) noexcept;
  /// Starts the timer with its declared period (Compiled::timer_period).
  void arm_timer_default(std::uint32_t timer, std::int64_t now) noexcept;
  void disarm_timer(std::uint32_t timer) noexcept;

  // Timer wheel: a timer with a deadline is in the list of bucket (deadline >> kWheelShift)
  // mod kWheelSize; a tick scans the buckets its clock advance covers and fires the timers
  // that are due (the order of expiry within a tick has no effect). O(1) per start and
  // stop. Also used by context_from_text to rebuild the lists.
  static constexpr unsigned kWheelShift = 20;        // buckets of 1.05 ms
  static constexpr std::uint32_t kWheelSize = 4096;  // one turn: 4.3 s
  static void wheel_insert(Context& x, std::uint32_t timer) noexcept;
  static void wheel_unlink(Context& x, std::uint32_t timer) noexcept;

 private:
  // Checked: a wire fault is in force or the trace is on, so emissions look for their wire's
  // fault and deliveries record trace events. The tick picks one of the two instances once,
  // so a tick without either runs no check for them at all.
  template <bool Checked>
  void deliver(const Dest& d, Value v, std::uint32_t wire) noexcept;
  template <bool Checked>
  void emit(std::uint32_t out, Value v) noexcept;
  template <bool Checked>
  void propagate(const OutInfo& o, const OutSide* side, Value v) noexcept;
  bool pass_wire_fault(std::uint32_t out, Value& v) noexcept;
  void inject_wire_faults() noexcept;
  template <bool Checked>
  void run_afsm(const NodeRt& af) noexcept;
  bool fires(const RuleRt& r, const NodeRt& af) const noexcept;
  template <bool Checked>
  void run_nodes(std::uint64_t* wake_words) noexcept;
  template <bool Checked>
  void inject_sensors(std::span<const SensorInput> in) noexcept;
  void eval_gate(std::uint32_t g) noexcept;
  template <bool Checked>
  void run_prefetching(std::uint64_t* wake_words) noexcept;
  void prefetch_dest(const Dest& d) const noexcept;
  void prefetch_pending(std::uint32_t i, std::uint32_t n) noexcept;
  void prefetch_sensor(std::span<const SensorInput> in, std::size_t i) noexcept;
  // (not const: it sets the context's wake bits, through a raw pointer)
  void wake(std::uint32_t rank) noexcept {  // NOLINT(readability-make-member-function-const)
    if (rank != kNone) h_.wake[rank >> 6] |= std::uint64_t{1} << (rank & 63U);
  }
  void expire_timers(std::int64_t before) noexcept;
  template <bool Checked>
  void deliver_reg(const Dest& d, std::uint32_t chain_begin, std::uint32_t chain_count, Value v,
                   std::uint32_t wire) noexcept;
  template <bool Checked>
  void trace(TraceEvent::Kind k, std::uint32_t wire, std::uint8_t tkind, std::uint32_t target,
             Value v) noexcept {
    if constexpr (Checked) {
      if (tracing_) [[unlikely]]
        record(k, wire, tkind, target, v);
    }
  }
  void record(TraceEvent::Kind k, std::uint32_t wire, std::uint8_t tkind, std::uint32_t target,
              Value v) noexcept;

  /// The arrays the tick touches most, as raw pointers (one load per access instead of
  /// two, through c_ or x_ and the vector).
  struct Hot {
    RegSlot* regs;
    AfsmSlot* afsm;
    std::int32_t* vars;
    TimerSlot* timers;
    std::uint64_t* wake;
    std::int64_t* sup_until;
    std::int64_t* inh_until;
    std::uint8_t* gate_active;
    std::uint32_t* gate_rise;
    std::int32_t* gate_accum;
    std::uint8_t* pend_flag;
    std::uint32_t* pend_list;
    Value* pend_val;
    const NodeRt* nodes;
    const OutInfo* outs;
    const OutSide* out_side;
    const Dest* dests;
    const std::uint32_t* chain;
    const std::uint32_t* inh_list;
    const std::int64_t* sup_period;
    const std::int64_t* inh_period;
    const std::int32_t* params;
    const std::uint32_t* reg_chain_begin;
    std::uint32_t* wheel;
    const std::int64_t* timer_period;
  };
  static Hot hot(const Compiled& c, Context& x) noexcept {
    return Hot{x.regs_.data(),       x.afsm_.data(),           x.vars_.data(),
               x.timers_.data(),     x.wake_.data(),           x.sup_until_.data(),
               x.inh_until_.data(),  x.gate_active_.data(),    x.gate_rise_.data(),
               x.gate_accum_.data(), x.pend_flag_.data(),      x.pend_list_.data(),
               x.pend_val_.data(),   c.nodes.data(),           c.outs.data(),
               c.out_side.data(),    c.dests.data(),           c.chain.data(),
               c.inh_list.data(),    c.sup_period.data(),      c.inh_period.data(),
               c.params.data(),      c.reg_chain_begin.data(), x.wheel_.data(),
               c.timer_period.data()};
  }

  const Compiled& c_;
  Context& x_;
  Hot h_;
  StepReport rep_{};
  std::int64_t now_ = 0;
  std::uint32_t tick_ = 0;
  bool tracing_ = false;
  Api api_;  ///< the rules' Api: its time is set once per tick, its AFSM per run
};

}  // namespace hannibal::behavior::detail
