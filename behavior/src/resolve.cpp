// The compiler's first phase: resolves every declared name, checks the wiring (throwing
// WiringError naming what is wrong) and numbers registers, sources, wires and hosts.
#include <algorithm>
#include <numeric>
#include <set>
#include <string_view>
#include <unordered_map>

#include "compiler.hpp"

namespace hannibal::behavior::compile {

namespace {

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

std::string q(std::string_view s) {
  return "'" + std::string(s) + "'";
}

template <class T>
std::vector<std::uint32_t> sorted_by_name(const std::vector<T>& v) {
  std::vector<std::uint32_t> order(v.size());
  std::iota(order.begin(), order.end(), 0U);
  std::sort(order.begin(), order.end(),
            [&](std::uint32_t a, std::uint32_t b) { return v[a].name < v[b].name; });
  return order;
}

}  // namespace

void Compiler::collect_names() {
  afsm_order_ = sorted_by_name(d_.afsms);
  beh_order_ = sorted_by_name(d_.behaviors);
  sensor_order_ = sorted_by_name(d_.sensors);
  act_order_ = sorted_by_name(d_.actuators);
  sup_order_ = sorted_by_name(d_.sups);
  inh_order_ = sorted_by_name(d_.inhs);
  names_.reserve(d_.afsms.size() + d_.behaviors.size() + d_.sensors.size() + d_.actuators.size() +
                 d_.sups.size() + d_.inhs.size());
  auto add = [&](const std::string& n, EK k, std::uint32_t i) {
    if (n.empty()) throw WiringError(std::string("a ") + ek_name(k) + " needs a name");
    if (n.find_first_of(" \t\r\n") != std::string::npos)
      throw WiringError(std::string("the ") + ek_name(k) + " name " + q(n) +
                        " contains whitespace");
    auto [it, ok] = names_.emplace(std::string_view(n), Ent{k, i});
    if (!ok)
      throw WiringError("duplicate name " + q(n) + ": declared as a " + ek_name(it->second.kind) +
                        " and as a " + ek_name(k));
  };
  for (std::uint32_t i = 0; i < afsm_order_.size(); ++i)
    add(d_.afsms[afsm_order_[i]].name, EK::afsm, i);
  for (std::uint32_t i = 0; i < beh_order_.size(); ++i)
    add(d_.behaviors[beh_order_[i]].name, EK::behavior, i);
  for (std::uint32_t i = 0; i < sensor_order_.size(); ++i)
    add(d_.sensors[sensor_order_[i]].name, EK::sensor, i);
  for (std::uint32_t i = 0; i < act_order_.size(); ++i)
    add(d_.actuators[act_order_[i]].name, EK::actuator, i);
  for (std::uint32_t i = 0; i < sup_order_.size(); ++i)
    add(d_.sups[sup_order_[i]].name, EK::sup, i);
  for (std::uint32_t i = 0; i < inh_order_.size(); ++i)
    add(d_.inhs[inh_order_[i]].name, EK::inh, i);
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
        throw WiringError("two different AFSM types are named " + q(t->name()) + " (AFSM " +
                          q(a.name) + ")");
      it = type_index_.emplace(t, u32(types_.size())).first;
      types_.push_back(t);
      auto& ports = type_ports_.emplace_back();
      for (std::size_t p = 0; p < t->inputs().size(); ++p)
        ports.emplace(std::string_view(t->inputs()[p].name),
                      std::pair{false, static_cast<std::uint16_t>(p)});
      for (std::size_t p = 0; p < t->outputs().size(); ++p)
        ports.emplace(std::string_view(t->outputs()[p].name),
                      std::pair{true, static_cast<std::uint16_t>(p)});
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
    for (const auto& [param_name, pv] : a.opts.params) {
      const std::string& pn =
          param_name;  // a lambda cannot capture a structured binding (C++20, clang 14)
      const auto& ps = t->params();
      auto f = std::find_if(ps.begin(), ps.end(),
                            [&](const AfsmType::Named& x) { return x.name == pn; });
      if (f == ps.end())
        throw WiringError("AFSM " + q(a.name) + " sets unknown param " + q(pn) + " of type " +
                          q(t->name()));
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
      throw WiringError("ambiguous name " + q(full) + ": a " + ek_name(kind) +
                        " and a port of AFSM " + q(fv.substr(0, dot)));
  };
  for (const auto& x : d_.behaviors) check_ambiguous(x.name, EK::behavior);
  for (const auto& x : d_.sensors) check_ambiguous(x.name, EK::sensor);
  for (const auto& x : d_.actuators) check_ambiguous(x.name, EK::actuator);
  for (const auto& x : d_.sups) check_ambiguous(x.name, EK::sup);
  for (const auto& x : d_.inhs) check_ambiguous(x.name, EK::inh);
  for (auto idx : sensor_order_)
    if (d_.sensors[idx].opts.host.empty())
      throw WiringError("sensor " + q(d_.sensors[idx].name) + " has an empty host name");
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
        e.idx =
            (p->second.first ? src_base_[prefix_afsm] : reg_base_[prefix_afsm]) + p->second.second;
        return e;
      }
    }
  }
  if (auto it = names_.find(name); it != names_.end()) {
    e.idx = it->second.idx;
    switch (it->second.kind) {
      case EK::afsm: e.k = End::K::afsm_only; break;
      case EK::behavior: e.k = End::K::behavior; break;
      case EK::sensor:
        e.k = End::K::src;
        e.idx += sensor_base_;
        e.is_actuator_or_sensor = true;
        break;
      case EK::actuator:
        e.k = End::K::reg;
        e.idx += act_base_;
        e.is_actuator_or_sensor = true;
        break;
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
    throw WiringError("AFSM " + q(name.substr(0, dot)) + " (type " + q(t->name()) +
                      ") has no port " + q(name.substr(dot + 1)) +
                      "; its ports are: " + (list.empty() ? "(none)" : list));
  }
}

std::string Compiler::describe(const End& e, std::string_view name) const {
  switch (e.k) {
    case End::K::reg:
      return q(name) + (e.is_actuator_or_sensor ? " is an actuator" : " is an input port");
    case End::K::src:
      return q(name) + (e.is_actuator_or_sensor ? " is a sensor" : " is an output port");
    case End::K::sup: return q(name) + " is a suppressor";
    case End::K::inh: return q(name) + " is an inhibitor";
    case End::K::behavior: return q(name) + " is a behaviour";
    case End::K::afsm_only: {
      std::string list;
      for (const auto& x : types_[afsm_type_[e.idx]]->inputs())
        list += (list.empty() ? "" : ", ") + x.name;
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
    if (e.k == End::K::unknown)
      throw WiringError("suppressor " + q(decl.name) + " is placed on unknown " + q(decl.on));
    if (e.k == End::K::reg) {
      auto [it, ok] = on_reg.emplace(e.idx, s);
      if (!ok)
        throw WiringError("two suppressors on " + q(decl.on) + ": " +
                          q(d_.sups[sup_order_[it->second]].name) + " and " + q(decl.name) +
                          " (place one on the other to choose which dominates)");
    } else if (e.k == End::K::sup) {
      if (e.idx == s) throw WiringError("suppressor " + q(decl.name) + " is placed on itself");
      if (on_sup[e.idx] != kNone)
        throw WiringError("two suppressors on " + q(decl.on) + ": " +
                          q(d_.sups[sup_order_[on_sup[e.idx]]].name) + " and " + q(decl.name));
      on_sup[e.idx] = s;
    } else {
      throw WiringError("type mismatch: suppressor " + q(decl.name) +
                        " must sit on an input port, an actuator or a suppressor, but " +
                        describe(e, decl.on));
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
      throw WiringError(
          "suppressor " + q(d_.sups[sup_order_[s]].name) +
          " does not reach any register (suppressors placed on each other in a loop)");

  inh_src_.assign(inh_order_.size(), kNone);
  for (std::uint32_t i = 0; i < inh_order_.size(); ++i) {
    const auto& decl = d_.inhs[inh_order_[i]];
    const End e = resolve(decl.on);
    if (e.k == End::K::unknown)
      throw WiringError("inhibitor " + q(decl.name) + " is placed on unknown " + q(decl.on));
    if (e.k != End::K::src)
      throw WiringError("type mismatch: inhibitor " + q(decl.name) +
                        " must sit on an output port or a sensor, but " + describe(e, decl.on));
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
                        q(d_.afsms[afsm_order_[beh_members_[b].front()]].name) + " is on " +
                        q(beh_host_[b]) + " but AFSM " + q(a.name) + " is on " + q(a.opts.host));
    }
    beh_members_[b].push_back(i);
  }
  for (std::uint32_t b = 0; b < nb; ++b) {
    const auto& act = d_.behaviors[beh_order_[b]].opts.activation;
    if (act.received_min > act.received_max)
      throw WiringError("behaviour " + q(d_.behaviors[beh_order_[b]].name) +
                        ": received-activation range (" + std::to_string(act.received_min) + " " +
                        std::to_string(act.received_max) + ") is empty");
    if (act.continuance < Duration::zero())
      throw WiringError("behaviour " + q(d_.behaviors[beh_order_[b]].name) +
                        " has a negative continuance");
  }
}

void Compiler::resolve_wires() {
  struct Flat {
    std::uint32_t src;
    TmpDest dest;
    bool broadcast;
    bool resend_unacknowledged;
  };
  std::vector<Flat> conns;
  conns.reserve(d_.conns.size());
  for (const auto& cd : d_.conns) {
    const End from = resolve(cd.from);
    if (from.k == End::K::unknown)
      throw WiringError("wire from unknown " + q(cd.from) + " (to " + q(cd.to) + ")");
    if (from.k != End::K::src)
      throw WiringError("type mismatch: wire " + q(cd.from) + " -> " + q(cd.to) +
                        ": a wire starts at an output port or a sensor, but " +
                        describe(from, cd.from));
    const End to = resolve(cd.to);
    if (to.k == End::K::unknown)
      throw WiringError("wire from " + q(cd.from) + " to unknown " + q(cd.to));
    if (to.k == End::K::src || to.k == End::K::afsm_only)
      throw WiringError(
          "type mismatch: wire " + q(cd.from) + " -> " + q(cd.to) +
          ": a wire ends at an input port, actuator, suppressor, inhibitor or behaviour, but " +
          describe(to, cd.to));
    const std::string& st = src_type(from.idx);
    const std::string* tt = nullptr;
    if (to.k == End::K::reg) tt = &reg_type(to.idx);
    if (to.k == End::K::sup) tt = &reg_type(sup_reg_[to.idx]);
    if (tt != nullptr && !st.empty() && !tt->empty() && st != *tt)
      throw WiringError("type mismatch: wire " + q(cd.from) + " carries " + q(st) + " but " +
                        q(cd.to) + " expects " + q(*tt));
    if (to.k == End::K::behavior && beh_members_[to.idx].empty())
      throw WiringError("wire " + q(cd.from) + " activates behaviour " + q(cd.to) +
                        ", which has no AFSMs");
    conns.push_back(Flat{from.idx, TmpDest{to.k, to.idx, cd.opts.delayed, std::string_view(cd.to)},
                         cd.opts.broadcast, cd.opts.resend_unacknowledged});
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
        throw WiringError("duplicate connection " + q(src_name(w.src)) + " -> " +
                          q(conns[j].dest.name));
      w.broadcast = w.broadcast || conns[j].broadcast;
      w.resend_unacknowledged = w.resend_unacknowledged || conns[j].resend_unacknowledged;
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
      const bool multi =
          po != nullptr ? po->allow_multiple_drivers
                        : d_.actuators[act_order_[t.idx - act_base_]].opts.allow_multiple_drivers;
      if (!multi)
        throw WiringError("double driver: " + q(t.name) + " is driven by both " +
                          q(src_name(wires_[reg_driver[t.idx]].src)) + " and " +
                          q(src_name(w.src)) +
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
  for (std::size_t i = 0; i < hosts_.size(); ++i)
    host_id_.emplace(hosts_[i], static_cast<HostId>(i));
  local_.assign(hosts_.size(), o_.hosts.empty() ? 1 : 0);
  for (const auto& h : o_.hosts) {
    auto it = host_id_.find(h);
    if (it == host_id_.end()) {
      std::string list;
      for (const auto& x : hosts_) list += (list.empty() ? "" : ", ") + x;
      throw WiringError("build for unknown host " + q(h) +
                        "; hosts are: " + (list.empty() ? "(none)" : list));
    }
    local_[it->second] = 1;
  }
  auto id_of = [&](const std::string& h) {
    auto it = host_id_.find(h);
    return it == host_id_.end() ? kBroadcast : it->second;
  };
  afsm_hid_.resize(afsm_order_.size());
  for (std::size_t i = 0; i < afsm_order_.size(); ++i)
    afsm_hid_[i] = id_of(d_.afsms[afsm_order_[i]].opts.host);
  sensor_hid_.resize(sensor_order_.size());
  for (std::size_t i = 0; i < sensor_order_.size(); ++i)
    sensor_hid_[i] = id_of(d_.sensors[sensor_order_[i]].opts.host);
  act_hid_.resize(act_order_.size());
  for (std::size_t i = 0; i < act_order_.size(); ++i)
    act_hid_[i] = id_of(d_.actuators[act_order_[i]].opts.host);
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

}  // namespace hannibal::behavior::compile
