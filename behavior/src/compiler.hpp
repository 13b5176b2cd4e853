// Internal: the build() compiler. It reads a NetworkBuilder's declarations and produces the
// detail::Compiled that a Network runs, in three phases, one file each:
//   resolve.cpp   names, types, suppressor chains, behaviours, wires and hosts; every
//                 WiringError about the user's declarations is thrown here
//   schedule.cpp  the tick order of the local AFSMs and gates (loops broken by delaying)
//   emit.cpp      the Compiled tables, one emit_* function per kind of output
// Not installed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "compiled.hpp"
#include "hannibal/behavior/builder.hpp"

namespace hannibal::behavior {

// The declarations, as given (build() sorts them by name).
struct NetworkBuilder::Impl {
  struct AfsmDecl {
    std::string name;
    std::shared_ptr<const AfsmType> type;
    AfsmOptions opts;
  };
  struct BehDecl {
    std::string name;
    BehaviorOptions opts;
  };
  struct SensorDecl {
    std::string name;
    SensorOptions opts;
  };
  struct ActDecl {
    std::string name;
    ActuatorOptions opts;
  };
  struct NodeDecl {
    std::string name;
    std::string on;
    Duration period;
  };
  struct ConnDecl {
    std::string from;
    std::string to;
    WireOptions opts;
  };
  std::vector<AfsmDecl> afsms;
  std::vector<BehDecl> behaviors;
  std::vector<SensorDecl> sensors;
  std::vector<ActDecl> actuators;
  std::vector<NodeDecl> sups;
  std::vector<NodeDecl> inhs;
  std::vector<ConnDecl> conns;
  std::unordered_map<const AfsmType*, std::shared_ptr<const AfsmType>> copies;
};

namespace compile {

using detail::kNone;

// The kind of a declared name.
enum class EK : std::uint8_t { afsm, behavior, sensor, actuator, sup, inh };

struct Ent {
  EK kind;
  std::uint32_t idx;
};

/// A resolved endpoint name.
struct End {
  enum class K : std::uint8_t { reg, src, sup, inh, behavior, afsm_only, unknown } k = K::unknown;
  std::uint32_t idx = kNone;
  bool is_actuator_or_sensor = false;
};

inline std::uint32_t u32(std::size_t n) {
  return static_cast<std::uint32_t>(n);
}

// One destination of a wire, before hosts decide where it is delivered.
struct TmpDest {
  End::K kind;
  std::uint32_t idx;  // global reg / sup / inh / behaviour
  bool user_delayed;
  std::string_view name;
};

// All connections out of one source.
struct TmpWire {
  std::uint32_t src = 0;  // global source
  bool broadcast = false;
  bool resend_unacknowledged = false;
  std::vector<TmpDest> dests;
};

class Compiler {
 public:
  Compiler(const NetworkBuilder::Impl& d, const BuildOptions& o) : d_(d), o_(o) {}
  std::shared_ptr<detail::Compiled> run();

 private:
  // resolve.cpp
  void collect_names();
  void resolve_afsms();
  End resolve(std::string_view name) const;
  std::string describe(const End& e, std::string_view name) const;
  void resolve_sups_inhs();
  void resolve_behaviors();
  void resolve_wires();
  void assign_hosts();
  // schedule.cpp
  void order();
  // emit.cpp
  void emit();
  // emit.cpp: one function per kind of output, called in this order (each uses the
  // local numbering made by the ones before it)
  void number_local_afsms();
  void emit_types();
  void emit_gates();
  void emit_nodes();
  void emit_afsms();
  void emit_actuators();
  void emit_sensors();
  void emit_suppressors();
  void emit_inhibitors();
  void emit_outputs();
  void emit_wires();
  void emit_node_summaries();
  [[nodiscard]] detail::Dest make_dest(const TmpDest& t) const;

  [[nodiscard]] const std::string& reg_host(std::uint32_t r) const {
    return r < act_base_ ? d_.afsms[afsm_order_[reg_owner_[r]]].opts.host
                         : d_.actuators[act_order_[r - act_base_]].opts.host;
  }
  [[nodiscard]] const std::string& src_host(std::uint32_t s) const {
    return s < sensor_base_ ? d_.afsms[afsm_order_[src_owner_[s]]].opts.host
                            : d_.sensors[sensor_order_[s - sensor_base_]].opts.host;
  }
  [[nodiscard]] const std::string& dest_host(const TmpDest& t) const {
    switch (t.kind) {
      case End::K::reg: return reg_host(t.idx);
      case End::K::sup: return reg_host(sup_reg_[t.idx]);
      case End::K::inh: return src_host(inh_src_[t.idx]);
      default: return beh_host_[t.idx];
    }
  }
  [[nodiscard]] std::string reg_name(std::uint32_t r) const {
    if (r >= act_base_) return d_.actuators[act_order_[r - act_base_]].name;
    const auto& a = d_.afsms[afsm_order_[reg_owner_[r]]];
    return a.name + "." + a.type->inputs()[r - reg_base_[reg_owner_[r]]].name;
  }
  [[nodiscard]] std::string src_name(std::uint32_t s) const {
    if (s >= sensor_base_) return d_.sensors[sensor_order_[s - sensor_base_]].name;
    const auto& a = d_.afsms[afsm_order_[src_owner_[s]]];
    return a.name + "." + a.type->outputs()[s - src_base_[src_owner_[s]]].name;
  }
  [[nodiscard]] const PortOptions* reg_opts(std::uint32_t r) const {
    if (r >= act_base_) return nullptr;
    const auto& a = d_.afsms[afsm_order_[reg_owner_[r]]];
    return &a.type->inputs()[r - reg_base_[reg_owner_[r]]].opts;
  }
  [[nodiscard]] const std::string& reg_type(std::uint32_t r) const {
    if (r >= act_base_) return d_.actuators[act_order_[r - act_base_]].opts.type;
    return reg_opts(r)->type;
  }
  [[nodiscard]] const std::string& src_type(std::uint32_t s) const {
    if (s >= sensor_base_) return d_.sensors[sensor_order_[s - sensor_base_]].opts.type;
    const auto& a = d_.afsms[afsm_order_[src_owner_[s]]];
    return a.type->outputs()[s - src_base_[src_owner_[s]]].opts.type;
  }
  [[nodiscard]] HostId reg_hid(std::uint32_t r) const {
    return r < act_base_ ? afsm_hid_[reg_owner_[r]] : act_hid_[r - act_base_];
  }
  [[nodiscard]] HostId src_hid(std::uint32_t s) const {
    return s < sensor_base_ ? afsm_hid_[src_owner_[s]] : sensor_hid_[s - sensor_base_];
  }
  [[nodiscard]] HostId dest_hid(const TmpDest& t) const {
    switch (t.kind) {
      case End::K::reg: return reg_hid(t.idx);
      case End::K::sup: return reg_hid(sup_reg_[t.idx]);
      case End::K::inh: return src_hid(inh_src_[t.idx]);
      default: return beh_hid_[t.idx];
    }
  }
  [[nodiscard]] bool local_id(HostId h) const { return h < local_.size() && local_[h] != 0; }
  [[nodiscard]] bool host_local(const std::string& h) const {
    auto it = host_id_.find(h);
    return it != host_id_.end() && local_[it->second] != 0;
  }

  const NetworkBuilder::Impl& d_;
  const BuildOptions& o_;
  std::unordered_map<std::string_view, Ent> names_;

  std::vector<std::uint32_t> afsm_order_, beh_order_, sensor_order_, act_order_, sup_order_,
      inh_order_;
  // types
  std::vector<const AfsmType*> types_;
  std::unordered_map<const AfsmType*, std::uint32_t> type_index_;
  std::vector<std::unordered_map<std::string_view, std::pair<bool, std::uint16_t>>> type_ports_;
  std::vector<std::uint32_t> afsm_type_;   // by sorted afsm
  std::vector<std::uint32_t> afsm_beh_;    // by sorted afsm: sorted behaviour or kNone
  std::vector<std::int32_t> afsm_params_;  // flattened, per sorted afsm
  std::vector<std::uint32_t> afsm_param_base_;
  // registers / sources
  std::vector<std::uint32_t> reg_base_, src_base_;
  std::vector<std::uint32_t> reg_owner_, src_owner_;
  std::uint32_t act_base_ = 0, n_regs_ = 0, sensor_base_ = 0, n_srcs_ = 0;
  // suppressors / inhibitors
  std::vector<std::uint32_t> sup_reg_, sup_level_, inh_src_;
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>>
      chains_;  // reg -> sups, closest first
  std::vector<std::string> sup_on_;
  // behaviours
  std::vector<std::string> beh_host_;
  std::vector<std::vector<std::uint32_t>> beh_members_;
  std::vector<std::uint8_t> beh_dynamic_;
  // wires
  std::vector<TmpWire> wires_;  // sorted by source name
  std::vector<std::uint32_t> wire_port_;
  std::vector<std::uint32_t> port_wire_;
  std::vector<std::uint32_t>
      dest_flat_base_;                  // per wire: index of its first dest in the flat numbering
  std::vector<std::uint8_t> dest_cut_;  // flat dest: removed by loop breaking
  // hosts
  std::vector<std::string> hosts_;
  std::unordered_map<std::string, HostId> host_id_;
  std::vector<std::uint8_t> local_;
  std::vector<HostId> afsm_hid_, sensor_hid_, act_hid_,
      beh_hid_;  // by sorted index; kBroadcast = none
  // ordering
  std::vector<std::uint32_t> local_afsms_;   // sorted afsm indices that are local
  std::vector<std::uint32_t> node_of_afsm_;  // sorted afsm -> node or kNone
  std::vector<std::uint32_t> local_behs_;    // sorted behaviour indices that are local
  std::vector<std::uint32_t> gate_of_beh_;   // sorted behaviour -> local gate or kNone
  std::vector<std::uint32_t> node_of_gate_;  // local gate -> node or kNone
  std::vector<std::uint32_t> schedule_;      // nodes in rank order
  std::vector<std::uint32_t> rank_of_node_;

  // emission: global index -> local (this build's hosts) index, kNone = not local
  std::vector<std::uint32_t> afsm_internal_;    // sorted afsm -> internal (schedule order)
  std::vector<std::uint32_t> internal_sorted_;  // internal -> sorted afsm
  std::vector<std::uint32_t> reg_local_, src_local_, sup_local_, inh_local_;
  std::vector<std::vector<std::uint32_t>> inh_of_src_;  // local source -> local inhibitors
  std::uint32_t n_local_outs_ = 0;                      // local sources: AFSM outputs, then sensors

  std::shared_ptr<detail::Compiled> c_;
};

}  // namespace compile
}  // namespace hannibal::behavior
