// NetworkBuilder: declarations and the compiler that turns them into a Network.
#include "hannibal/behavior/builder.hpp"

#include <algorithm>
#include <atomic>
#include <map>
#include <numeric>
#include <queue>
#include <set>
#include <string_view>
#include <unordered_map>

#include "compiled.hpp"

namespace hannibal::behavior {

using detail::kNone;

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

NetworkBuilder::NetworkBuilder() : impl_(std::make_unique<Impl>()) {}
NetworkBuilder::~NetworkBuilder() = default;
NetworkBuilder::NetworkBuilder(NetworkBuilder&&) noexcept = default;
NetworkBuilder& NetworkBuilder::operator=(NetworkBuilder&&) noexcept = default;

NetworkBuilder& NetworkBuilder::afsm(std::string name, std::shared_ptr<const AfsmType> type, AfsmOptions opts) {
  if (!type) throw WiringError("AFSM '" + name + "' has no type");
  impl_->afsms.push_back(Impl::AfsmDecl{std::move(name), std::move(type), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::afsm(std::string name, const AfsmType& type, AfsmOptions opts) {
  auto& copy = impl_->copies[&type];
  if (!copy) copy = std::make_shared<const AfsmType>(type);
  return afsm(std::move(name), copy, std::move(opts));
}

NetworkBuilder& NetworkBuilder::behavior(std::string name, BehaviorOptions opts) {
  impl_->behaviors.push_back(Impl::BehDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::sensor(std::string name, SensorOptions opts) {
  impl_->sensors.push_back(Impl::SensorDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::actuator(std::string name, ActuatorOptions opts) {
  impl_->actuators.push_back(Impl::ActDecl{std::move(name), std::move(opts)});
  return *this;
}

NetworkBuilder& NetworkBuilder::suppressor(std::string name, std::string on, Duration period) {
  if (period < Duration::zero()) throw WiringError("suppressor '" + name + "' has a negative period");
  impl_->sups.push_back(Impl::NodeDecl{std::move(name), std::move(on), period});
  return *this;
}

NetworkBuilder& NetworkBuilder::inhibitor(std::string name, std::string on, Duration period) {
  if (period < Duration::zero()) throw WiringError("inhibitor '" + name + "' has a negative period");
  impl_->inhs.push_back(Impl::NodeDecl{std::move(name), std::move(on), period});
  return *this;
}

NetworkBuilder& NetworkBuilder::connect(std::string from, std::string to, WireOptions opts) {
  impl_->conns.push_back(Impl::ConnDecl{std::move(from), std::move(to), opts});
  return *this;
}

NetworkBuilder& NetworkBuilder::connect(const std::string& from, std::initializer_list<std::string> to,
                                        WireOptions opts) {
  for (const auto& t : to) impl_->conns.push_back(Impl::ConnDecl{from, t, opts});
  return *this;
}

namespace {

std::atomic<std::uint64_t> g_serial{1};

enum class EK : std::uint8_t { afsm, behavior, sensor, actuator, sup, inh };

const char* ek_name(EK k) {
  switch (k) {
    case EK::afsm: return "AFSM";
    case EK::behavior: return "behaviour";
    case EK::sensor: return "sensor";
    case EK::actuator: return "actuator";
    case EK::sup: return "suppressor";
    case EK::inh: return "inhibitor";
  }
  return "?";
}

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

std::string q(std::string_view s) { return "'" + std::string(s) + "'"; }

template <class T>
std::vector<std::uint32_t> sorted_by_name(const std::vector<T>& v) {
  std::vector<std::uint32_t> order(v.size());
  std::iota(order.begin(), order.end(), 0U);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return v[a].name < v[b].name; });
  return order;
}

std::uint32_t u32(std::size_t n) { return static_cast<std::uint32_t>(n); }

struct TmpDest {
  End::K kind;
  std::uint32_t idx;  // global reg / sup / inh / behaviour
  bool user_delayed;
  std::string_view name;
};

detail::DestKind dest_kind_of(End::K k) {
  switch (k) {
    case End::K::sup: return detail::DestKind::sup;
    case End::K::inh: return detail::DestKind::inh;
    case End::K::behavior: return detail::DestKind::gate;
    default: return detail::DestKind::reg;
  }
}

struct TmpWire {
  std::uint32_t src = 0;  // global source
  bool broadcast = false;
  std::vector<TmpDest> dests;
};

class Compiler {
 public:
  Compiler(const NetworkBuilder::Impl& d, const BuildOptions& o) : d_(d), o_(o) {}
  std::shared_ptr<detail::Compiled> run();

 private:
  void collect_names();
  void resolve_afsms();
  End resolve(std::string_view name) const;
  std::string describe(const End& e, std::string_view name) const;
  void resolve_sups_inhs();
  void resolve_behaviors();
  void resolve_wires();
  void assign_hosts();
  void order();
  void emit();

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

  std::vector<std::uint32_t> afsm_order_, beh_order_, sensor_order_, act_order_, sup_order_, inh_order_;
  // types
  std::vector<const AfsmType*> types_;
  std::unordered_map<const AfsmType*, std::uint32_t> type_index_;
  std::vector<std::unordered_map<std::string_view, std::pair<bool, std::uint16_t>>> type_ports_;
  std::vector<std::uint32_t> afsm_type_;     // by sorted afsm
  std::vector<std::uint32_t> afsm_beh_;      // by sorted afsm: sorted behaviour or kNone
  std::vector<std::int32_t> afsm_params_;    // flattened, per sorted afsm
  std::vector<std::uint32_t> afsm_param_base_;
  // registers / sources
  std::vector<std::uint32_t> reg_base_, src_base_;
  std::vector<std::uint32_t> reg_owner_, src_owner_;
  std::uint32_t act_base_ = 0, n_regs_ = 0, sensor_base_ = 0, n_srcs_ = 0;
  // suppressors / inhibitors
  std::vector<std::uint32_t> sup_reg_, sup_level_, inh_src_;
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> chains_;  // reg -> sups, closest first
  std::vector<std::string> sup_on_;
  // behaviours
  std::vector<std::string> beh_host_;
  std::vector<std::vector<std::uint32_t>> beh_members_;
  std::vector<std::uint8_t> beh_dynamic_;
  // wires
  std::vector<TmpWire> wires_;  // sorted by source name
  std::vector<std::uint32_t> wire_port_;
  std::vector<std::uint32_t> port_wire_;
  std::vector<std::uint32_t> dest_flat_base_;  // per wire: index of its first dest in the flat numbering
  std::vector<std::uint8_t> dest_cut_;         // flat dest: removed by loop breaking
  // hosts
  std::vector<std::string> hosts_;
  std::unordered_map<std::string, HostId> host_id_;
  std::vector<std::uint8_t> local_;
  std::vector<HostId> afsm_hid_, sensor_hid_, act_hid_, beh_hid_;  // by sorted index; kBroadcast = none
  // ordering
  std::vector<std::uint32_t> local_afsms_;        // sorted afsm indices that are local
  std::vector<std::uint32_t> node_of_afsm_;       // sorted afsm -> node or kNone
  std::vector<std::uint32_t> local_behs_;         // sorted behaviour indices that are local
  std::vector<std::uint32_t> gate_of_beh_;        // sorted behaviour -> local gate or kNone
  std::vector<std::uint32_t> node_of_gate_;       // local gate -> node or kNone
  std::vector<std::uint32_t> schedule_;           // nodes in rank order
  std::vector<std::uint32_t> rank_of_node_;

  std::shared_ptr<detail::Compiled> c_;
};

void Compiler::collect_names() {
  afsm_order_ = sorted_by_name(d_.afsms);
  beh_order_ = sorted_by_name(d_.behaviors);
  sensor_order_ = sorted_by_name(d_.sensors);
  act_order_ = sorted_by_name(d_.actuators);
  sup_order_ = sorted_by_name(d_.sups);
  inh_order_ = sorted_by_name(d_.inhs);
  names_.reserve(d_.afsms.size() + d_.behaviors.size() + d_.sensors.size() + d_.actuators.size() + d_.sups.size() +
                 d_.inhs.size());
  auto add = [&](const std::string& n, EK k, std::uint32_t i) {
    if (n.empty()) throw WiringError(std::string("a ") + ek_name(k) + " needs a name");
    if (n.find_first_of(" \t\r\n") != std::string::npos)
      throw WiringError(std::string("the ") + ek_name(k) + " name " + q(n) + " contains whitespace");
    auto [it, ok] = names_.emplace(std::string_view(n), Ent{k, i});
    if (!ok)
      throw WiringError("duplicate name " + q(n) + ": declared as a " + ek_name(it->second.kind) + " and as a " +
                        ek_name(k));
  };
  for (std::uint32_t i = 0; i < afsm_order_.size(); ++i) add(d_.afsms[afsm_order_[i]].name, EK::afsm, i);
  for (std::uint32_t i = 0; i < beh_order_.size(); ++i) add(d_.behaviors[beh_order_[i]].name, EK::behavior, i);
  for (std::uint32_t i = 0; i < sensor_order_.size(); ++i) add(d_.sensors[sensor_order_[i]].name, EK::sensor, i);
  for (std::uint32_t i = 0; i < act_order_.size(); ++i) add(d_.actuators[act_order_[i]].name, EK::actuator, i);
  for (std::uint32_t i = 0; i < sup_order_.size(); ++i) add(d_.sups[sup_order_[i]].name, EK::sup, i);
  for (std::uint32_t i = 0; i < inh_order_.size(); ++i) add(d_.inhs[inh_order_[i]].name, EK::inh, i);
}

void Compiler::resolve_afsms() {
  const std::size_t n = afsm_order_.size();
  afsm_type_.resize(n);
  afsm_beh_.assign(n, kNone);
  reg_base_.resize(n);
  src_base_.resize(n);
  afsm_param_base_.resize(n);
  std::unordered_map<std::string_view, const AfsmType*> type_names;
  std::uint32_t regs = 0, srcs = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const auto& a = d_.afsms[afsm_order_[i]];
    const AfsmType* t = a.type.get();
    auto it = type_index_.find(t);
    if (it == type_index_.end()) {
      auto [tn, fresh] = type_names.emplace(std::string_view(t->name()), t);
      if (!fresh && tn->second != t)
        throw WiringError("two different AFSM types are named " + q(t->name()) + " (AFSM " + q(a.name) + ")");
      it = type_index_.emplace(t, u32(types_.size())).first;
      types_.push_back(t);
      auto& ports = type_ports_.emplace_back();
      for (std::size_t p = 0; p < t->inputs().size(); ++p)
        ports.emplace(std::string_view(t->inputs()[p].name), std::pair{false, static_cast<std::uint16_t>(p)});
      for (std::size_t p = 0; p < t->outputs().size(); ++p)
        ports.emplace(std::string_view(t->outputs()[p].name), std::pair{true, static_cast<std::uint16_t>(p)});
    }
    afsm_type_[i] = it->second;
    if (a.opts.host.empty()) throw WiringError("AFSM " + q(a.name) + " has an empty host name");
    if (!a.opts.behavior.empty()) {
      auto b = names_.find(a.opts.behavior);
      if (b == names_.end() || b->second.kind != EK::behavior)
        throw WiringError("AFSM " + q(a.name) + " names unknown behaviour " + q(a.opts.behavior));
      afsm_beh_[i] = b->second.idx;
    }
    reg_base_[i] = regs;
    src_base_[i] = srcs;
    regs += u32(t->inputs().size());
    srcs += u32(t->outputs().size());
    afsm_param_base_[i] = u32(afsm_params_.size());
    for (const auto& p : t->params()) afsm_params_.push_back(p.value);
    for (const auto& [pn, pv] : a.opts.params) {
      const auto& ps = t->params();
      // Named capture: clang 14 (clang-tidy) cannot capture a structured binding.
      auto f = std::find_if(ps.begin(), ps.end(), [&pn = pn](const AfsmType::Named& x) { return x.name == pn; });
      if (f == ps.end())
        throw WiringError("AFSM " + q(a.name) + " sets unknown param " + q(pn) + " of type " + q(t->name()));
      afsm_params_[afsm_param_base_[i] + static_cast<std::uint32_t>(f - ps.begin())] = pv;
    }
  }
  act_base_ = regs;
  n_regs_ = regs + u32(act_order_.size());
  sensor_base_ = srcs;
  n_srcs_ = srcs + u32(sensor_order_.size());
  reg_owner_.resize(act_base_);
  src_owner_.resize(sensor_base_);
  for (std::uint32_t i = 0; i < n; ++i) {
    const AfsmType* t = types_[afsm_type_[i]];
    for (std::size_t p = 0; p < t->inputs().size(); ++p) reg_owner_[reg_base_[i] + p] = i;
    for (std::size_t p = 0; p < t->outputs().size(); ++p) src_owner_[src_base_[i] + p] = i;
  }
  // a name such as "a.b" must not be both an entity and port b of AFSM a
  auto check_ambiguous = [&](const std::string& full, EK kind) {
    const auto dot = full.rfind('.');
    if (dot == std::string::npos) return;
    const std::string_view fv(full);
    auto it = names_.find(fv.substr(0, dot));
    if (it == names_.end() || it->second.kind != EK::afsm) return;
    if (type_ports_[afsm_type_[it->second.idx]].count(fv.substr(dot + 1)) != 0)
      throw WiringError("ambiguous name " + q(full) + ": a " + ek_name(kind) + " and a port of AFSM " +
                        q(fv.substr(0, dot)));
  };
  for (const auto& x : d_.behaviors) check_ambiguous(x.name, EK::behavior);
  for (const auto& x : d_.sensors) check_ambiguous(x.name, EK::sensor);
  for (const auto& x : d_.actuators) check_ambiguous(x.name, EK::actuator);
  for (const auto& x : d_.sups) check_ambiguous(x.name, EK::sup);
  for (const auto& x : d_.inhs) check_ambiguous(x.name, EK::inh);
  for (auto idx : sensor_order_)
    if (d_.sensors[idx].opts.host.empty()) throw WiringError("sensor " + q(d_.sensors[idx].name) + " has an empty host name");
  for (auto idx : act_order_)
    if (d_.actuators[idx].opts.host.empty())
      throw WiringError("actuator " + q(d_.actuators[idx].name) + " has an empty host name");
}

End Compiler::resolve(std::string_view name) const {
  End e;
  // "afsm.port" first (the common case: one lookup); names that could be read both ways are
  // rejected by check_ambiguous_names()
  const auto dot = name.rfind('.');
  std::uint32_t prefix_afsm = kNone;
  if (dot != std::string_view::npos) {
    auto it = names_.find(name.substr(0, dot));
    if (it != names_.end() && it->second.kind == EK::afsm) {
      prefix_afsm = it->second.idx;
      const auto& ports = type_ports_[afsm_type_[prefix_afsm]];
      if (auto p = ports.find(name.substr(dot + 1)); p != ports.end()) {
        e.k = p->second.first ? End::K::src : End::K::reg;
        e.idx = (p->second.first ? src_base_[prefix_afsm] : reg_base_[prefix_afsm]) + p->second.second;
        return e;
      }
    }
  }
  if (auto it = names_.find(name); it != names_.end()) {
    e.idx = it->second.idx;
    switch (it->second.kind) {
      case EK::afsm: e.k = End::K::afsm_only; break;
      case EK::behavior: e.k = End::K::behavior; break;
      case EK::sensor: e.k = End::K::src; e.idx += sensor_base_; e.is_actuator_or_sensor = true; break;
      case EK::actuator: e.k = End::K::reg; e.idx += act_base_; e.is_actuator_or_sensor = true; break;
      case EK::sup: e.k = End::K::sup; break;
      case EK::inh: e.k = End::K::inh; break;
    }
    return e;
  }
  if (prefix_afsm == kNone) return e;
  {
    const AfsmType* t = types_[afsm_type_[prefix_afsm]];
    std::string list;
    for (const auto& x : t->inputs()) list += (list.empty() ? "" : ", ") + x.name;
    for (const auto& x : t->outputs()) list += (list.empty() ? "" : ", ") + x.name;
    throw WiringError("AFSM " + q(name.substr(0, dot)) + " (type " + q(t->name()) + ") has no port " +
                      q(name.substr(dot + 1)) + "; its ports are: " + (list.empty() ? "(none)" : list));
  }
}

std::string Compiler::describe(const End& e, std::string_view name) const {
  switch (e.k) {
    case End::K::reg: return q(name) + (e.is_actuator_or_sensor ? " is an actuator" : " is an input port");
    case End::K::src: return q(name) + (e.is_actuator_or_sensor ? " is a sensor" : " is an output port");
    case End::K::sup: return q(name) + " is a suppressor";
    case End::K::inh: return q(name) + " is an inhibitor";
    case End::K::behavior: return q(name) + " is a behaviour";
    case End::K::afsm_only: {
      std::string list;
      for (const auto& x : types_[afsm_type_[e.idx]]->inputs()) list += (list.empty() ? "" : ", ") + x.name;
      return q(name) + " is an AFSM (name a port: inputs " + (list.empty() ? "(none)" : list) + ")";
    }
    case End::K::unknown: break;
  }
  return q(name) + " is unknown";
}

void Compiler::resolve_sups_inhs() {
  const std::size_t ns = sup_order_.size();
  sup_reg_.assign(ns, kNone);
  sup_level_.assign(ns, kNone);
  sup_on_.resize(ns);
  std::unordered_map<std::uint32_t, std::uint32_t> on_reg;
  std::vector<std::uint32_t> on_sup(ns, kNone);
  for (std::uint32_t s = 0; s < ns; ++s) {
    const auto& decl = d_.sups[sup_order_[s]];
    sup_on_[s] = decl.on;
    const End e = resolve(decl.on);
    if (e.k == End::K::unknown) throw WiringError("suppressor " + q(decl.name) + " is placed on unknown " + q(decl.on));
    if (e.k == End::K::reg) {
      auto [it, ok] = on_reg.emplace(e.idx, s);
      if (!ok)
        throw WiringError("two suppressors on " + q(decl.on) + ": " + q(d_.sups[sup_order_[it->second]].name) +
                          " and " + q(decl.name) + " (place one on the other to choose which dominates)");
    } else if (e.k == End::K::sup) {
      if (e.idx == s) throw WiringError("suppressor " + q(decl.name) + " is placed on itself");
      if (on_sup[e.idx] != kNone)
        throw WiringError("two suppressors on " + q(decl.on) + ": " + q(d_.sups[sup_order_[on_sup[e.idx]]].name) +
                          " and " + q(decl.name));
      on_sup[e.idx] = s;
    } else {
      throw WiringError("type mismatch: suppressor " + q(decl.name) +
                        " must sit on an input port, an actuator or a suppressor, but " + describe(e, decl.on));
    }
  }
  for (const auto& [reg, top] : on_reg) {
    auto& chain = chains_[reg];
    std::uint32_t s = top;
    while (s != kNone) {
      if (sup_reg_[s] != kNone) break;
      sup_reg_[s] = reg;
      sup_level_[s] = u32(chain.size());
      chain.push_back(s);
      s = on_sup[s];
    }
  }
  for (std::uint32_t s = 0; s < ns; ++s)
    if (sup_reg_[s] == kNone)
      throw WiringError("suppressor " + q(d_.sups[sup_order_[s]].name) +
                        " does not reach any register (suppressors placed on each other in a loop)");

  inh_src_.assign(inh_order_.size(), kNone);
  for (std::uint32_t i = 0; i < inh_order_.size(); ++i) {
    const auto& decl = d_.inhs[inh_order_[i]];
    const End e = resolve(decl.on);
    if (e.k == End::K::unknown) throw WiringError("inhibitor " + q(decl.name) + " is placed on unknown " + q(decl.on));
    if (e.k != End::K::src)
      throw WiringError("type mismatch: inhibitor " + q(decl.name) + " must sit on an output port or a sensor, but " +
                        describe(e, decl.on));
    inh_src_[i] = e.idx;
  }
}

void Compiler::resolve_behaviors() {
  const std::size_t nb = beh_order_.size();
  beh_host_.assign(nb, std::string{});
  beh_members_.assign(nb, {});
  beh_dynamic_.assign(nb, 0);
  for (std::uint32_t i = 0; i < afsm_order_.size(); ++i) {
    const std::uint32_t b = afsm_beh_[i];
    if (b == kNone) continue;
    const auto& a = d_.afsms[afsm_order_[i]];
    if (beh_members_[b].empty()) {
      beh_host_[b] = a.opts.host;
    } else if (beh_host_[b] != a.opts.host) {
      throw WiringError("behaviour " + q(d_.behaviors[beh_order_[b]].name) + " spans hosts: AFSM " +
                        q(d_.afsms[afsm_order_[beh_members_[b].front()]].name) + " is on " + q(beh_host_[b]) +
                        " but AFSM " + q(a.name) + " is on " + q(a.opts.host));
    }
    beh_members_[b].push_back(i);
  }
  for (std::uint32_t b = 0; b < nb; ++b) {
    const auto& act = d_.behaviors[beh_order_[b]].opts.activation;
    if (act.received_min > act.received_max)
      throw WiringError("behaviour " + q(d_.behaviors[beh_order_[b]].name) + ": received-activation range (" +
                        std::to_string(act.received_min) + " " + std::to_string(act.received_max) + ") is empty");
    if (act.continuance < Duration::zero())
      throw WiringError("behaviour " + q(d_.behaviors[beh_order_[b]].name) + " has a negative continuance");
  }
}

void Compiler::resolve_wires() {
  struct Flat {
    std::uint32_t src;
    TmpDest dest;
    bool broadcast;
  };
  std::vector<Flat> conns;
  conns.reserve(d_.conns.size());
  for (const auto& cd : d_.conns) {
    const End from = resolve(cd.from);
    if (from.k == End::K::unknown) throw WiringError("wire from unknown " + q(cd.from) + " (to " + q(cd.to) + ")");
    if (from.k != End::K::src)
      throw WiringError("type mismatch: wire " + q(cd.from) + " -> " + q(cd.to) +
                        ": a wire starts at an output port or a sensor, but " + describe(from, cd.from));
    const End to = resolve(cd.to);
    if (to.k == End::K::unknown) throw WiringError("wire from " + q(cd.from) + " to unknown " + q(cd.to));
    if (to.k == End::K::src || to.k == End::K::afsm_only)
      throw WiringError("type mismatch: wire " + q(cd.from) + " -> " + q(cd.to) +
                        ": a wire ends at an input port, actuator, suppressor, inhibitor or behaviour, but " +
                        describe(to, cd.to));
    const std::string& st = src_type(from.idx);
    const std::string* tt = nullptr;
    if (to.k == End::K::reg) tt = &reg_type(to.idx);
    if (to.k == End::K::sup) tt = &reg_type(sup_reg_[to.idx]);
    if (tt != nullptr && !st.empty() && !tt->empty() && st != *tt)
      throw WiringError("type mismatch: wire " + q(cd.from) + " carries " + q(st) + " but " + q(cd.to) +
                        " expects " + q(*tt));
    if (to.k == End::K::behavior && beh_members_[to.idx].empty())
      throw WiringError("wire " + q(cd.from) + " activates behaviour " + q(cd.to) + ", which has no AFSMs");
    conns.push_back(Flat{from.idx, TmpDest{to.k, to.idx, cd.opts.delayed, std::string_view(cd.to)}, cd.opts.broadcast});
  }
  // Order-independent layout: wires by source index (sources are numbered by sorted AFSM
  // name and port, then sorted sensor name), destinations by target name.
  std::sort(conns.begin(), conns.end(), [](const Flat& a, const Flat& b) {
    if (a.src != b.src) return a.src < b.src;
    if (a.dest.name != b.dest.name) return a.dest.name < b.dest.name;
    return a.dest.user_delayed < b.dest.user_delayed;
  });
  wires_.reserve(conns.size());
  for (std::size_t i = 0; i < conns.size();) {
    std::size_t j = i;
    TmpWire w;
    w.src = conns[i].src;
    while (j < conns.size() && conns[j].src == w.src) {
      if (j > i && conns[j].dest.name == conns[j - 1].dest.name)
        throw WiringError("duplicate connection " + q(src_name(w.src)) + " -> " + q(conns[j].dest.name));
      w.broadcast = w.broadcast || conns[j].broadcast;
      w.dests.push_back(conns[j].dest);
      ++j;
    }
    wires_.push_back(std::move(w));
    i = j;
  }
  std::vector<std::uint32_t> reg_driver(n_regs_, kNone);
  for (std::uint32_t wi = 0; wi < wires_.size(); ++wi) {
    const TmpWire& w = wires_[wi];
    for (const TmpDest& t : w.dests) {
      if (t.kind == End::K::behavior) beh_dynamic_[t.idx] = 1;
      if (t.kind != End::K::reg) continue;
      if (reg_driver[t.idx] == kNone) {
        reg_driver[t.idx] = wi;
        continue;
      }
      const PortOptions* po = reg_opts(t.idx);
      const bool multi = po != nullptr ? po->allow_multiple_drivers
                                       : d_.actuators[act_order_[t.idx - act_base_]].opts.allow_multiple_drivers;
      if (!multi)
        throw WiringError("double driver: " + q(t.name) + " is driven by both " +
                          q(src_name(wires_[reg_driver[t.idx]].src)) + " and " + q(src_name(w.src)) +
                          " (allow_multiple_drivers on the input, or put a suppressor on it)");
    }
  }
  dest_flat_base_.resize(wires_.size() + 1);
  std::uint32_t flat = 0;
  for (std::size_t i = 0; i < wires_.size(); ++i) {
    dest_flat_base_[i] = flat;
    flat += u32(wires_[i].dests.size());
  }
  dest_flat_base_[wires_.size()] = flat;
  dest_cut_.assign(flat, 0);
}

void Compiler::assign_hosts() {
  std::set<std::string> hs;
  for (const auto& a : d_.afsms) hs.insert(a.opts.host);
  for (const auto& s : d_.sensors) hs.insert(s.opts.host);
  for (const auto& a : d_.actuators) hs.insert(a.opts.host);
  if (hs.size() > 255) throw WiringError("more than 255 hosts (" + std::to_string(hs.size()) + ")");
  hosts_.assign(hs.begin(), hs.end());
  for (std::size_t i = 0; i < hosts_.size(); ++i) host_id_.emplace(hosts_[i], static_cast<HostId>(i));
  local_.assign(hosts_.size(), o_.hosts.empty() ? 1 : 0);
  for (const auto& h : o_.hosts) {
    auto it = host_id_.find(h);
    if (it == host_id_.end()) {
      std::string list;
      for (const auto& x : hosts_) list += (list.empty() ? "" : ", ") + x;
      throw WiringError("build for unknown host " + q(h) + "; hosts are: " + (list.empty() ? "(none)" : list));
    }
    local_[it->second] = 1;
  }
  auto id_of = [&](const std::string& h) { auto it = host_id_.find(h); return it == host_id_.end() ? kBroadcast : it->second; };
  afsm_hid_.resize(afsm_order_.size());
  for (std::size_t i = 0; i < afsm_order_.size(); ++i) afsm_hid_[i] = id_of(d_.afsms[afsm_order_[i]].opts.host);
  sensor_hid_.resize(sensor_order_.size());
  for (std::size_t i = 0; i < sensor_order_.size(); ++i) sensor_hid_[i] = id_of(d_.sensors[sensor_order_[i]].opts.host);
  act_hid_.resize(act_order_.size());
  for (std::size_t i = 0; i < act_order_.size(); ++i) act_hid_[i] = id_of(d_.actuators[act_order_[i]].opts.host);
  beh_hid_.resize(beh_order_.size());
  for (std::size_t i = 0; i < beh_order_.size(); ++i) beh_hid_[i] = id_of(beh_host_[i]);
  // bus ports: every wire of the description that reaches another host
  wire_port_.assign(wires_.size(), kNone);
  for (std::uint32_t wi = 0; wi < wires_.size(); ++wi) {
    const HostId sh = src_hid(wires_[wi].src);
    const bool crosses = std::any_of(wires_[wi].dests.begin(), wires_[wi].dests.end(),
                                     [&](const TmpDest& t) { return dest_hid(t) != sh; });
    if (!crosses) continue;
    if (port_wire_.size() > 0xFFFF) throw WiringError("more than 65536 wires cross hosts");
    wire_port_[wi] = u32(port_wire_.size());
    port_wire_.push_back(wi);
  }
}

void Compiler::order() {
  // nodes: local AFSMs (by name), then gates of local behaviours with activation wires
  node_of_afsm_.assign(afsm_order_.size(), kNone);
  for (std::uint32_t i = 0; i < afsm_order_.size(); ++i) {
    if (!local_id(afsm_hid_[i])) continue;
    node_of_afsm_[i] = u32(local_afsms_.size());
    local_afsms_.push_back(i);
  }
  gate_of_beh_.assign(beh_order_.size(), kNone);
  for (std::uint32_t b = 0; b < beh_order_.size(); ++b) {
    if (beh_members_[b].empty() || !local_id(beh_hid_[b])) continue;
    gate_of_beh_[b] = u32(local_behs_.size());
    local_behs_.push_back(b);
  }
  const std::uint32_t na = u32(local_afsms_.size());
  std::vector<std::uint32_t> node_name_key;  // position in the merged name order
  std::vector<std::string_view> node_names;
  node_of_gate_.assign(local_behs_.size(), kNone);
  std::vector<std::uint8_t> node_is_gate;
  for (std::uint32_t i = 0; i < na; ++i) {
    node_names.emplace_back(d_.afsms[afsm_order_[local_afsms_[i]]].name);
    node_is_gate.push_back(0);
  }
  for (std::uint32_t g = 0; g < local_behs_.size(); ++g) {
    if (beh_dynamic_[local_behs_[g]] == 0) continue;
    node_of_gate_[g] = u32(node_names.size());
    node_names.emplace_back(d_.behaviors[beh_order_[local_behs_[g]]].name);
    node_is_gate.push_back(1);
  }
  const std::uint32_t n = u32(node_names.size());
  {
    std::vector<std::uint32_t> by_name(n);
    std::iota(by_name.begin(), by_name.end(), 0U);
    std::sort(by_name.begin(), by_name.end(), [&](std::uint32_t a, std::uint32_t b) { return node_names[a] < node_names[b]; });
    node_name_key.resize(n);
    for (std::uint32_t r = 0; r < n; ++r) node_name_key[by_name[r]] = r;
  }

  // edges
  std::vector<std::uint32_t> e_from, e_to, e_flat;  // e_flat: flat dest index, kNone = gate->member
  auto reg_node = [&](std::uint32_t r) { return r < act_base_ ? node_of_afsm_[reg_owner_[r]] : kNone; };
  for (std::uint32_t wi = 0; wi < wires_.size(); ++wi) {
    const TmpWire& w = wires_[wi];
    if (w.src >= sensor_base_) continue;
    const std::uint32_t from = node_of_afsm_[src_owner_[w.src]];
    if (from == kNone) continue;
    const HostId sh = src_hid(w.src);
    for (std::uint32_t j = 0; j < w.dests.size(); ++j) {
      const TmpDest& t = w.dests[j];
      if (t.user_delayed) continue;
      const HostId dh = dest_hid(t);
      if (!local_id(dh)) continue;
      if (o_.cross_host == CrossHostWires::next_tick && dh != sh) continue;
      std::uint32_t to = kNone;
      switch (t.kind) {
        case End::K::reg: to = reg_node(t.idx); break;
        case End::K::sup: to = reg_node(sup_reg_[t.idx]); break;
        case End::K::inh: to = inh_src_[t.idx] < sensor_base_ ? node_of_afsm_[src_owner_[inh_src_[t.idx]]] : kNone; break;
        case End::K::behavior: to = node_of_gate_[gate_of_beh_[t.idx]]; break;
        default: break;
      }
      if (to == kNone) continue;
      e_from.push_back(from);
      e_to.push_back(to);
      e_flat.push_back(dest_flat_base_[wi] + j);
    }
  }
  for (std::uint32_t g = 0; g < local_behs_.size(); ++g) {
    if (node_of_gate_[g] == kNone) continue;
    for (std::uint32_t m : beh_members_[local_behs_[g]]) {
      e_from.push_back(node_of_gate_[g]);
      e_to.push_back(node_of_afsm_[m]);
      e_flat.push_back(kNone);
    }
  }
  const std::size_t ne = e_from.size();
  std::vector<std::uint8_t> alive(ne, 1);
  std::vector<std::uint32_t> adj_begin(n + 1, 0), adj(ne);
  for (std::size_t e = 0; e < ne; ++e) ++adj_begin[e_from[e] + 1];
  for (std::uint32_t v = 0; v < n; ++v) adj_begin[v + 1] += adj_begin[v];
  {
    std::vector<std::uint32_t> fill(adj_begin.begin(), adj_begin.end() - 1);
    for (std::size_t e = 0; e < ne; ++e) adj[fill[e_from[e]]++] = u32(e);
  }

  // break loops: repeat Tarjan; in each cyclic SCC cut the edges into its entry node
  // (its gate if it has one, else its AFSM first by name) coming from inside the SCC
  std::vector<std::uint32_t> idx(n), low(n), comp(n), stack, comp_size;
  std::vector<std::uint8_t> on(n);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> cs;
  for (int round = 0;; ++round) {
    std::fill(idx.begin(), idx.end(), kNone);
    std::fill(on.begin(), on.end(), 0);
    stack.clear();
    comp_size.clear();
    std::uint32_t counter = 0;
    for (std::uint32_t s = 0; s < n; ++s) {
      if (idx[s] != kNone) continue;
      idx[s] = low[s] = counter++;
      stack.push_back(s);
      on[s] = 1;
      cs.emplace_back(s, adj_begin[s]);
      while (!cs.empty()) {
        const std::uint32_t v = cs.back().first;
        std::uint32_t& it = cs.back().second;
        if (it < adj_begin[v + 1]) {
          const std::uint32_t e = adj[it++];
          if (alive[e] == 0) continue;
          const std::uint32_t w = e_to[e];
          if (idx[w] == kNone) {
            idx[w] = low[w] = counter++;
            stack.push_back(w);
            on[w] = 1;
            cs.emplace_back(w, adj_begin[w]);
          } else if (on[w] != 0) {
            low[v] = std::min(low[v], idx[w]);
          }
        } else {
          if (low[v] == idx[v]) {
            const std::uint32_t id = u32(comp_size.size());
            comp_size.push_back(0);
            std::uint32_t x = 0;
            do {
              x = stack.back();
              stack.pop_back();
              on[x] = 0;
              comp[x] = id;
              ++comp_size[id];
            } while (x != v);
          }
          cs.pop_back();
          if (!cs.empty()) {
            const std::uint32_t u = cs.back().first;
            low[u] = std::min(low[u], low[v]);
          }
        }
      }
    }
    // entry node per cyclic component
    std::vector<std::uint32_t> entry(comp_size.size(), kNone);
    std::vector<std::uint8_t> cyclic(comp_size.size(), 0);
    for (std::uint32_t c = 0; c < comp_size.size(); ++c) cyclic[c] = comp_size[c] > 1 ? 1 : 0;
    for (std::size_t e = 0; e < ne; ++e)
      if (alive[e] != 0 && e_from[e] == e_to[e]) cyclic[comp[e_from[e]]] = 1;
    bool any = false;
    for (std::uint32_t v = 0; v < n; ++v) {
      const std::uint32_t c = comp[v];
      if (cyclic[c] == 0) continue;
      any = true;
      const std::uint32_t cur = entry[c];
      if (cur == kNone || std::pair{node_is_gate[v] == 0, node_name_key[v]} < std::pair{node_is_gate[cur] == 0, node_name_key[cur]})
        entry[c] = v;
    }
    if (!any) break;
    bool cut = false;
    for (std::size_t e = 0; e < ne; ++e) {
      if (alive[e] == 0 || e_flat[e] == kNone) continue;
      const std::uint32_t to = e_to[e];
      const std::uint32_t c = comp[to];
      if (cyclic[c] != 0 && entry[c] == to && comp[e_from[e]] == c) {
        alive[e] = 0;
        dest_cut_[e_flat[e]] = 1;
        cut = true;
      }
    }
    if (!cut || round > 1000) throw WiringError("internal error: could not break a loop of wires");
  }

  // Kahn, smallest name first
  std::vector<std::uint32_t> indeg(n, 0);
  for (std::size_t e = 0; e < ne; ++e)
    if (alive[e] != 0) ++indeg[e_to[e]];
  std::priority_queue<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::pair<std::uint32_t, std::uint32_t>>,
                      std::greater<>>
      ready;
  for (std::uint32_t v = 0; v < n; ++v)
    if (indeg[v] == 0) ready.emplace(node_name_key[v], v);
  schedule_.reserve(n);
  rank_of_node_.assign(n, kNone);
  while (!ready.empty()) {
    const std::uint32_t v = ready.top().second;
    ready.pop();
    rank_of_node_[v] = u32(schedule_.size());
    schedule_.push_back(v);
    for (std::uint32_t k = adj_begin[v]; k < adj_begin[v + 1]; ++k) {
      const std::uint32_t e = adj[k];
      if (alive[e] != 0 && --indeg[e_to[e]] == 0) ready.emplace(node_name_key[e_to[e]], e_to[e]);
    }
  }
  if (schedule_.size() != n) throw WiringError("internal error: schedule is not complete");
}

void Compiler::emit() {
  c_ = std::make_shared<detail::Compiled>();
  detail::Compiled& c = *c_;
  c.serial = g_serial.fetch_add(1);
  const std::uint32_t na = u32(local_afsms_.size());

  // types
  for (const AfsmType* t : types_) {
    detail::TypeRt tr;
    tr.def = nullptr;
    tr.n_in = u32(t->inputs().size());
    tr.n_out = u32(t->outputs().size());
    tr.n_states = u32(std::max<std::size_t>(1, t->states().size()));
    tr.n_timers = u32(t->timers().size());
    tr.n_vars = u32(t->variables().size());
    tr.n_params = u32(t->params().size());
    tr.every_tick = t->is_every_tick();
    for (const auto& tm : t->timers()) tr.timer_period.push_back(tm.period);
    for (const auto& r : t->rules())
      tr.rules.push_back(detail::RuleRt{r.when.kind(), r.when.arg(), r.when.state_filter(), &r.action});
    tr.state_names = t->states();
    if (tr.state_names.empty()) tr.state_names.emplace_back("idle");
    c.types.push_back(std::move(tr));
  }
  // keep the type definitions (and so the actions) alive
  for (const auto& a : d_.afsms) {
    auto& tr = c.types[type_index_.at(a.type.get())];
    if (!tr.def) tr.def = a.type;
  }

  // AFSM internal order = schedule order
  std::vector<std::uint32_t> afsm_internal(afsm_order_.size(), kNone);  // sorted afsm -> internal
  std::vector<std::uint32_t> internal_sorted;                            // internal -> sorted afsm
  internal_sorted.reserve(na);
  for (std::uint32_t v : schedule_)
    if (v < na) {
      afsm_internal[local_afsms_[v]] = u32(internal_sorted.size());
      internal_sorted.push_back(local_afsms_[v]);
    }

  // gates
  c.gates.resize(local_behs_.size());
  c.gate_names.resize(local_behs_.size());
  c.gate_layer.resize(local_behs_.size());
  c.gate_kind.resize(local_behs_.size());
  for (std::uint32_t g = 0; g < local_behs_.size(); ++g) {
    const std::uint32_t b = local_behs_[g];
    const auto& bd = d_.behaviors[beh_order_[b]];
    detail::GateRt& gr = c.gates[g];
    gr.constant = bd.opts.activation.constant;
    gr.lo = bd.opts.activation.received_min;
    gr.hi = bd.opts.activation.received_max;
    gr.threshold = bd.opts.activation.threshold;
    gr.continuance = bd.opts.activation.continuance.count();
    gr.dynamic = beh_dynamic_[b] != 0;
    gr.static_active = std::int64_t{std::clamp(0, gr.lo, gr.hi)} + gr.constant >= gr.threshold;
    gr.rank = node_of_gate_[g] == kNone ? kNone : rank_of_node_[node_of_gate_[g]];
    gr.members_begin = u32(c.gate_members.size());
    std::vector<std::uint32_t> mem;
    for (std::uint32_t m : beh_members_[b]) mem.push_back(afsm_internal[m]);
    std::sort(mem.begin(), mem.end());
    c.gate_members.insert(c.gate_members.end(), mem.begin(), mem.end());
    gr.members_end = u32(c.gate_members.size());
    c.gate_names[g] = bd.name;
    c.gate_layer[g] = bd.opts.layer;
    c.gate_kind[g] = bd.opts.kind;
  }

  // nodes
  c.nodes.resize(schedule_.size());
  for (std::uint32_t r = 0; r < schedule_.size(); ++r) {
    const std::uint32_t v = schedule_[r];
    if (v < na) {
      c.nodes[r] = detail::NodeRt{0, afsm_internal[local_afsms_[v]]};
    } else {
      std::uint32_t g = 0;
      while (node_of_gate_[g] != v) ++g;
      c.nodes[r] = detail::NodeRt{1, g};
    }
  }
  c.n_words = u32((schedule_.size() + 63) / 64);
  c.continuous.assign(c.n_words, 0);
  c.all_afsms.assign(c.n_words, 0);

  // AFSMs, registers, sources
  std::vector<std::uint32_t> reg_local(n_regs_, kNone), src_local(n_srcs_, kNone);
  c.afsms.resize(na);
  c.sensor_index.reserve(sensor_order_.size());
  c.afsm_names.resize(na);
  c.afsm_host_id.resize(na);
  c.afsm_layer_id.resize(na);
  std::unordered_map<std::string, std::uint32_t> layer_ids;
  std::uint32_t regs = 0, outs = 0, vars = 0, timers = 0;
  c.reg_owner.reserve(n_regs_);
  c.params.reserve(afsm_params_.size());
  for (std::uint32_t i = 0; i < na; ++i) {
    const std::uint32_t s = internal_sorted[i];
    const auto& ad = d_.afsms[afsm_order_[s]];
    const detail::TypeRt& tr = c.types[afsm_type_[s]];
    detail::AfsmRt& ar = c.afsms[i];
    ar.type = afsm_type_[s];
    ar.reg_base = regs;
    ar.out_base = outs;
    ar.var_base = vars;
    ar.timer_base = timers;
    ar.rank = rank_of_node_[node_of_afsm_[s]];
    ar.param_base = u32(c.params.size());
    for (std::uint32_t p = 0; p < tr.n_params; ++p) c.params.push_back(afsm_params_[afsm_param_base_[s] + p]);
    ar.gate = afsm_beh_[s] == kNone ? kNone : gate_of_beh_[afsm_beh_[s]];
    if (ar.gate != kNone) {
      const detail::GateRt& gr = c.gates[ar.gate];
      ar.gate_mode = gr.dynamic ? 1 : gr.static_active ? 0 : 2;
    }
    for (std::uint32_t p = 0; p < tr.n_in; ++p) {
      reg_local[reg_base_[s] + p] = regs + p;
      c.reg_owner.push_back(i);
    }
    for (std::uint32_t p = 0; p < tr.n_out; ++p) {
      src_local[src_base_[s] + p] = outs + p;
    }
    for (const auto& v : ad.type->variables()) c.var_init.push_back(v.value);
    for (std::uint32_t t = 0; t < tr.n_timers; ++t) c.timer_owner.push_back(i);
    regs += tr.n_in;
    outs += tr.n_out;
    vars += tr.n_vars;
    timers += tr.n_timers;
    c.afsm_names[i] = ad.name;
    c.afsm_host_id[i] = afsm_hid_[s];
    const std::string& layer = ar.gate != kNone ? c.gate_layer[ar.gate] : ad.opts.layer;
    auto [lit, lnew] = layer_ids.emplace(layer, u32(c.layer_names.size()));
    if (lnew) c.layer_names.push_back(layer);
    c.afsm_layer_id[i] = lit->second;
    c.all_afsms[ar.rank >> 6] |= std::uint64_t{1} << (ar.rank & 63U);
    if (tr.every_tick) c.continuous[ar.rank >> 6] |= std::uint64_t{1} << (ar.rank & 63U);
  }
  for (auto& n : c.nodes)
    if (n.kind == 0) {
      n.reg_base = c.afsms[n.index].reg_base;
      n.out_base = c.afsms[n.index].out_base;
      n.var_base = c.afsms[n.index].var_base;
      n.timer_base = c.afsms[n.index].timer_base;
    }
  for (const auto& g : c.gates)
    if (g.dynamic) {
      c.continuous[g.rank >> 6] |= std::uint64_t{1} << (g.rank & 63U);
      c.all_afsms[g.rank >> 6] |= std::uint64_t{1} << (g.rank & 63U);
    }
  c.n_afsm_regs = regs;
  c.n_afsm_outs = outs;
  for (std::uint32_t k = 0; k < act_order_.size(); ++k) {
    const auto& ad = d_.actuators[act_order_[k]];
    if (!local_id(act_hid_[k])) continue;
    reg_local[act_base_ + k] = regs++;
    c.reg_owner.push_back(kNone);
    c.actuator_names.push_back(ad.name);
    c.actuator_host.push_back(ad.opts.host);
  }
  c.n_regs = regs;
  c.n_vars = vars;
  c.n_timers = timers;
  c.sensor_out.assign(sensor_order_.size(), kNone);
  for (std::uint32_t k = 0; k < sensor_order_.size(); ++k) {
    const auto& sd = d_.sensors[sensor_order_[k]];
    c.sensor_names.push_back(sd.name);
    c.sensor_host.push_back(sd.opts.host);
    c.sensor_index.emplace(sd.name, k);
    if (!local_id(sensor_hid_[k])) continue;
    src_local[sensor_base_ + k] = outs;
    c.sensor_out[k] = outs++;
    c.local_sensor_names.push_back(k);
  }

  // suppressors and inhibitors (local ones, by name)
  std::vector<std::uint32_t> sup_local(sup_order_.size(), kNone), inh_local(inh_order_.size(), kNone);
  for (std::uint32_t s = 0; s < sup_order_.size(); ++s) {
    if (reg_local[sup_reg_[s]] == kNone) continue;
    sup_local[s] = c.n_sups++;
    c.sup_period.push_back(d_.sups[sup_order_[s]].period.count());
    c.sups.push_back(detail::SupMeta{d_.sups[sup_order_[s]].name, d_.sups[sup_order_[s]].period.count(),
                                     reg_local[sup_reg_[s]], sup_on_[s]});
  }
  c.reg_chain_begin.assign(c.n_regs, 0);
  c.reg_chain_count.assign(c.n_regs, 0);
  {
    std::vector<std::uint32_t> regs_with_chain;
    for (const auto& [r, ch] : chains_)
      if (reg_local[r] != kNone) regs_with_chain.push_back(r);
    std::sort(regs_with_chain.begin(), regs_with_chain.end(),
              [&](std::uint32_t a, std::uint32_t b) { return reg_local[a] < reg_local[b]; });
    for (std::uint32_t r : regs_with_chain) {
      const auto& ch = chains_.at(r);
      c.reg_chain_begin[reg_local[r]] = u32(c.chain.size());
      c.reg_chain_count[reg_local[r]] = u32(ch.size());
      for (std::uint32_t s : ch) c.chain.push_back(sup_local[s]);
    }
  }
  std::vector<std::vector<std::uint32_t>> inh_of_src(outs);
  for (std::uint32_t k = 0; k < inh_order_.size(); ++k) {
    const std::uint32_t ls = src_local[inh_src_[k]];
    if (ls == kNone) continue;
    inh_local[k] = c.n_inhs++;
    c.inh_period.push_back(d_.inhs[inh_order_[k]].period.count());
    c.inhs.push_back(detail::InhMeta{d_.inhs[inh_order_[k]].name, d_.inhs[inh_order_[k]].period.count(), ls});
    inh_of_src[ls].push_back(inh_local[k]);
  }

  // wires
  c.outs.assign(outs, detail::OutInfo{});
  for (std::uint32_t s = 0; s < outs; ++s) {
    c.outs[s].inh_begin = u32(c.inh_list.size());
    c.inh_list.insert(c.inh_list.end(), inh_of_src[s].begin(), inh_of_src[s].end());
    c.outs[s].inh_end = u32(c.inh_list.size());
  }
  c.local_host.assign(local_.begin(), local_.end());
  c.host_names = hosts_;
  for (std::size_t h = 0; h < hosts_.size(); ++h) c.host_index.emplace(hosts_[h], static_cast<std::uint32_t>(h));
  c.wire_port = wire_port_;
  c.port_wire = port_wire_;
  c.port_dest_begin.assign(port_wire_.size(), 0);
  c.port_dest_end.assign(port_wire_.size(), 0);
  c.out_of_wire.assign(wires_.size(), kNone);
  c.wire_edge_begin.assign(wires_.size(), 0);
  c.wire_edge_end.assign(wires_.size(), 0);

  auto make_dest = [&](const TmpDest& t, std::uint32_t wi) {
    detail::Dest d;
    d.wire = wi;
    switch (t.kind) {
      case End::K::reg: {
        d.kind = detail::DestKind::reg;
        d.reg = d.target = reg_local[t.idx];
        d.chain_begin = c.reg_chain_begin[d.reg];
        d.chain_count = c.reg_chain_count[d.reg];
        break;
      }
      case End::K::sup: {
        d.kind = detail::DestKind::sup;
        d.target = sup_local[t.idx];
        d.reg = reg_local[sup_reg_[t.idx]];
        d.chain_begin = c.reg_chain_begin[d.reg];
        d.chain_count = sup_level_[t.idx];
        break;
      }
      case End::K::inh:
        d.kind = detail::DestKind::inh;
        d.target = inh_local[t.idx];
        break;
      default:
        d.kind = detail::DestKind::gate;
        d.target = gate_of_beh_[t.idx];
        break;
    }
    if (d.kind == detail::DestKind::reg || d.kind == detail::DestKind::sup) {
      const std::uint32_t owner = c.reg_owner[d.reg];
      if (owner != kNone) d.wake = c.afsms[owner].rank;
    }
    return d;
  };

  std::uint32_t tx_cap = 0;
  c.wire_names.reserve(wires_.size());
  c.wire_src_host.reserve(wires_.size());
  c.edges.reserve(dest_cut_.size());
  c.dests.reserve(dest_cut_.size());
  for (std::uint32_t wi = 0; wi < wires_.size(); ++wi) {
    const TmpWire& w = wires_[wi];
    const HostId sh = src_hid(w.src);
    c.wire_names.push_back(src_name(w.src));
    c.wire_src_host.push_back(hosts_[sh]);
    const std::uint32_t ls = src_local[w.src];
    c.wire_edge_begin[wi] = u32(c.edges.size());
    bool any_local_dest = false;
    for (const TmpDest& t : w.dests) any_local_dest = any_local_dest || local_id(dest_hid(t));
    if (ls != kNone || any_local_dest) {
      for (std::uint32_t j = 0; j < w.dests.size(); ++j) {
        const TmpDest& t = w.dests[j];
        const HostId dh = dest_hid(t);
        detail::EdgeMeta em;
        em.wire = wi;
        em.kind = dest_kind_of(t.kind);
        em.local = local_id(dh);
        if (!em.local) {
          em.remote = std::string(t.name);
        } else {
          switch (t.kind) {
            case End::K::reg: em.index = reg_local[t.idx]; break;
            case End::K::sup: em.index = sup_local[t.idx]; break;
            case End::K::inh: em.index = inh_local[t.idx]; break;
            default: em.index = gate_of_beh_[t.idx]; break;
          }
        }
        em.bus = dh != sh;
        em.delayed = ls != kNone && em.local &&
                     (t.user_delayed || dest_cut_[dest_flat_base_[wi] + j] != 0 ||
                      (o_.cross_host == CrossHostWires::next_tick && em.bus));
        c.edges.push_back(std::move(em));
      }
    }
    c.wire_edge_end[wi] = u32(c.edges.size());
    if (ls != kNone) {
      c.out_of_wire[wi] = ls;
      detail::OutInfo& o = c.outs[ls];
      o.wire = wi;
      o.dest_begin = u32(c.dests.size());
      std::set<HostId> remote;
      for (std::uint32_t j = 0; j < w.dests.size(); ++j) {
        const TmpDest& t = w.dests[j];
        const HostId dh = dest_hid(t);
        if (!local_id(dh)) {
          remote.insert(dh);
          continue;
        }
        detail::Dest d = make_dest(t, wi);
        const bool delayed = t.user_delayed || dest_cut_[dest_flat_base_[wi] + j] != 0 ||
                             (o_.cross_host == CrossHostWires::next_tick && dh != sh);
        if (delayed) {
          d.delay_slot = u32(c.delay_dests.size());
          detail::Dest copy = d;
          copy.delay_slot = kNone;
          c.delay_dests.push_back(copy);
        }
        c.dests.push_back(d);
      }
      o.dest_end = u32(c.dests.size());
      o.tx_begin = u32(c.txs.size());
      const HostId src_h = sh;
      if (!remote.empty()) {
        const auto port = static_cast<BusPortId>(wire_port_[wi]);
        if (w.broadcast) {
          c.txs.push_back(detail::TxInfo{port, src_h, kBroadcast});
        } else {
          for (HostId h : remote) c.txs.push_back(detail::TxInfo{port, src_h, h});
        }
      }
      o.tx_end = u32(c.txs.size());
      // a sensor may be injected more than once a tick: leave room for a few
      tx_cap += (o.tx_end - o.tx_begin) * (w.src >= sensor_base_ ? 4U : 1U);
    } else if (wire_port_[wi] != kNone && any_local_dest) {
      const std::uint32_t p = wire_port_[wi];
      c.port_dest_begin[p] = u32(c.port_dests.size());
      for (const TmpDest& t : w.dests)
        if (local_id(dest_hid(t))) c.port_dests.push_back(make_dest(t, wi));
      c.port_dest_end[p] = u32(c.port_dests.size());
    }
  }
  c.tx_capacity = tx_cap;
  // below this the state fits in the caches and prefetching only costs instructions
  c.prefetch = o_.prefetch == Prefetch::always || (o_.prefetch == Prefetch::automatic && c.nodes.size() >= 20000);
  c.timer_rank.resize(c.timer_owner.size());
  for (std::size_t t = 0; t < c.timer_owner.size(); ++t) c.timer_rank[t] = c.afsms[c.timer_owner[t]].rank;
  for (auto& n : c.nodes) {
    if (n.kind != 0 || n.out_base >= c.outs.size()) continue;
    n.dest_begin = c.outs[n.out_base].dest_begin;
    const std::uint32_t n_out = c.types[c.afsms[n.index].type].n_out;
    for (std::uint32_t o = n.out_base; o < n.out_base + n_out; ++o) {
      const detail::OutInfo& oi = c.outs[o];
      if (n.inh == kNone && oi.inh_begin < oi.inh_end) n.inh = c.inh_list[oi.inh_begin];
      for (std::uint32_t k = oi.dest_begin; k < oi.dest_end; ++k) {
        const detail::Dest& d = c.dests[k];
        if (n.slot == kNone && d.delay_slot != kNone) n.slot = d.delay_slot;
        if (n.sup == kNone && d.kind == detail::DestKind::sup) n.sup = d.target;
        if (n.sup == kNone && d.chain_count > 0) n.sup = c.chain[d.chain_begin];
      }
    }
  }
}

std::shared_ptr<detail::Compiled> Compiler::run() {
  collect_names();
  resolve_afsms();
  resolve_sups_inhs();
  resolve_behaviors();
  resolve_wires();
  assign_hosts();
  order();
  emit();
  return c_;
}

}  // namespace

Network NetworkBuilder::build(const BuildOptions& opts) const {
  Compiler comp(*impl_, opts);
  return Network(comp.run());
}

}  // namespace hannibal::behavior
