// The compiler's second phase: the tick order. Local AFSMs and the gates of behaviours with
// activation wires are nodes; a wire delivered within the tick is an edge. Loops are broken
// by delaying the wires into each loop's entry node, then nodes run in topological order,
// smallest name first.
#include <algorithm>
#include <numeric>
#include <queue>
#include <string_view>

#include "compiler.hpp"

namespace hannibal::behavior::compile {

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
    std::sort(by_name.begin(), by_name.end(),
              [&](std::uint32_t a, std::uint32_t b) { return node_names[a] < node_names[b]; });
    node_name_key.resize(n);
    for (std::uint32_t r = 0; r < n; ++r) node_name_key[by_name[r]] = r;
  }

  // edges
  std::vector<std::uint32_t> e_from, e_to, e_flat;  // e_flat: flat dest index, kNone = gate->member
  auto reg_node = [&](std::uint32_t r) {
    return r < act_base_ ? node_of_afsm_[reg_owner_[r]] : kNone;
  };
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
        case End::K::inh:
          to = inh_src_[t.idx] < sensor_base_ ? node_of_afsm_[src_owner_[inh_src_[t.idx]]] : kNone;
          break;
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
      if (cur == kNone || std::pair{node_is_gate[v] == 0, node_name_key[v]} <
                              std::pair{node_is_gate[cur] == 0, node_name_key[cur]})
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
  std::priority_queue<std::pair<std::uint32_t, std::uint32_t>,
                      std::vector<std::pair<std::uint32_t, std::uint32_t>>, std::greater<>>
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

}  // namespace hannibal::behavior::compile
