// The compiler's last phase: writes the detail::Compiled tables of the hosts being built,
// one emit_* function per kind of output. Everything is numbered locally: only what runs on
// this build's hosts gets a register, source, suppressor, inhibitor or gate.
#include <algorithm>
#include <atomic>
#include <set>
#include <string>
#include <unordered_map>

#include "compiler.hpp"

namespace hannibal::behavior::compile {

namespace {

std::atomic<std::uint64_t> g_serial{1};

detail::DestKind dest_kind_of(End::K k) {
  switch (k) {
    case End::K::sup: return detail::DestKind::sup;
    case End::K::inh: return detail::DestKind::inh;
    case End::K::behavior: return detail::DestKind::gate;
    default: return detail::DestKind::reg;
  }
}

template <class Words>
void set_bit(Words& words, std::uint32_t bit) {
  words[bit >> 6] |= std::uint64_t{1} << (bit & 63U);
}

}  // namespace

void Compiler::emit() {
  c_ = std::make_shared<detail::Compiled>();
  c_->serial = g_serial.fetch_add(1);
  number_local_afsms();
  emit_types();
  emit_gates();
  emit_nodes();
  emit_afsms();
  emit_actuators();
  emit_sensors();
  emit_suppressors();
  emit_inhibitors();
  emit_outputs();
  emit_wires();
  emit_node_summaries();
}

// AFSM internal order = schedule order.
void Compiler::number_local_afsms() {
  const std::uint32_t na = u32(local_afsms_.size());
  afsm_internal_.assign(afsm_order_.size(), kNone);
  internal_sorted_.clear();
  internal_sorted_.reserve(na);
  for (std::uint32_t v : schedule_)
    if (v < na) {
      afsm_internal_[local_afsms_[v]] = u32(internal_sorted_.size());
      internal_sorted_.push_back(local_afsms_[v]);
    }
}

void Compiler::emit_types() {
  detail::Compiled& c = *c_;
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
    for (const auto& r : t->rules()) {
      detail::RuleRt rr{.kind = r.when.kind(),
                        .plain = r.when.kind() == When::Kind::received && r.when.state_filter() < 0,
                        .arg = r.when.arg(),
                        .state = r.when.state_filter()};
      const void* fn = r.direct.target != nullptr ? r.direct.target(r.action) : nullptr;
      if (fn != nullptr) {
        rr.call = r.direct.call;
        rr.fn = fn;
      } else {  // through the std::function
        rr.call = &detail::call_action;
        rr.fn = &r.action;
      }
      tr.rules.push_back(rr);
    }
    tr.state_names = t->states();
    if (tr.state_names.empty()) tr.state_names.emplace_back("idle");
    c.types.push_back(std::move(tr));
  }
  // keep the type definitions (and so the actions) alive
  for (const auto& a : d_.afsms) {
    auto& tr = c.types[type_index_.at(a.type.get())];
    if (!tr.def) tr.def = a.type;
  }
}

void Compiler::emit_gates() {
  detail::Compiled& c = *c_;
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
    for (std::uint32_t m : beh_members_[b]) mem.push_back(afsm_internal_[m]);
    std::sort(mem.begin(), mem.end());
    c.gate_members.insert(c.gate_members.end(), mem.begin(), mem.end());
    gr.members_end = u32(c.gate_members.size());
    c.gate_names[g] = bd.name;
    c.gate_layer[g] = bd.opts.layer;
    c.gate_kind[g] = bd.opts.kind;
  }
}

void Compiler::emit_nodes() {
  detail::Compiled& c = *c_;
  const std::uint32_t na = u32(local_afsms_.size());
  c.nodes.resize(schedule_.size());
  for (std::uint32_t r = 0; r < schedule_.size(); ++r) {
    const std::uint32_t v = schedule_[r];
    if (v < na) {
      c.nodes[r].index = afsm_internal_[local_afsms_[v]];
    } else {
      std::uint32_t g = 0;
      while (node_of_gate_[g] != v) ++g;
      c.nodes[r].kind = 1;
      c.nodes[r].index = g;
    }
  }
  c.n_words = u32((schedule_.size() + 63) / 64);
  c.continuous.assign(c.n_words, 0);
  c.all_afsms.assign(c.n_words, 0);
}

// The local AFSMs with their registers (inputs), sources (outputs), variables and timers.
void Compiler::emit_afsms() {
  detail::Compiled& c = *c_;
  const std::uint32_t na = u32(local_afsms_.size());
  reg_local_.assign(n_regs_, kNone);
  src_local_.assign(n_srcs_, kNone);
  c.afsms.resize(na);
  c.afsm_names.resize(na);
  c.afsm_host_id.resize(na);
  c.afsm_layer_id.resize(na);
  std::unordered_map<std::string, std::uint32_t> layer_ids;
  std::uint32_t regs = 0, outs = 0, vars = 0, timers = 0;
  c.reg_owner.reserve(n_regs_);
  c.params.reserve(afsm_params_.size());
  for (std::uint32_t i = 0; i < na; ++i) {
    const std::uint32_t s = internal_sorted_[i];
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
    for (std::uint32_t p = 0; p < tr.n_params; ++p)
      c.params.push_back(afsm_params_[afsm_param_base_[s] + p]);
    ar.gate = afsm_beh_[s] == kNone ? kNone : gate_of_beh_[afsm_beh_[s]];
    if (ar.gate != kNone) {
      const detail::GateRt& gr = c.gates[ar.gate];
      ar.gate_mode = gr.dynamic ? 1 : gr.static_active ? 0 : 2;
    }
    for (std::uint32_t p = 0; p < tr.n_in; ++p) {
      reg_local_[reg_base_[s] + p] = regs + p;
      c.reg_owner.push_back(i);
    }
    for (std::uint32_t p = 0; p < tr.n_out; ++p) {
      src_local_[src_base_[s] + p] = outs + p;
    }
    for (const auto& v : ad.type->variables()) c.var_init.push_back(v.value);
    for (std::uint32_t t = 0; t < tr.n_timers; ++t) {
      c.timer_owner.push_back(i);
      c.timer_period.push_back(tr.timer_period[t].count());
    }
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
    set_bit(c.all_afsms, ar.rank);
    if (tr.every_tick) set_bit(c.continuous, ar.rank);
  }
  for (auto& n : c.nodes)
    if (n.kind == 0) {
      const detail::AfsmRt& ar = c.afsms[n.index];
      n.gate_mode = ar.gate_mode;
      n.ty = &c.types[ar.type];  // c.types is complete (emit_types)
      n.type = ar.type;
      n.reg_base = ar.reg_base;
      n.out_base = ar.out_base;
      n.var_base = ar.var_base;
      n.timer_base = ar.timer_base;
      n.param_base = ar.param_base;
      n.gate = ar.gate;
    }
  for (const auto& g : c.gates)
    if (g.dynamic) {
      set_bit(c.continuous, g.rank);
      set_bit(c.all_afsms, g.rank);
    }
  c.n_afsm_regs = regs;
  c.n_afsm_outs = outs;
  c.n_vars = vars;
  c.n_timers = timers;
}

// Local actuators: registers after the AFSMs' inputs.
void Compiler::emit_actuators() {
  detail::Compiled& c = *c_;
  std::uint32_t regs = c.n_afsm_regs;
  for (std::uint32_t k = 0; k < act_order_.size(); ++k) {
    const auto& ad = d_.actuators[act_order_[k]];
    if (!local_id(act_hid_[k])) continue;
    reg_local_[act_base_ + k] = regs++;
    c.reg_owner.push_back(kNone);
    c.actuator_names.push_back(ad.name);
    c.actuator_host.push_back(ad.opts.host);
  }
  c.n_regs = regs;
}

// Every sensor is named (a caller may inject any); local ones are sources after the AFSMs'
// outputs.
void Compiler::emit_sensors() {
  detail::Compiled& c = *c_;
  std::uint32_t outs = c.n_afsm_outs;
  c.sensor_index.reserve(sensor_order_.size());
  c.sensor_out.assign(sensor_order_.size(), kNone);
  for (std::uint32_t k = 0; k < sensor_order_.size(); ++k) {
    const auto& sd = d_.sensors[sensor_order_[k]];
    c.sensor_names.push_back(sd.name);
    c.sensor_host.push_back(sd.opts.host);
    c.sensor_index.emplace(sd.name, k);
    if (!local_id(sensor_hid_[k])) continue;
    src_local_[sensor_base_ + k] = outs;
    c.sensor_out[k] = outs++;
    c.local_sensor_names.push_back(k);
  }
  n_local_outs_ = outs;
}

// Local suppressors (by name), and per register the chain of suppressors on it.
void Compiler::emit_suppressors() {
  detail::Compiled& c = *c_;
  sup_local_.assign(sup_order_.size(), kNone);
  for (std::uint32_t s = 0; s < sup_order_.size(); ++s) {
    if (reg_local_[sup_reg_[s]] == kNone) continue;
    sup_local_[s] = c.n_sups++;
    c.sup_period.push_back(d_.sups[sup_order_[s]].period.count());
    c.sups.push_back(detail::SupMeta{d_.sups[sup_order_[s]].name,
                                     d_.sups[sup_order_[s]].period.count(), reg_local_[sup_reg_[s]],
                                     sup_on_[s]});
  }
  c.reg_chain_begin.assign(c.n_regs, 0);
  c.reg_chain_count.assign(c.n_regs, 0);
  std::vector<std::uint32_t> regs_with_chain;
  for (const auto& [r, ch] : chains_)
    if (reg_local_[r] != kNone) regs_with_chain.push_back(r);
  std::sort(regs_with_chain.begin(), regs_with_chain.end(),
            [&](std::uint32_t a, std::uint32_t b) { return reg_local_[a] < reg_local_[b]; });
  for (std::uint32_t r : regs_with_chain) {
    const auto& ch = chains_.at(r);
    c.reg_chain_begin[reg_local_[r]] = u32(c.chain.size());
    c.reg_chain_count[reg_local_[r]] = u32(ch.size());
    for (std::uint32_t s : ch) c.chain.push_back(sup_local_[s]);
  }
}

// Local inhibitors (by name): those on a local source.
void Compiler::emit_inhibitors() {
  detail::Compiled& c = *c_;
  inh_local_.assign(inh_order_.size(), kNone);
  inh_of_src_.assign(n_local_outs_, {});
  for (std::uint32_t k = 0; k < inh_order_.size(); ++k) {
    const std::uint32_t ls = src_local_[inh_src_[k]];
    if (ls == kNone) continue;
    inh_local_[k] = c.n_inhs++;
    c.inh_period.push_back(d_.inhs[inh_order_[k]].period.count());
    c.inhs.push_back(
        detail::InhMeta{d_.inhs[inh_order_[k]].name, d_.inhs[inh_order_[k]].period.count(), ls});
    inh_of_src_[ls].push_back(inh_local_[k]);
  }
}

// One OutInfo per local source, with the inhibitors on it.
void Compiler::emit_outputs() {
  detail::Compiled& c = *c_;
  c.outs.assign(n_local_outs_, detail::OutInfo{});
  c.out_side.assign(n_local_outs_, detail::OutSide{});
  for (std::uint32_t s = 0; s < n_local_outs_; ++s) {
    c.out_side[s].inh_begin = u32(c.inh_list.size());
    c.inh_list.insert(c.inh_list.end(), inh_of_src_[s].begin(), inh_of_src_[s].end());
    c.out_side[s].inh_end = u32(c.inh_list.size());
  }
}

namespace {
std::uint16_t chain_count(std::uint32_t n) {
  if (n > 0xFFFF) throw WiringError("more than 65535 suppressors stacked on one line");
  return static_cast<std::uint16_t>(n);
}
}  // namespace

detail::Dest Compiler::make_dest(const TmpDest& t) const {
  const detail::Compiled& c = *c_;
  detail::Dest d;
  switch (t.kind) {
    case End::K::reg: {
      d.kind = detail::DestKind::reg;
      d.reg = reg_local_[t.idx];
      d.target = c.reg_chain_begin[d.reg];
      d.chain_count = chain_count(c.reg_chain_count[d.reg]);
      break;
    }
    case End::K::sup: {
      d.kind = detail::DestKind::sup;
      d.target = sup_local_[t.idx];
      d.reg = reg_local_[sup_reg_[t.idx]];
      d.chain_count = chain_count(sup_level_[t.idx]);
      break;
    }
    case End::K::inh:
      d.kind = detail::DestKind::inh;
      d.target = inh_local_[t.idx];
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
}

// Hosts, and per wire: its edges (for the description), its local destinations (those of a
// local source, or those fed from a bus port) and its bus transmissions.
void Compiler::emit_wires() {
  detail::Compiled& c = *c_;
  c.local_host.assign(local_.begin(), local_.end());
  c.host_names = hosts_;
  for (std::size_t h = 0; h < hosts_.size(); ++h)
    c.host_index.emplace(hosts_[h], static_cast<std::uint32_t>(h));
  c.wire_port = wire_port_;
  c.port_wire = port_wire_;
  c.port_resend.assign(port_wire_.size(), 0);
  for (std::size_t p = 0; p < port_wire_.size(); ++p)
    c.port_resend[p] = wires_[port_wire_[p]].resend_unacknowledged ? 1 : 0;
  c.port_dest_begin.assign(port_wire_.size(), 0);
  c.port_dest_end.assign(port_wire_.size(), 0);
  c.out_of_wire.assign(wires_.size(), kNone);
  c.wire_edge_begin.assign(wires_.size(), 0);
  c.wire_edge_end.assign(wires_.size(), 0);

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
    const std::uint32_t ls = src_local_[w.src];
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
            case End::K::reg: em.index = reg_local_[t.idx]; break;
            case End::K::sup: em.index = sup_local_[t.idx]; break;
            case End::K::inh: em.index = inh_local_[t.idx]; break;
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
      o.more_begin = o.more_end = u32(c.dests.size());
      bool first = true;
      std::set<HostId> remote;
      for (std::uint32_t j = 0; j < w.dests.size(); ++j) {
        const TmpDest& t = w.dests[j];
        const HostId dh = dest_hid(t);
        if (!local_id(dh)) {
          remote.insert(dh);
          continue;
        }
        detail::Dest d = make_dest(t);
        const bool delayed = t.user_delayed || dest_cut_[dest_flat_base_[wi] + j] != 0 ||
                             (o_.cross_host == CrossHostWires::next_tick && dh != sh);
        if (delayed) {
          detail::Dest slot;
          slot.kind = detail::DestKind::delay;
          slot.target = u32(c.delay_dests.size());
          c.delay_dests.push_back(d);
          c.delay_wire.push_back(wi);
          d = slot;
        }
        if (first)
          o.first = d;
        else
          c.dests.push_back(d);
        first = false;
      }
      o.more_end = u32(c.dests.size());
      detail::OutSide& side = c.out_side[ls];
      side.tx_begin = u32(c.txs.size());
      const HostId src_h = sh;
      if (!remote.empty()) {
        const auto port = static_cast<BusPortId>(wire_port_[wi]);
        if (w.broadcast) {
          c.txs.push_back(detail::TxInfo{port, src_h, kBroadcast});
        } else {
          for (HostId h : remote) c.txs.push_back(detail::TxInfo{port, src_h, h});
        }
      }
      side.tx_end = u32(c.txs.size());
      const bool has_side = side.inh_begin != side.inh_end || side.tx_begin != side.tx_end;
      o.extra = (has_side ? detail::OutInfo::kSide : 0U) |
                (o.more_begin != o.more_end ? detail::OutInfo::kMore : 0U);
      // a sensor may be injected more than once a tick: leave room for a few
      tx_cap += (side.tx_end - side.tx_begin) * (w.src >= sensor_base_ ? 4U : 1U);
    } else if (wire_port_[wi] != kNone && any_local_dest) {
      const std::uint32_t p = wire_port_[wi];
      c.port_dest_begin[p] = u32(c.port_dests.size());
      for (const TmpDest& t : w.dests)
        if (local_id(dest_hid(t))) c.port_dests.push_back(make_dest(t));
      c.port_dest_end[p] = u32(c.port_dests.size());
    }
  }
  c.tx_capacity = tx_cap;
}

// What the tick loop reads first about each AFSM node (its first destination, delay slot,
// suppressor and inhibitor), the timers' ranks, and whether to prefetch.
void Compiler::emit_node_summaries() {
  detail::Compiled& c = *c_;
  // below this the state fits in the caches and prefetching only costs instructions
  c.prefetch = o_.prefetch == Prefetch::always ||
               (o_.prefetch == Prefetch::automatic && c.nodes.size() >= 20000);
  c.timer_rank.resize(c.timer_owner.size());
  for (std::size_t t = 0; t < c.timer_owner.size(); ++t)
    c.timer_rank[t] = c.afsms[c.timer_owner[t]].rank;
  for (auto& n : c.nodes) {
    if (n.kind != 0 || n.out_base >= c.outs.size()) continue;
    const std::uint32_t n_out = c.types[c.afsms[n.index].type].n_out;
    auto note = [&](const detail::Dest& d) {
      if (n.slot == kNone && d.kind == detail::DestKind::delay) n.slot = d.target;
      if (n.sup == kNone && d.kind == detail::DestKind::sup) n.sup = d.target;
      if (n.sup == kNone && (d.kind == detail::DestKind::reg || d.kind == detail::DestKind::sup) &&
          d.chain_count > 0)
        n.sup = c.chain[c.reg_chain_begin[d.reg]];
    };
    for (std::uint32_t o = n.out_base; o < n.out_base + n_out; ++o) {
      const detail::OutInfo& oi = c.outs[o];
      const detail::OutSide& side = c.out_side[o];
      if (n.inh == kNone && side.inh_begin < side.inh_end) n.inh = c.inh_list[side.inh_begin];
      if (n.dest_begin == kNone && oi.more_begin < oi.more_end) n.dest_begin = oi.more_begin;
      note(oi.first);
      for (std::uint32_t k = oi.more_begin; k < oi.more_end; ++k) note(c.dests[k]);
    }
  }
}

}  // namespace hannibal::behavior::compile
