// Network lookup, introspection, DOT export, and the text form of a context.
#include <algorithm>
#include <charconv>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "compiled.hpp"

namespace hannibal::behavior {

using detail::kNone;

namespace {

std::optional<std::uint32_t> lookup(const std::unordered_map<std::string, std::uint32_t>& m,
                                    std::string_view name) {
  auto it = m.find(std::string(name));
  if (it == m.end()) return std::nullopt;
  return it->second;
}
std::optional<std::uint32_t> lookup(const std::unordered_map<std::string_view, std::uint32_t>& m,
                                    std::string_view name) {
  auto it = m.find(name);
  if (it == m.end()) return std::nullopt;
  return it->second;
}

[[noreturn]] void not_found(const char* what, std::string_view name) {
  throw std::out_of_range(std::string("no ") + what + " named '" + std::string(name) +
                          "' in this network");
}

std::string time_str(std::int64_t t) {
  if (t == detail::kNever) return "never";
  if (t <= detail::kLongAgo) return "-";
  return std::to_string(t);
}

std::string dot_id(std::string_view prefix, std::string_view name) {
  std::string s = "\"";
  s += prefix;
  s += ':';
  for (char ch : name) {
    if (ch == '"' || ch == '\\') s += '\\';
    s += ch;
  }
  s += '"';
  return s;
}

std::string dot_label(std::string_view name) {
  std::string s;
  for (char ch : name) {
    if (ch == '"' || ch == '\\') s += '\\';
    s += ch;
  }
  return s;
}

std::string seconds_str(std::int64_t ns) {
  std::ostringstream os;
  os << static_cast<double>(ns) * 1e-9 << " s";
  return os.str();
}

}  // namespace

std::optional<AfsmId> Network::find_afsm(std::string_view name) const {
  if (auto i = lookup(impl_->lookup().afsm, name)) return AfsmId{*i};
  return std::nullopt;
}
std::optional<RegisterId> Network::find_register(std::string_view name) const {
  if (auto i = lookup(impl_->lookup().reg, name)) return RegisterId{*i};
  return std::nullopt;
}
std::optional<SensorId> Network::find_sensor(std::string_view name) const {
  if (auto i = lookup(impl_->sensor_index, name)) return SensorId{*i};
  return std::nullopt;
}
std::optional<BehaviorId> Network::find_behavior(std::string_view name) const {
  if (auto i = lookup(impl_->lookup().gate, name)) return BehaviorId{*i};
  return std::nullopt;
}
std::optional<BusPortId> Network::find_bus_port(std::string_view wire) const {
  auto w = lookup(impl_->lookup().wire, wire);
  if (!w || impl_->wire_port[*w] == kNone) return std::nullopt;
  return static_cast<BusPortId>(impl_->wire_port[*w]);
}
std::optional<WireId> Network::find_wire(std::string_view source) const {
  if (auto w = lookup(impl_->lookup().wire, source)) return WireId{*w};
  return std::nullopt;
}
bool Network::runs_source_of(WireId wire) const {
  return wire.index < impl_->out_of_wire.size() && impl_->out_of_wire[wire.index] != kNone;
}
std::optional<HostId> Network::find_host(std::string_view name) const {
  if (auto i = lookup(impl_->host_index, name)) return static_cast<HostId>(*i);
  return std::nullopt;
}

RegisterId Network::reg(std::string_view name) const {
  if (auto r = find_register(name)) return *r;
  not_found("register", name);
}
SensorId Network::sensor(std::string_view name) const {
  if (auto r = find_sensor(name)) return *r;
  not_found("sensor", name);
}
AfsmId Network::afsm(std::string_view name) const {
  if (auto r = find_afsm(name)) return *r;
  not_found("AFSM", name);
}
BehaviorId Network::behavior(std::string_view name) const {
  if (auto r = find_behavior(name)) return *r;
  not_found("behaviour", name);
}

const std::string& Network::name_of(AfsmId a) const {
  return impl_->afsm_names.at(a.index);
}
const std::string& Network::name_of(RegisterId r) const {
  return impl_->names().reg.at(r.index);
}
const std::string& Network::name_of(BehaviorId b) const {
  return impl_->gate_names.at(b.index);
}
const std::string& Network::wire_name(WireId w) const {
  return impl_->wire_names.at(w.index);
}
const std::string& Network::bus_port_name(BusPortId p) const {
  return impl_->wire_names.at(impl_->port_wire.at(p));
}
const std::string& Network::host_name(HostId h) const {
  return impl_->host_names.at(h);
}
const std::string& Network::state_name(const Context& ctx, AfsmId a) const {
  const auto& ty = impl_->types.at(impl_->afsms.at(a.index).type);
  return ty.state_names.at(ctx.state(a));
}

std::size_t Network::register_count() const {
  return impl_->n_regs;
}
std::vector<std::string> Network::register_names() const {
  return impl_->names().reg;
}
std::vector<std::string> Network::hosts() const {
  return impl_->host_names;
}
std::vector<HostId> Network::local_hosts() const {
  std::vector<HostId> out;
  for (std::size_t h = 0; h < impl_->local_host.size(); ++h)
    if (impl_->local_host[h] != 0) out.push_back(static_cast<HostId>(h));
  return out;
}
std::size_t Network::bus_port_count() const {
  return impl_->port_wire.size();
}
bool Network::resends_unacknowledged(BusPortId p) const noexcept {
  return p < impl_->port_resend.size() && impl_->port_resend[p] != 0;
}
std::size_t Network::afsm_count() const {
  return impl_->afsms.size();
}
std::size_t Network::wire_count() const {
  return impl_->wire_names.size();
}

std::map<std::string, std::size_t> Network::afsm_count_by_behavior() const {
  std::map<std::string, std::size_t> m;
  for (const auto& a : impl_->afsms)
    ++m[a.gate == kNone ? std::string{} : impl_->gate_names[a.gate]];
  return m;
}

std::map<std::string, std::size_t> Network::afsm_count_by_layer() const {
  std::map<std::string, std::size_t> m;
  for (const auto l : impl_->afsm_layer_id) ++m[impl_->layer_names[l]];
  return m;
}

std::vector<std::string> Network::active_behaviors(const Context& ctx) const {
  std::vector<std::string> out;
  for (std::size_t g = 0; g < impl_->gates.size(); ++g)
    if (ctx.gate_active_.at(g) != 0) out.push_back(impl_->gate_names[g]);
  return out;
}

std::vector<std::string> Network::schedule() const {
  std::vector<std::string> out;
  for (const auto& n : impl_->nodes)
    out.push_back(n.kind == 0 ? impl_->afsm_names[n.index]
                              : impl_->gate_names[n.index] + " (activation)");
  return out;
}

std::vector<std::string> Network::delayed_connections() const {
  std::vector<std::string> out;
  for (const auto& e : impl_->edges)
    if (e.delayed) out.push_back(impl_->wire_names[e.wire] + " -> " + impl_->edge_target(e));
  return out;
}

// --- DOT ------------------------------------------------------------------------------

std::string Network::to_dot() const {
  const detail::Compiled& c = *impl_;
  std::ostringstream os;
  os << "digraph hannibal {\n  rankdir=LR;\n  compound=true;\n  node [fontname=\"Helvetica\", "
        "fontsize=10];\n"
        "  edge [fontname=\"Helvetica\", fontsize=8];\n";
  std::unordered_map<std::string, std::uint32_t> sup_by_name, inh_by_name;
  for (std::uint32_t i = 0; i < c.sups.size(); ++i) sup_by_name.emplace(c.sups[i].name, i);
  for (std::uint32_t i = 0; i < c.inhs.size(); ++i) inh_by_name.emplace(c.inhs[i].name, i);
  auto reg_host = [&](std::uint32_t r) {
    const std::uint32_t o = c.reg_owner[r];
    if (o != kNone) return c.afsm_host(o);
    const auto& n = c.names().reg[r];
    for (std::size_t k = 0; k < c.actuator_names.size(); ++k)
      if (c.actuator_names[k] == n) return c.actuator_host[k];
    return std::string{};
  };
  std::vector<std::uint32_t> owner_of_out(c.outs.size(), kNone);
  for (std::uint32_t a = 0; a < c.afsms.size(); ++a)
    for (std::uint32_t k = 0; k < c.types[c.afsms[a].type].n_out; ++k)
      owner_of_out[c.afsms[a].out_base + k] = a;
  auto out_owner = [&](std::uint32_t s) { return owner_of_out[s]; };
  auto out_host = [&](std::uint32_t s) {
    if (owner_of_out[s] != kNone) return c.afsm_host(owner_of_out[s]);
    const auto& n = c.names().out[s];
    for (std::size_t k = 0; k < c.sensor_names.size(); ++k)
      if (c.sensor_names[k] == n) return c.sensor_host[k];
    return std::string{};
  };
  auto port_of = [](const std::string& full) {
    const auto dot = full.rfind('.');
    return dot == std::string::npos ? full : full.substr(dot + 1);
  };
  // node id of a register's owner (the AFSM box or the actuator)
  auto reg_node = [&](std::uint32_t r) {
    const std::uint32_t o = c.reg_owner[r];
    return o != kNone ? dot_id("afsm", c.afsm_names[o]) : dot_id("actuator", c.names().reg[r]);
  };
  auto src_node = [&](std::uint32_t s) {
    const std::uint32_t o = out_owner(s);
    return o != kNone ? dot_id("afsm", c.afsm_names[o]) : dot_id("sensor", c.names().out[s]);
  };

  // clusters per host, per behaviour
  for (std::size_t h = 0; h < c.host_names.size(); ++h) {
    if (c.local_host[h] == 0) continue;
    const std::string& hn = c.host_names[h];
    os << "  subgraph " << dot_id("cluster_host", hn) << " {\n    label=\"host " << dot_label(hn)
       << "\";\n    style=rounded;\n";
    for (std::size_t g = 0; g < c.gates.size(); ++g) {
      const auto& gr = c.gates[g];
      if (gr.members_begin == gr.members_end || c.afsm_host(c.gate_members[gr.members_begin]) != hn)
        continue;
      os << "    subgraph " << dot_id("cluster_beh", c.gate_names[g]) << " {\n      label=\""
         << (c.gate_kind[g] == BehaviorKind::agent ? "agent " : "behaviour ")
         << dot_label(c.gate_names[g])
         << (c.gate_layer[g].empty() ? "" : " [" + dot_label(c.gate_layer[g]) + "]")
         << "\";\n      style=dashed;\n";
      if (gr.dynamic)
        os << "      " << dot_id("beh", c.gate_names[g])
           << " [shape=diamond, label=\"activation\\n+" << gr.constant << " [" << gr.lo << ","
           << gr.hi << "] >= " << gr.threshold << "\"];\n";
      for (std::uint32_t i = gr.members_begin; i < gr.members_end; ++i) {
        const std::uint32_t a = c.gate_members[i];
        os << "      " << dot_id("afsm", c.afsm_names[a]) << " [shape=box, label=\""
           << dot_label(c.afsm_names[a]) << "\"];\n";
      }
      os << "    }\n";
    }
    for (std::uint32_t a = 0; a < c.afsms.size(); ++a)
      if (c.afsms[a].gate == kNone && c.afsm_host(a) == hn)
        os << "    " << dot_id("afsm", c.afsm_names[a]) << " [shape=box, label=\""
           << dot_label(c.afsm_names[a]) << "\"];\n";
    for (std::size_t k = 0; k < c.sensor_names.size(); ++k)
      if (c.sensor_host[k] == hn)
        os << "    " << dot_id("sensor", c.sensor_names[k]) << " [shape=invhouse, label=\""
           << dot_label(c.sensor_names[k]) << "\"];\n";
    for (std::size_t k = 0; k < c.actuator_names.size(); ++k)
      if (c.actuator_host[k] == hn)
        os << "    " << dot_id("actuator", c.actuator_names[k]) << " [shape=house, label=\""
           << dot_label(c.actuator_names[k]) << "\"];\n";
    for (const auto& s : c.sups)
      if (reg_host(s.reg) == hn)
        os << "    " << dot_id("S", s.name)
           << " [shape=circle, fixedsize=true, width=0.3, label=\"S\", xlabel=\""
           << dot_label(s.name) << "\\n"
           << seconds_str(s.period) << "\"];\n";
    for (const auto& i : c.inhs)
      if (out_host(i.out) == hn)
        os << "    " << dot_id("I", i.name)
           << " [shape=circle, fixedsize=true, width=0.3, label=\"I\", xlabel=\""
           << dot_label(i.name) << "\\n"
           << seconds_str(i.period) << "\"];\n";
    os << "  }\n";
  }

  // suppressor chains: bottom S -> ... -> top S -> register owner
  for (std::uint32_t r = 0; r < c.n_regs; ++r) {
    const std::uint32_t n = c.reg_chain_count[r];
    if (n == 0) continue;
    for (std::uint32_t k = n; k-- > 0;) {
      const std::string from = dot_id("S", c.sups[c.chain[c.reg_chain_begin[r] + k]].name);
      const std::string to =
          k == 0 ? reg_node(r) : dot_id("S", c.sups[c.chain[c.reg_chain_begin[r] + k - 1]].name);
      os << "  " << from << " -> " << to;
      if (k == 0 && c.reg_owner[r] != kNone)
        os << " [headlabel=\"" << dot_label(port_of(c.names().reg[r])) << "\"]";
      os << ";\n";
    }
  }
  // inhibitor chains on outputs: source -> I1 -> I2 ...
  std::vector<std::string> out_tail(c.outs.size());
  for (std::uint32_t s = 0; s < c.outs.size(); ++s) {
    const auto& o = c.out_side[s];
    std::string tail = src_node(s);
    for (std::uint32_t i = o.inh_begin; i < o.inh_end; ++i) {
      const std::string inode = dot_id("I", c.inhs[c.inh_list[i]].name);
      os << "  " << tail << " -> " << inode;
      if (i == o.inh_begin && out_owner(s) != kNone)
        os << " [taillabel=\"" << dot_label(port_of(c.names().out[s])) << "\"]";
      os << ";\n";
      tail = inode;
    }
    out_tail[s] = tail;
  }
  // wires
  for (std::uint32_t w = 0; w < c.wire_names.size(); ++w) {
    if (c.wire_edge_begin[w] == c.wire_edge_end[w]) continue;
    const std::uint32_t s = c.out_of_wire[w];
    std::string from;
    bool src_has_inh = false;
    if (s != kNone) {
      from = out_tail[s];
      src_has_inh = c.out_side[s].inh_begin != c.out_side[s].inh_end;
    } else {
      from = dot_id("remote", c.wire_names[w]);
      os << "  " << from << " [shape=box, style=dotted, label=\"" << dot_label(c.wire_names[w])
         << "\\n(host " << dot_label(c.wire_src_host[w]) << ")\"];\n";
    }
    for (std::uint32_t e = c.wire_edge_begin[w]; e < c.wire_edge_end[w]; ++e) {
      const auto& em = c.edges[e];
      const std::string& target = c.edge_target(em);
      std::string to;
      std::string head;
      if (!em.local) {
        to = dot_id("remote", target);
        os << "  " << to << " [shape=box, style=dotted, label=\"" << dot_label(target)
           << "\\n(other host)\"];\n";
      } else if (em.kind == detail::DestKind::reg) {
        const std::uint32_t r = em.index;
        if (c.reg_chain_count[r] > 0) {
          to = dot_id("S", c.sups[c.chain[c.reg_chain_begin[r] + c.reg_chain_count[r] - 1]].name);
        } else {
          to = reg_node(r);
          if (c.reg_owner[r] != kNone) head = port_of(target);
        }
      } else if (em.kind == detail::DestKind::sup) {
        to = dot_id("S", target);
      } else if (em.kind == detail::DestKind::inh) {
        to = dot_id("I", target);
      } else {
        to = dot_id("beh", target);
      }
      std::vector<std::string> attrs;
      if (s != kNone && !src_has_inh && out_owner(s) != kNone)
        attrs.push_back("taillabel=\"" + dot_label(port_of(c.wire_names[w])) + "\"");
      if (!head.empty()) attrs.push_back("headlabel=\"" + dot_label(head) + "\"");
      if (em.kind == detail::DestKind::sup || em.kind == detail::DestKind::inh)
        attrs.emplace_back("arrowhead=odot");
      if (em.delayed) {
        attrs.emplace_back("style=dashed");
        attrs.emplace_back("label=\"1 tick\"");
      }
      if (em.bus) {
        attrs.emplace_back("color=blue");
        attrs.emplace_back("penwidth=2");
        if (c.wire_port[w] != kNone && !em.delayed)
          attrs.push_back("label=\"bus " + std::to_string(c.wire_port[w]) + "\"");
      }
      os << "  " << from << " -> " << to;
      if (!attrs.empty()) {
        os << " [";
        for (std::size_t k = 0; k < attrs.size(); ++k) os << (k == 0 ? "" : ", ") << attrs[k];
        os << "]";
      }
      os << ";\n";
    }
  }
  os << "}\n";
  return os.str();
}

// --- text -----------------------------------------------------------------------------

std::string Network::to_text(const Context& x) const {
  const detail::Compiled& c = *impl_;
  std::ostringstream os;
  os << "hannibal-behavior-context 1\n";
  os << "tick " << x.tick_ << "\n";
  os << "time_ns " << x.now_ << "\n";
  for (std::uint32_t r = 0; r < c.n_regs; ++r)
    os << "reg " << c.names().reg[r] << ' ' << x.regs_[r].value << ' ' << x.regs_[r].tick << "\n";
  for (std::uint32_t a = 0; a < c.afsms.size(); ++a) {
    const auto& ar = c.afsms[a];
    const auto& ty = c.types[ar.type];
    os << "afsm " << c.afsm_names[a] << ' ' << ty.state_names[x.afsm_[a].state] << ' '
       << int{x.afsm_[a].started} << "\n";
    for (std::uint32_t v = 0; v < ty.n_vars; ++v)
      os << "var " << c.afsm_names[a] << '.' << ty.def->variables()[v].name << ' '
         << x.vars_[ar.var_base + v] << "\n";
    for (std::uint32_t t = 0; t < ty.n_timers; ++t)
      os << "timer " << c.afsm_names[a] << '.' << ty.def->timers()[t].name << ' '
         << time_str(x.timers_[ar.timer_base + t].deadline) << ' '
         << x.timers_[ar.timer_base + t].fired << "\n";
  }
  for (std::uint32_t s = 0; s < c.n_sups; ++s)
    os << "sup " << c.sups[s].name << ' ' << time_str(x.sup_until_[s]) << "\n";
  for (std::uint32_t i = 0; i < c.n_inhs; ++i)
    os << "inh " << c.inhs[i].name << ' ' << time_str(x.inh_until_[i]) << "\n";
  for (std::uint32_t g = 0; g < c.gates.size(); ++g)
    os << "behavior " << c.gate_names[g] << ' ' << int{x.gate_active_[g]} << ' ' << x.gate_level_[g]
       << ' ' << x.gate_accum_[g] << ' ' << x.gate_rise_[g] << ' '
       << time_str(x.gate_last_above_[g]) << "\n";
  for (std::uint32_t i = 0; i < x.pend_count_; ++i)
    os << "pending " << x.pend_list_[i] << ' ' << x.pend_val_[x.pend_list_[i]] << "\n";
  for (std::uint32_t i = 0; i < x.tx_count_; ++i)
    os << "tx " << x.tx_[i].port << ' ' << x.tx_[i].value << ' ' << int{x.tx_[i].src} << ' '
       << int{x.tx_[i].dst} << "\n";
  const Counters& t = x.totals_;
  os << "totals " << t.runs << ' ' << t.messages << ' ' << t.suppressed << ' ' << t.inhibited << ' '
     << t.transmitted << ' ' << t.received_bus << ' ' << t.ignored_bus << ' ' << t.ignored_sensors
     << ' ' << t.tx_overflow << ' ' << t.faults << "\n";
  return os.str();
}

namespace {

class LineReader {
 public:
  LineReader(std::string_view line, std::size_t lineno) : line_(line), lineno_(lineno) {}
  std::string_view word() {
    while (pos_ < line_.size() && line_[pos_] == ' ') ++pos_;
    const std::size_t b = pos_;
    while (pos_ < line_.size() && line_[pos_] != ' ') ++pos_;
    if (b == pos_) fail("missing field");
    return line_.substr(b, pos_ - b);
  }
  template <class T>
  T num() {
    const std::string_view w = word();
    T v{};
    auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc{} || p != w.data() + w.size()) fail("bad number '" + std::string(w) + "'");
    return v;
  }
  std::int64_t time() {
    const std::string_view w = word();
    if (w == "never") return detail::kNever;
    if (w == "-") return detail::kLongAgo;
    std::int64_t v{};
    auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc{} || p != w.data() + w.size()) fail("bad time '" + std::string(w) + "'");
    return v;
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw ContextParseError("context text line " + std::to_string(lineno_) + ": " + why + ": '" +
                            std::string(line_) + "'");
  }

 private:
  std::string_view line_;
  std::size_t lineno_;
  std::size_t pos_ = 0;
};

}  // namespace

Context Network::context_from_text(std::string_view text) const {
  const detail::Compiled& c = *impl_;
  Context x = make_context();
  std::unordered_map<std::string, std::pair<std::uint32_t, std::uint32_t>> vars,
      timers;  // name -> (afsm, k)
  std::unordered_map<std::string, std::uint32_t> sups, inhs;
  for (std::uint32_t a = 0; a < c.afsms.size(); ++a) {
    const auto& ty = c.types[c.afsms[a].type];
    for (std::uint32_t v = 0; v < ty.n_vars; ++v)
      vars.emplace(c.afsm_names[a] + "." + ty.def->variables()[v].name, std::pair{a, v});
    for (std::uint32_t t = 0; t < ty.n_timers; ++t)
      timers.emplace(c.afsm_names[a] + "." + ty.def->timers()[t].name, std::pair{a, t});
  }
  for (std::uint32_t s = 0; s < c.n_sups; ++s) sups.emplace(c.sups[s].name, s);
  for (std::uint32_t i = 0; i < c.n_inhs; ++i) inhs.emplace(c.inhs[i].name, i);
  std::size_t lineno = 0;
  std::size_t pos = 0;
  bool header = false;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++lineno;
    if (line.empty()) continue;
    LineReader r(line, lineno);
    const std::string_view kw = r.word();
    auto find = [&](const auto& m, std::string_view n, const char* what) {
      auto it = m.find(typename std::decay_t<decltype(m)>::key_type(n));
      if (it == m.end()) r.fail(std::string("unknown ") + what + " '" + std::string(n) + "'");
      return it->second;
    };
    if (kw == "hannibal-behavior-context") {
      if (r.num<int>() != 1) r.fail("unsupported version");
      header = true;
    } else if (!header) {
      r.fail("missing header");
    } else if (kw == "tick") {
      x.tick_ = r.num<std::uint32_t>();
    } else if (kw == "time_ns") {
      x.now_ = r.num<std::int64_t>();
    } else if (kw == "reg") {
      const std::uint32_t i = find(c.lookup().reg, r.word(), "register");
      x.regs_[i].value = r.num<Value>();
      x.regs_[i].tick = r.num<std::uint32_t>();
    } else if (kw == "afsm") {
      const std::uint32_t a = find(c.lookup().afsm, r.word(), "AFSM");
      const auto& names = c.types[c.afsms[a].type].state_names;
      const std::string_view st = r.word();
      auto it = std::find(names.begin(), names.end(), st);
      if (it == names.end()) r.fail("unknown state '" + std::string(st) + "'");
      x.afsm_[a].state = static_cast<std::uint16_t>(it - names.begin());
      x.afsm_[a].started = r.num<std::uint8_t>();
    } else if (kw == "var") {
      const auto [a, v] = find(vars, r.word(), "variable");
      x.vars_[c.afsms[a].var_base + v] = r.num<std::int32_t>();
    } else if (kw == "timer") {
      const auto [a, t] = find(timers, r.word(), "timer");
      const std::uint32_t k = c.afsms[a].timer_base + t;
      x.timers_[k].deadline = r.time();
      x.timers_[k].fired = r.num<std::uint32_t>();
    } else if (kw == "sup") {
      const std::uint32_t s = find(sups, r.word(), "suppressor");
      x.sup_until_[s] = r.time();
    } else if (kw == "inh") {
      const std::uint32_t i = find(inhs, r.word(), "inhibitor");
      x.inh_until_[i] = r.time();
    } else if (kw == "behavior") {
      const std::uint32_t g = find(c.lookup().gate, r.word(), "behaviour");
      x.gate_active_[g] = r.num<std::uint8_t>();
      x.gate_level_[g] = r.num<std::int32_t>();
      x.gate_accum_[g] = r.num<std::int32_t>();
      x.gate_rise_[g] = r.num<std::uint32_t>();
      x.gate_last_above_[g] = r.time();
    } else if (kw == "pending") {
      const auto slot = r.num<std::uint32_t>();
      if (slot >= x.pend_flag_.size() || x.pend_flag_[slot] != 0) r.fail("bad delay slot");
      x.pend_flag_[slot] = 1;
      x.pend_val_[slot] = r.num<Value>();
      x.pend_list_[x.pend_count_++] = slot;
    } else if (kw == "tx") {
      if (x.tx_count_ >= x.tx_.size()) r.fail("transmit list overflow");
      BusMessage m;
      m.port = r.num<BusPortId>();
      m.value = r.num<Value>();
      m.src = r.num<HostId>();
      m.dst = r.num<HostId>();
      x.tx_[x.tx_count_++] = m;
    } else if (kw == "totals") {
      Counters& t = x.totals_;
      for (std::uint64_t* f :
           {&t.runs, &t.messages, &t.suppressed, &t.inhibited, &t.transmitted, &t.received_bus,
            &t.ignored_bus, &t.ignored_sensors, &t.tx_overflow, &t.faults})
        *f = r.num<std::uint64_t>();
    } else {
      r.fail("unknown item");
    }
  }
  if (!header)
    throw ContextParseError("context text: missing header 'hannibal-behavior-context 1'");
  for (std::uint32_t t = 0; t < c.n_timers; ++t)
    if (x.timers_[t].deadline != detail::kNever) detail::Runtime::wheel_insert(x, t);
  return x;
}

std::string Network::format_trace(const Context& ctx) const {
  const detail::Compiled& c = *impl_;
  std::ostringstream os;
  static constexpr const char* kKinds[] = {"delivered", "suppressed", "inhibited", "transmitted",
                                           "received"};
  for (const TraceEvent& e : ctx.trace()) {
    os << "tick " << e.tick << ' ' << kKinds[static_cast<int>(e.kind)] << ' '
       << (e.wire < c.wire_names.size() ? c.wire_names[e.wire] : std::string("?")) << " -> ";
    switch (e.target_kind) {
      case 0: os << (e.target < c.names().reg.size() ? c.names().reg[e.target] : "?"); break;
      case 1: os << "S " << (e.target < c.sups.size() ? c.sups[e.target].name : "?"); break;
      case 2: os << "I " << (e.target < c.inhs.size() ? c.inhs[e.target].name : "?"); break;
      case 3:
        os << "activation " << (e.target < c.gate_names.size() ? c.gate_names[e.target] : "?");
        break;
      default:
        os << "host "
           << (e.target == kBroadcast
                   ? std::string("*")
                   : (e.target < c.host_names.size() ? c.host_names[e.target] : std::string("?")));
        break;
    }
    os << " = " << e.value << "\n";
  }
  return os.str();
}

}  // namespace hannibal::behavior
