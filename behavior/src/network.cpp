// The tick: injection, timers, behaviour gates, AFSM runs, message propagation.
#include <algorithm>
#include <bit>
#include <limits>

#include "compiled.hpp"

namespace hannibal::behavior {

namespace detail {

// A rule's action called through its std::function (one whenever() did not wrap).
void call_action(const void* action, Api& api) {
  if ((*static_cast<const Action*>(action))(api) == Status::fault) api.fault_ = true;
}

namespace {
constexpr int kPrefetchFar = 12;
constexpr int kPrefetchNear = 6;
constexpr std::size_t kPrefetchStep = 4;  // inputs between two links of a sensor's chain

inline void prefetch_lines(const void* p, int lines) noexcept {
  const char* c = static_cast<const char*>(p);
  for (int i = 0; i < lines; ++i) __builtin_prefetch(c + std::ptrdiff_t{64} * i);
}

/// Walks the set bits of the wake mask as they were when the cursor passed (a hint only).
struct Cursor {
  const std::uint64_t* words;
  std::uint32_t n_words;
  std::uint32_t w = 0;
  std::uint64_t bits = 0;
  bool loaded = false;
  Cursor(const std::uint64_t* ws, std::uint32_t n) : words(ws), n_words(n) {}
  std::uint32_t next() noexcept {
    if (!loaded) {
      loaded = true;
      if (n_words == 0) return kNone;
      bits = words[0];
    }
    while (bits == 0) {
      if (++w >= n_words) {
        w = n_words;
        return kNone;
      }
      bits = words[w];
    }
    const auto b = static_cast<std::uint32_t>(std::countr_zero(bits));
    bits &= bits - 1;
    return (w << 6) | b;
  }
};
}  // namespace

// --- timer wheel ------------------------------------------------------------------------

namespace {
inline std::uint32_t wheel_bucket(std::int64_t t) noexcept {
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(t) >> Runtime::kWheelShift) &
         (Runtime::kWheelSize - 1);
}

// The list operations on the context's slots and bucket heads (the tick's through Hot).
[[gnu::always_inline]] inline void wheel_link(TimerSlot* timers, std::uint32_t* wheel,
                                              std::uint32_t timer) noexcept {
  TimerSlot& ts = timers[timer];
  std::uint32_t& head = wheel[wheel_bucket(ts.deadline)];
  ts.prev = kNone;
  ts.next = head;
  if (head != kNone) timers[head].prev = timer;
  head = timer;
}

[[gnu::always_inline]] inline void wheel_cut(TimerSlot* timers, std::uint32_t* wheel,
                                             std::uint32_t timer) noexcept {
  TimerSlot& ts = timers[timer];
  if (ts.prev != kNone)
    timers[ts.prev].next = ts.next;
  else
    wheel[wheel_bucket(ts.deadline)] = ts.next;
  if (ts.next != kNone) timers[ts.next].prev = ts.prev;
  ts.next = ts.prev = kNone;
}
}  // namespace

void Runtime::wheel_insert(Context& x, std::uint32_t timer) noexcept {
  wheel_link(x.timers_.data(), x.wheel_.data(), timer);
}

void Runtime::wheel_unlink(Context& x, std::uint32_t timer) noexcept {
  wheel_cut(x.timers_.data(), x.wheel_.data(), timer);
}

// (arm and disarm are not const: they change the context's timers, through raw pointers)
[[gnu::always_inline]] inline void
Runtime::arm_timer(  // NOLINT(readability-make-member-function-const)
    std::uint32_t timer, std::int64_t deadline) noexcept {
  TimerSlot& ts = h_.timers[timer];
  const bool queued = ts.deadline != kNever;
  if (queued && wheel_bucket(ts.deadline) == wheel_bucket(deadline) && deadline != kNever) {
    ts.deadline = deadline;  // same bucket: the list stays as it is
    return;
  }
  if (queued) wheel_cut(h_.timers, h_.wheel, timer);
  ts.deadline = deadline;
  if (deadline != kNever) wheel_link(h_.timers, h_.wheel, timer);
}

[[gnu::always_inline]] inline void Runtime::arm_timer_default(std::uint32_t timer,
                                                              std::int64_t now) noexcept {
  arm_timer(timer, now + std::max<std::int64_t>(0, h_.timer_period[timer]));
}

void Runtime::disarm_timer(  // NOLINT(readability-make-member-function-const)
    std::uint32_t timer) noexcept {
  TimerSlot& ts = h_.timers[timer];
  if (ts.deadline == kNever) return;
  wheel_cut(h_.timers, h_.wheel, timer);
  ts.deadline = kNever;
}

}  // namespace detail

// --- Api methods that need the runtime -------------------------------------------------

void Api::start_timer(TimerId t) {
  if (t.index >= shape_->n_timers) {
    fault_ = true;
    return;
  }
  rt_->arm_timer_default(at_->timer_base + t.index, now_);
}

void Api::start_timer(TimerId t, Duration period) {
  if (t.index >= shape_->n_timers) {
    fault_ = true;
    return;
  }
  const std::int64_t p = std::max<std::int64_t>(0, period.count());
  rt_->arm_timer(at_->timer_base + t.index, now_ + p);
}

void Api::stop_timer(TimerId t) {
  if (t.index >= shape_->n_timers) {
    fault_ = true;
    return;
  }
  rt_->disarm_timer(at_->timer_base + t.index);
}

namespace detail {

void Runtime::expire_timers(std::int64_t before) noexcept {
  // every bucket from the previous tick's time to this tick's (one turn at most); a bucket
  // also holds timers of later turns and, at its ends, later deadlines: those stay
  if (x_.wheel_.empty()) return;
  const auto first = static_cast<std::uint64_t>(before) >> kWheelShift;
  const auto last = static_cast<std::uint64_t>(now_) >> kWheelShift;
  const std::uint64_t count = std::min<std::uint64_t>(last - first + 1, kWheelSize);
  for (std::uint64_t k = 0; k < count; ++k) {
    std::uint32_t t = h_.wheel[(first + k) & (kWheelSize - 1)];
    while (t != kNone) {
      TimerSlot& ts = h_.timers[t];
      const std::uint32_t next = ts.next;
      if (ts.deadline <= now_) {
        wheel_cut(h_.timers, h_.wheel, t);
        ts.deadline = kNever;
        ts.fired = tick_;
        wake(ts.wake_rank);
      }
      t = next;
    }
  }
}

// --- trace ----------------------------------------------------------------------------

void Runtime::record(TraceEvent::Kind k, std::uint32_t wire, std::uint8_t tkind,
                     std::uint32_t target, Value v) noexcept {
  x_.trace_[x_.trace_head_] = TraceEvent{tick_, wire, target, v, k, tkind};
  x_.trace_head_ = (x_.trace_head_ + 1) % x_.trace_.size();
  ++x_.trace_total_;
}

// --- delivery -------------------------------------------------------------------------

template <bool Checked>
[[gnu::always_inline]] inline void Runtime::deliver_reg(const Dest& d, std::uint32_t chain_begin,
                                                        std::uint32_t chain_count, Value v,
                                                        std::uint32_t wire) noexcept {
  if (chain_count != 0) {
    const std::uint32_t* chain = h_.chain + chain_begin;
    for (std::uint32_t i = 0; i < chain_count; ++i) {
      if (now_ < h_.sup_until[chain[i]]) {
        ++rep_.counters.suppressed;
        trace<Checked>(TraceEvent::Kind::suppressed, wire, 0, d.reg, v);
        return;
      }
    }
  }
  detail::RegSlot& slot = h_.regs[d.reg];
  slot.value = v;
  slot.tick = tick_;
  ++rep_.counters.messages;
  wake(d.wake);
  trace<Checked>(TraceEvent::Kind::delivered, wire, 0, d.reg, v);
}

template <bool Checked>
[[gnu::always_inline]] inline void Runtime::deliver(const Dest& d, Value v,
                                                    std::uint32_t wire) noexcept {
  if (d.kind == DestKind::reg) [[likely]] {
    deliver_reg<Checked>(d, d.target, d.chain_count, v, wire);
    return;
  }
  switch (d.kind) {
    case DestKind::reg: break;
    case DestKind::sup:
      h_.sup_until[d.target] = now_ + h_.sup_period[d.target];
      trace<Checked>(TraceEvent::Kind::delivered, wire, 1, d.target, v);
      deliver_reg<Checked>(d, d.chain_count != 0 ? h_.reg_chain_begin[d.reg] : 0, d.chain_count, v,
                           wire);
      break;
    case DestKind::inh:
      h_.inh_until[d.target] = now_ + h_.inh_period[d.target];
      trace<Checked>(TraceEvent::Kind::delivered, wire, 2, d.target, v);
      wake(d.wake);  // kNone: inhibitors need no run, the edge only orders the schedule
      break;
    case DestKind::gate: {
      const std::int64_t sum = std::int64_t{h_.gate_accum[d.target]} + v;
      h_.gate_accum[d.target] = static_cast<std::int32_t>(std::clamp<std::int64_t>(
          sum, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()));
      trace<Checked>(TraceEvent::Kind::delivered, wire, 3, d.target, v);
      break;
    }
    case DestKind::none: break;
    case DestKind::delay: {
      // written now, delivered at the start of the next tick (the last write wins)
      const std::uint32_t slot = d.target;
      if (h_.pend_flag[slot] == 0) {
        h_.pend_flag[slot] = 1;
        h_.pend_list[x_.pend_count_++] = slot;
      }
      h_.pend_val[slot] = v;
      break;
    }
  }
}

template <bool Checked>
[[gnu::always_inline]] inline void Runtime::emit(std::uint32_t out, Value v) noexcept {
  const OutInfo& o = h_.outs[out];
  if (o.extra == 0) [[likely]] {  // one destination (or none), no inhibitor, no bus
    if constexpr (Checked) {
      if (!pass_wire_fault(out, v)) return;
    }
    deliver<Checked>(o.first, v, o.wire);
    return;
  }
  const OutSide* side = (o.extra & OutInfo::kSide) != 0 ? &h_.out_side[out] : nullptr;
  if (side != nullptr) {
    for (std::uint32_t i = side->inh_begin; i < side->inh_end; ++i) {
      if (now_ < h_.inh_until[h_.inh_list[i]]) {
        ++rep_.counters.inhibited;
        trace<Checked>(TraceEvent::Kind::inhibited, o.wire, 2, h_.inh_list[i], v);
        return;
      }
    }
  }
  if constexpr (Checked) {
    if (!pass_wire_fault(out, v)) return;
  }
  propagate<Checked>(o, side, v);
}

// What a message on a source reaches once past its inhibitors (and its wire's fault).
template <bool Checked>
[[gnu::always_inline]] inline void Runtime::propagate(const OutInfo& o, const OutSide* side,
                                                      Value v) noexcept {
  deliver<Checked>(o.first, v, o.wire);
  for (std::uint32_t i = o.more_begin; i < o.more_end; ++i)
    deliver<Checked>(h_.dests[i], v, o.wire);
  if (side == nullptr) return;
  for (std::uint32_t i = side->tx_begin; i < side->tx_end; ++i) {
    const TxInfo& t = c_.txs[i];
    if (x_.tx_count_ >= x_.tx_.size()) {
      ++rep_.counters.tx_overflow;
      continue;
    }
    x_.tx_[x_.tx_count_++] = BusMessage{t.port, v, t.src, t.dst};
    ++rep_.counters.transmitted;
    trace<Checked>(TraceEvent::Kind::transmitted, o.wire, 4, t.dst, v);
  }
}

// --- wire faults ----------------------------------------------------------------------

namespace {
// splitmix64: a small, fast, well-mixed stream; the same seed gives the same noise.
std::uint64_t next_random(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}
Value saturate(std::int32_t v) noexcept {
  return static_cast<Value>(std::clamp<std::int32_t>(v, std::numeric_limits<Value>::min(),
                                                     std::numeric_limits<Value>::max()));
}
}  // namespace

// False when the message goes no further now (cut, stuck, held by a delay); noise changes v.
[[gnu::noinline]] bool Runtime::pass_wire_fault(std::uint32_t out, Value& v) noexcept {
  for (std::uint32_t i = 0; i < x_.wire_fault_count_; ++i) {
    WireFaultSlot& f = x_.wire_faults_[i];
    if (f.out != out) continue;
    switch (f.fault.kind) {
      case WireFaultKind::cut:
      case WireFaultKind::stuck: return false;
      case WireFaultKind::noise: {
        const auto span = static_cast<std::uint64_t>(2 * std::int64_t{f.fault.value} + 1);
        const auto offset = static_cast<std::int32_t>(next_random(f.rng) % span) - f.fault.value;
        v = saturate(std::int32_t{v} + offset);
        return true;
      }
      case WireFaultKind::delay: {
        const std::uint32_t due = tick_ + f.fault.delay_ticks;
        const std::size_t at = due % WireFaultSlot::kRing;
        f.held_value[at] = v;  // the last message of a tick wins, as on a delayed wire
        f.held_tick[at] = due;
        return false;
      }
    }
  }
  return true;
}

// At the start of a tick: what stuck wires carry and what delays release.
void Runtime::inject_wire_faults() noexcept {
  for (std::uint32_t i = 0; i < x_.wire_fault_count_; ++i) {
    WireFaultSlot& f = x_.wire_faults_[i];
    const OutInfo& o = h_.outs[f.out];
    const OutSide* side = (o.extra & OutInfo::kSide) != 0 ? &h_.out_side[f.out] : nullptr;
    if (f.fault.kind == WireFaultKind::stuck) {
      propagate<true>(o, side, f.fault.value);
    } else if (f.fault.kind == WireFaultKind::delay) {
      const std::size_t at = tick_ % WireFaultSlot::kRing;
      if (f.held_tick[at] != tick_) continue;
      f.held_tick[at] = 0;
      propagate<true>(o, side, f.held_value[at]);
    }
  }
}

// --- nodes ----------------------------------------------------------------------------

// Whether a rule other than a plain `received` one fires now (api_ is set for the AFSM).
// (a rule's input or timer index is below the type's count: AfsmType::whenever checks it)
inline bool Runtime::fires(const RuleRt& r, const NodeRt& af) const noexcept {
  bool fire = false;
  switch (r.kind) {
    case When::Kind::always: fire = true; break;
    case When::Kind::received: fire = h_.regs[af.reg_base + r.arg].tick == tick_; break;
    case When::Kind::any_received: fire = api_.any_received(); break;
    case When::Kind::timer: fire = h_.timers[af.timer_base + r.arg].fired == tick_; break;
    case When::Kind::start: fire = api_.first_run(); break;
    case When::Kind::activated: fire = api_.activated(); break;
  }
  return fire && (r.state < 0 || h_.afsm[af.index].state == r.state);
}

template <bool Checked>
[[gnu::always_inline]] inline void Runtime::run_afsm(const NodeRt& af) noexcept {
  if (af.gate_mode != 0 && (af.gate_mode == 2 || h_.gate_active[af.gate] == 0)) return;
  const TypeRt& ty = *af.ty;
  Api& api = api_;  // the context's arrays and the time were set by tick()
  api.at_ = &af;    // (first_run() and activated() read the AFSM's record when asked)
  api.shape_ = &ty;
  api.out_mask_ = 0;
  ++rep_.counters.runs;

  for (const RuleRt& r : ty.rules) {
    if (r.plain) [[likely]] {
      if (h_.regs[af.reg_base + r.arg].tick != tick_) continue;
    } else if (!fires(r, af)) {
      continue;
    }
    r.call(r.fn, api);
  }
  h_.afsm[af.index].started = 1;
  if (api.fault_) [[unlikely]] {
    api.fault_ = false;  // (the flag is clear at the start of every run)
    ++rep_.counters.faults;
    if (!rep_.first_fault.valid()) rep_.first_fault = AfsmId{af.index};
  }
  std::uint64_t mask = api.out_mask_;
  while (mask != 0) {
    const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
    mask &= mask - 1;
    emit<Checked>(af.out_base + i, api.out_val_[i]);
  }
}

void Runtime::eval_gate(std::uint32_t g) noexcept {
  const GateRt& gr = c_.gates[g];
  const std::int32_t ra = std::clamp(h_.gate_accum[g], gr.lo, gr.hi);
  h_.gate_accum[g] = 0;
  const std::int64_t level64 = std::int64_t{ra} + gr.constant;
  const auto level = static_cast<std::int32_t>(std::clamp<std::int64_t>(
      level64, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()));
  x_.gate_level_[g] = level;
  const bool above = level >= gr.threshold;
  if (above) x_.gate_last_above_[g] = now_;
  const bool act = above || now_ < x_.gate_last_above_[g] + gr.continuance;
  const bool was = h_.gate_active[g] != 0;
  h_.gate_active[g] = act ? 1 : 0;
  if (act && !was) {
    h_.gate_rise[g] = tick_;
    for (std::uint32_t i = gr.members_begin; i < gr.members_end; ++i)
      wake(c_.afsms[c_.gate_members[i]].rank);
  }
}

// --- the tick -------------------------------------------------------------------------

// Large networks: the injections at the start of a tick reach units spread over the whole
// network, each through a chain of dependent loads (sensor -> source -> destination ->
// register); touching the links of later inputs ahead, one step further for each, lets
// their cache misses overlap.
void Runtime::prefetch_dest(const Dest& d) const noexcept {
  if (d.reg != kNone) __builtin_prefetch(&h_.regs[d.reg], 1);
  if (d.wake != kNone) __builtin_prefetch(&h_.wake[d.wake >> 6], 1);
  switch (d.kind) {
    case DestKind::sup: __builtin_prefetch(&h_.sup_until[d.target], 1); break;
    case DestKind::inh: __builtin_prefetch(&h_.inh_until[d.target], 1); break;
    case DestKind::delay: __builtin_prefetch(&h_.pend_val[d.target], 1); break;
    case DestKind::reg:
    case DestKind::gate:
    case DestKind::none: break;
  }
}

void Runtime::prefetch_pending(std::uint32_t i, std::uint32_t n) noexcept {
  if (i + kPrefetchFar < n) {
    const std::uint32_t slot = h_.pend_list[i + kPrefetchFar];
    __builtin_prefetch(&c_.delay_dests[slot]);
    __builtin_prefetch(&h_.pend_val[slot], 1);
    __builtin_prefetch(&h_.pend_flag[slot], 1);
  }
  if (i + kPrefetchNear < n) prefetch_dest(c_.delay_dests[h_.pend_list[i + kPrefetchNear]]);
}

void Runtime::prefetch_sensor(std::span<const SensorInput> in, std::size_t i) noexcept {
  auto source = [&](std::size_t k) {
    const std::uint32_t s = in[k].sensor.index;
    return s < c_.sensor_out.size() ? c_.sensor_out[s] : kNone;
  };
  const std::size_t n = in.size();
  if (i + 3 * kPrefetchStep < n && in[i + 3 * kPrefetchStep].sensor.index < c_.sensor_out.size())
    __builtin_prefetch(&c_.sensor_out[in[i + 3 * kPrefetchStep].sensor.index]);
  if (i + 2 * kPrefetchStep < n) {
    const std::uint32_t o = source(i + 2 * kPrefetchStep);
    if (o != kNone) __builtin_prefetch(&h_.outs[o]);
  }
  if (i + kPrefetchStep < n) {
    const std::uint32_t o = source(i + kPrefetchStep);
    if (o != kNone && h_.outs[o].more_begin < h_.outs[o].more_end)
      __builtin_prefetch(&h_.dests[h_.outs[o].more_begin]);
  }
  if (i + 1 < n) {
    const std::uint32_t o = source(i + 1);
    if (o != kNone) {
      prefetch_dest(h_.outs[o].first);
      for (std::uint32_t k = h_.outs[o].more_begin; k < h_.outs[o].more_end; ++k)
        prefetch_dest(h_.dests[k]);
    }
  }
}

template <bool Checked>
void Runtime::run_prefetching(std::uint64_t* wake_words) noexcept {
  // Large networks: the same pass with two look-ahead
  // cursors over the wake bits prefetch the nodes that will run next (far ahead: the node
  // record; nearer: the AFSM's static record, registers, state and outputs), so that the
  // cache misses of independent units overlap instead of adding up.
  // The cursors advance by rank: one step each time the run reaches a rank that the near
  // cursor had yielded, so they stay a fixed number of pre-woken nodes ahead.
  Cursor far{wake_words, c_.n_words}, near{wake_words, c_.n_words};
  const NodeRt* nodes = h_.nodes;
  std::uint32_t ring[kPrefetchNear];
  std::uint32_t ring_head = 0, ring_size = 0;
  auto advance = [&] {
    const std::uint32_t rf = far.next();
    if (rf != kNone) __builtin_prefetch(&nodes[rf]);
    const std::uint32_t r = near.next();
    if (r == kNone) return;
    ring[(ring_head + ring_size++) % kPrefetchNear] = r;
    const NodeRt& n = nodes[r];
    if (n.kind != 0) return;
    // the rest of a chain usually sits at the next ranks: take a few lines of each array
    prefetch_lines(&nodes[r], 5);
    prefetch_lines(&h_.afsm[n.index], 1);
    prefetch_lines(&h_.regs[n.reg_base], 2);
    if (n.var_base < x_.vars_.size()) prefetch_lines(&h_.vars[n.var_base], 1);
    if (n.timer_base < x_.timers_.size()) prefetch_lines(&h_.timers[n.timer_base], 1);
    if (n.out_base < c_.outs.size()) prefetch_lines(&h_.outs[n.out_base], 4);
    if (n.inh != kNone) prefetch_lines(&h_.out_side[n.out_base], 2);
    if (n.dest_begin < c_.dests.size()) prefetch_lines(&h_.dests[n.dest_begin], 2);
    if (n.inh != kNone) {
      prefetch_lines(&h_.inh_until[n.inh], 1);
      prefetch_lines(&h_.inh_period[n.inh], 1);
    }
    if (n.sup != kNone) {
      prefetch_lines(&h_.sup_until[n.sup], 1);
      prefetch_lines(&h_.sup_period[n.sup], 1);
    }
    if (n.slot != kNone) {
      prefetch_lines(&h_.pend_flag[n.slot], 1);
      prefetch_lines(&h_.pend_val[n.slot], 1);
    }
  };
  for (int i = 0; i < kPrefetchFar - kPrefetchNear; ++i) {
    const std::uint32_t rf = far.next();
    if (rf != kNone) __builtin_prefetch(&nodes[rf]);
  }
  for (int i = 0; i < kPrefetchNear; ++i) advance();
  for (std::uint32_t w = 0; w < c_.n_words; ++w) {
    std::uint64_t bits = 0;
    while ((bits = wake_words[w]) != 0) {
      const auto b = static_cast<std::uint32_t>(std::countr_zero(bits));
      wake_words[w] = bits & (bits - 1);
      const std::uint32_t rank = (w << 6) | b;
      while (ring_size > 0 && ring[ring_head] <= rank) {
        ring_head = (ring_head + 1) % kPrefetchNear;
        --ring_size;
        advance();
      }
      const NodeRt& n = nodes[rank];
      if (n.kind == 0)
        run_afsm<Checked>(n);
      else
        eval_gate(n.index);
    }
  }
}

template <bool Checked>
void Runtime::inject_sensors(std::span<const SensorInput> in) noexcept {
  const bool prefetch = c_.prefetch;
  const std::uint32_t* sensor_out = c_.sensor_out.data();
  const std::size_t n_sensors = c_.sensor_out.size();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (prefetch) prefetch_sensor(in, i);
    const SensorInput& s = in[i];
    const std::uint32_t out = s.sensor.index < n_sensors ? sensor_out[s.sensor.index] : kNone;
    if (out == kNone) {
      ++rep_.counters.ignored_sensors;
      continue;
    }
    emit<Checked>(out, s.value);
  }
}

template <bool Checked>
void Runtime::run_nodes(std::uint64_t* wake_words) noexcept {
  if (c_.prefetch) {
    run_prefetching<Checked>(wake_words);
    return;
  }
  for (std::uint32_t w = 0; w < c_.n_words; ++w) {
    std::uint64_t bits = 0;
    while ((bits = wake_words[w]) != 0) {
      const auto b = static_cast<std::uint32_t>(std::countr_zero(bits));
      wake_words[w] = bits & (bits - 1);
      const NodeRt& n = h_.nodes[(w << 6) | b];
      if (n.kind == 0)
        run_afsm<Checked>(n);
      else
        eval_gate(n.index);
    }
  }
}

StepReport Runtime::tick(Duration dt, const StepInputs& in) noexcept {
  const std::int64_t step = std::max<std::int64_t>(0, dt.count());
  const std::int64_t before = x_.now_;
  x_.now_ += step;
  ++x_.tick_;
  now_ = x_.now_;
  tick_ = x_.tick_;
  x_.tx_count_ = 0;
  tracing_ = !x_.trace_.empty();
  const bool faulted = x_.wire_fault_count_ != 0;
  const bool checked = faulted || tracing_;
  api_.regs_ = h_.regs;
  api_.afsms_ = h_.afsm;
  api_.vars_ = h_.vars;
  api_.params_ = h_.params;
  api_.timers_ = h_.timers;
  api_.gate_rise_ = h_.gate_rise;
  api_.rt_ = this;
  api_.now_ = now_;
  api_.tick_ = tick_;

  // 1. messages on delayed wires written during the previous tick
  const std::uint32_t npend = x_.pend_count_;
  x_.pend_count_ = 0;
  for (std::uint32_t i = 0; i < npend; ++i) {
    if (c_.prefetch) prefetch_pending(i, npend);
    const std::uint32_t slot = h_.pend_list[i];
    h_.pend_flag[slot] = 0;
    const Value v = h_.pend_val[slot];
    h_.pend_val[slot] = 0;
    deliver<true>(c_.delay_dests[slot], v, c_.delay_wire[slot]);
  }

  // 1b. what faulted wires carry now (stuck values, delayed messages)
  if (faulted) [[unlikely]]
    inject_wire_faults();

  // 2. bus messages
  for (const BusMessage& m : in.bus) {
    const bool for_us =
        m.dst == kBroadcast || (m.dst < c_.local_host.size() && c_.local_host[m.dst] != 0);
    if (m.port >= c_.port_dest_begin.size() || !for_us ||
        c_.port_dest_begin[m.port] == c_.port_dest_end[m.port]) {
      ++rep_.counters.ignored_bus;
      continue;
    }
    ++rep_.counters.received_bus;
    trace<true>(TraceEvent::Kind::received, c_.port_wire[m.port], 4, m.src, m.value);
    for (std::uint32_t i = c_.port_dest_begin[m.port]; i < c_.port_dest_end[m.port]; ++i)
      deliver<true>(c_.port_dests[i], m.value, c_.port_wire[m.port]);
  }

  // 3. sensors
  if (checked) [[unlikely]]
    inject_sensors<true>(in.sensors);
  else
    inject_sensors<false>(in.sensors);

  // 4. timers
  expire_timers(before);

  // 5. who runs: woken above, plus every-tick AFSMs and dynamic gates (all on tick 1)
  std::uint64_t* wake_words = h_.wake;
  const std::uint64_t* always = (tick_ == 1 ? c_.all_afsms : c_.continuous).data();
  for (std::uint32_t w = 0; w < c_.n_words; ++w) wake_words[w] |= always[w];

  // 6. run in rank order; runs only wake higher ranks, so one pass suffices
  if (checked) [[unlikely]]
    run_nodes<true>(wake_words);
  else
    run_nodes<false>(wake_words);

  Counters& t = x_.totals_;
  const Counters& r = rep_.counters;
  t.runs += r.runs;
  t.messages += r.messages;
  t.suppressed += r.suppressed;
  t.inhibited += r.inhibited;
  t.transmitted += r.transmitted;
  t.received_bus += r.received_bus;
  t.ignored_bus += r.ignored_bus;
  t.ignored_sensors += r.ignored_sensors;
  t.tx_overflow += r.tx_overflow;
  t.faults += r.faults;
  return rep_;
}

}  // namespace detail

// --- Network / Context ------------------------------------------------------------------

StepReport Network::step(Context& ctx, Duration dt, const StepInputs& in) const noexcept {
  if (!impl_ || ctx.network_serial_ != impl_->serial) {
    StepReport r{};
    r.counters.faults = 1;
    return r;
  }
  detail::Runtime rt(*impl_, ctx);
  return rt.tick(dt, in);
}

Context Network::make_context(const ContextOptions& opts) const {
  if (!impl_) throw std::logic_error("make_context on an empty Network");
  const detail::Compiled& c = *impl_;
  Context x;
  x.network_serial_ = c.serial;
  x.regs_.assign(c.n_regs, detail::RegSlot{});
  x.afsm_.assign(c.afsms.size(), detail::AfsmSlot{});
  x.vars_ = c.var_init;
  x.timers_.assign(c.n_timers, detail::TimerSlot{});
  for (std::uint32_t t = 0; t < c.n_timers; ++t) x.timers_[t].wake_rank = c.timer_rank[t];
  x.wheel_.assign(c.n_timers == 0 ? 0 : detail::Runtime::kWheelSize, detail::kNone);
  x.sup_until_.assign(c.n_sups, detail::kLongAgo);
  x.inh_until_.assign(c.n_inhs, detail::kLongAgo);
  const std::size_t ng = c.gates.size();
  x.gate_accum_.assign(ng, 0);
  x.gate_level_.assign(ng, 0);
  x.gate_active_.assign(ng, 0);
  x.gate_rise_.assign(ng, 0);
  x.gate_last_above_.assign(ng, detail::kLongAgo);
  for (std::size_t g = 0; g < ng; ++g) {
    const detail::GateRt& gr = c.gates[g];
    x.gate_level_[g] = std::clamp(0, gr.lo, gr.hi) + gr.constant;
    if (!gr.dynamic && gr.static_active) {
      x.gate_active_[g] = 1;
      x.gate_rise_[g] = 1;
    }
  }
  x.wake_.assign(c.n_words, 0);
  x.pend_val_.assign(c.delay_dests.size(), 0);
  x.pend_flag_.assign(c.delay_dests.size(), 0);
  x.pend_list_.assign(c.delay_dests.size(), 0);
  x.pend_count_ = 0;
  x.tx_.assign(c.tx_capacity, BusMessage{});
  x.tx_count_ = 0;
  x.trace_.assign(opts.trace_capacity, TraceEvent{});
  x.wire_faults_.assign(kMaxWireFaults, detail::WireFaultSlot{});
  x.wire_fault_count_ = 0;
  return x;
}

Network::WireFaultResult Network::set_wire_fault(Context& ctx, WireId wire,
                                                 const WireFault& fault) const noexcept {
  if (!impl_ || ctx.network_serial_ != impl_->serial || wire.index >= impl_->out_of_wire.size())
    return WireFaultResult::invalid;
  const bool value_ok = (fault.kind == WireFaultKind::cut || fault.kind == WireFaultKind::stuck) ||
                        (fault.kind == WireFaultKind::noise && fault.value > 0) ||
                        (fault.kind == WireFaultKind::delay && fault.delay_ticks >= 1 &&
                         fault.delay_ticks <= kMaxWireDelayTicks);
  if (!value_ok) return WireFaultResult::invalid;
  const std::uint32_t out = impl_->out_of_wire[wire.index];
  if (out == detail::kNone) return WireFaultResult::not_local;
  std::uint32_t i = 0;
  while (i < ctx.wire_fault_count_ && ctx.wire_faults_[i].wire != wire.index) ++i;
  if (i == ctx.wire_fault_count_) {
    if (i >= ctx.wire_faults_.size()) return WireFaultResult::full;
    ++ctx.wire_fault_count_;
  }
  detail::WireFaultSlot& slot = ctx.wire_faults_[i];
  slot.wire = wire.index;
  slot.out = out;
  slot.fault = fault;
  slot.rng = fault.seed;
  slot.held_value.fill(0);
  slot.held_tick.fill(0);
  return WireFaultResult::applied;
}

bool Network::clear_wire_fault(Context& ctx, WireId wire) const noexcept {
  if (!impl_ || ctx.network_serial_ != impl_->serial) return false;
  for (std::uint32_t i = 0; i < ctx.wire_fault_count_; ++i) {
    if (ctx.wire_faults_[i].wire != wire.index) continue;
    // keep the others in the order they were set (the order stuck values are injected in)
    for (std::uint32_t j = i + 1; j < ctx.wire_fault_count_; ++j)
      ctx.wire_faults_[j - 1] = ctx.wire_faults_[j];
    ctx.wire_faults_[--ctx.wire_fault_count_] = detail::WireFaultSlot{};
    return true;
  }
  return false;
}

bool Network::bus_port_faulted(const Context& ctx, BusPortId p) const noexcept {
  if (!impl_ || ctx.network_serial_ != impl_->serial || p >= impl_->port_wire.size()) return false;
  const std::uint32_t wire = impl_->port_wire[p];
  for (std::uint32_t i = 0; i < ctx.wire_fault_count_; ++i)
    if (ctx.wire_faults_[i].wire == wire) return true;
  return false;
}

std::vector<TraceEvent> Context::trace() const {
  std::vector<TraceEvent> out;
  if (trace_.empty()) return out;
  const std::size_t n = std::min<std::uint64_t>(trace_total_, trace_.size());
  out.reserve(n);
  const std::size_t start = (trace_head_ + trace_.size() - n) % trace_.size();
  for (std::size_t i = 0; i < n; ++i) out.push_back(trace_[(start + i) % trace_.size()]);
  return out;
}

bool Context::operator==(const Context& o) const {
  auto prefix_eq = [](const auto& a, const auto& b, std::size_t n) {
    return std::equal(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(n), b.begin());
  };
  return now_ == o.now_ && tick_ == o.tick_ && regs_ == o.regs_ && afsm_ == o.afsm_ &&
         vars_ == o.vars_ && timers_ == o.timers_ && sup_until_ == o.sup_until_ &&
         inh_until_ == o.inh_until_ && gate_accum_ == o.gate_accum_ &&
         gate_level_ == o.gate_level_ && gate_active_ == o.gate_active_ &&
         gate_rise_ == o.gate_rise_ && gate_last_above_ == o.gate_last_above_ && wake_ == o.wake_ &&
         pend_val_ == o.pend_val_ && pend_flag_ == o.pend_flag_ && pend_count_ == o.pend_count_ &&
         prefix_eq(pend_list_, o.pend_list_, pend_count_) && tx_count_ == o.tx_count_ &&
         tx_.size() == o.tx_.size() && prefix_eq(tx_, o.tx_, tx_count_) && totals_ == o.totals_ &&
         wire_fault_count_ == o.wire_fault_count_ &&
         prefix_eq(wire_faults_, o.wire_faults_, wire_fault_count_);
}

}  // namespace hannibal::behavior
