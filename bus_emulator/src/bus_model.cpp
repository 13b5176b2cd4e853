#include "hannibal/bus_emulator/bus_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "hannibal/bus_emulator/rng.hpp"
#include "latency_histogram.hpp"

namespace hannibal::bus {

namespace {

constexpr Nanos kNever = std::numeric_limits<Nanos>::max();
constexpr Nanos kMinStart = std::numeric_limits<Nanos>::min();

// Growable ring buffer: FIFO with random access from the front, no allocation once its
// capacity has been reached.
template <class T>
class Ring {
 public:
  bool empty() const noexcept { return size_ == 0; }
  std::size_t size() const noexcept { return size_; }
  T& front() noexcept { return buf_[head_]; }
  const T& front() const noexcept { return buf_[head_]; }
  const T& back() const noexcept { return buf_[(head_ + size_ - 1) & mask_]; }
  const T& operator[](std::size_t i) const noexcept { return buf_[(head_ + i) & mask_]; }
  void push_back(const T& v) {
    if (size_ == buf_.size()) grow(buf_.empty() ? 16 : buf_.size() * 2);
    buf_[(head_ + size_) & mask_] = v;
    ++size_;
  }
  void pop_front() noexcept {
    head_ = (head_ + 1) & mask_;
    --size_;
  }
  void reserve(std::size_t n) {
    std::size_t cap = buf_.empty() ? 16 : buf_.size();
    while (cap < n) cap *= 2;
    if (cap > buf_.size()) grow(cap);
  }

 private:
  void grow(std::size_t cap) {
    std::vector<T> nb(cap);
    for (std::size_t i = 0; i < size_; ++i) nb[i] = (*this)[i];
    buf_.swap(nb);
    head_ = 0;
    mask_ = cap - 1;
  }
  std::vector<T> buf_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::size_t mask_ = 0;
};

struct Queued {
  Nanos t_queued = 0;
  Nanos ready = 0;  // earliest start: max(t_queued, now at submission)
  std::uint64_t frame = 0;
  Message msg;
  std::uint8_t attempts = 0;  // arbitration rounds lost so far
};

struct Busy {
  Nanos start = 0;
  Nanos end = 0;
  Nanos cum_end = 0;  // bus time of all frames up to and including this one
};

// Bus time of past frames, for the sliding duty window (whole bus, or one node).
struct History {
  Ring<Busy> ring;
  Nanos cum = 0;

  void add(Nanos start, Nanos end) {
    cum += end - start;
    ring.push_back(Busy{start, end, cum});
  }
  // Frames ending at or before `t` can no longer fall inside a future window.
  void prune(Nanos t) noexcept {
    while (!ring.empty() && ring.front().end <= t) ring.pop_front();
  }
  // Bus time in [x, inf).
  Nanos busy_after(Nanos x) const noexcept {
    if (ring.empty() || ring.back().end <= x) return 0;
    std::size_t lo = 0;
    std::size_t hi = ring.size() - 1;  // ring[hi].end > x
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (ring[mid].end > x)
        hi = mid;
      else
        lo = mid + 1;
    }
    const Busy& b = ring[lo];
    return (ring.back().cum_end - b.cum_end) + (b.end - std::max(b.start, x));
  }
  // Earliest start s (given s >= the end of every recorded frame) at which a frame of
  // length d keeps the window [s + d - window, s + d] within `budget`; kMinStart if any.
  // Only windows ending at a frame's end need checking: the busy share of a sliding
  // window grows only while a frame is on the bus.
  Nanos threshold(Nanos budget, Nanos d, Nanos window) const noexcept {
    if (ring.empty()) return kMinStart;
    const Nanos left = budget - d;  // busy time the history may have inside the window
    const Nanos last_cum = ring.back().cum_end;
    auto busy_from = [&](std::size_t i) {
      return last_cum - ring[i].cum_end + (ring[i].end - ring[i].start);
    };
    if (busy_from(0) <= left) return kMinStart;
    std::size_t lo = 0;            // busy_from(lo) > left
    std::size_t hi = ring.size();  // busy_from(hi) <= left (or past the end)
    while (hi - lo > 1) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (busy_from(mid) > left)
        lo = mid;
      else
        hi = mid;
    }
    const Nanos after = last_cum - ring[lo].cum_end;  // <= left
    const Nanos left_edge = ring[lo].end - (left - after);
    return left_edge + window - d;
  }
};

struct Pending {
  Nanos t = 0;
  std::uint64_t seq = 0;
  Delivery d;
};
struct PendingLater {
  bool operator()(const Pending& a, const Pending& b) const noexcept {
    return a.t != b.t ? a.t > b.t : a.seq > b.seq;
  }
};

struct Inbound {
  Nanos t_queued = 0;
  std::uint64_t frame = 0;
  NodeId src = 0;
  Message msg;
};
struct InboundLater {
  bool operator()(const Inbound& a, const Inbound& b) const noexcept {
    return a.t_queued != b.t_queued ? a.t_queued > b.t_queued : a.frame > b.frame;
  }
};

struct SecondBusy {
  Nanos total = 0;
  std::array<Nanos, kNodeCount> node{};
};

std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) noexcept {
  std::uint64_t s = seed ^ (stream * 0xD1B54A32D192ED03ULL);
  return splitmix64(s);
}

std::string knob_error(const char* knob, double v, const char* range) {
  std::ostringstream os;
  os << "bus." << knob << " = " << v << ": expected " << range;
  return os.str();
}

bool in_range(double v, double lo, double hi) noexcept {
  return v >= lo && v <= hi;
}

}  // namespace

struct BusModel::Impl {
  scenario::BusConfig cfg;
  Options opt;

  // Derived from cfg.
  Nanos frame_ns = 0;
  Nanos nack_ns = 0;
  bool duty_on = false;
  Nanos window_ns = 0;
  Nanos budget_ns = 0;
  Nanos node_budget_ns = 0;  // bus guardian: one node's share of budget_ns
  bool guardian_on = false;
  Nanos latency_ns = 0;
  Nanos jitter_ns = 0;
  std::size_t queue_limit = 0;

  std::array<bool, kNodeCount> present{};
  std::array<bool, kNodeCount> part{};
  std::array<Ring<Queued>, kNodeCount> queues;

  History hist;  // the bus's frames that may still fall inside a future duty window
  std::array<History, kNodeCount> node_hist;  // the same per sender (bus guardian)
  Nanos now = 0;
  Nanos free_at = 0;
  bool any_frame = false;
  Nanos last_start = 0;
  Nanos last_end = 0;
  NodeId last_src = 0;
  std::uint16_t last_wire = 0;

  std::vector<Inbound> inbox;  // min-heap on (t_queued, frame): queued in the future
  std::array<std::size_t, kNodeCount> inbox_count{};
  std::vector<Pending> pending;  // min-heap on (t, seq)
  std::vector<Delivery> out;
  std::vector<FrameRecord> trace;

  Xoshiro256 rng_loss, rng_burst, rng_corrupt, rng_dup, rng_jitter;
  bool ge_bad = false;
  std::uint64_t next_frame = 0;
  std::uint64_t next_seq = 0;

  Stats st;  // counters; derived fields are filled into `cache` by stats()
  Nanos busy_total = 0;
  std::array<Nanos, kNodeCount> node_busy{};
  std::array<Nanos, model::kMessageClassCount> class_busy{};
  std::vector<SecondBusy> seconds;
  double max_window_duty = 0.0;
  detail::LatencyHistogram lat, dlat;
  Stats cache;

  Impl(const scenario::BusConfig& c, Options o)
      : cfg(c),
        opt(o),
        rng_loss(stream_seed(o.seed, 1)),
        rng_burst(stream_seed(o.seed, 2)),
        rng_corrupt(stream_seed(o.seed, 3)),
        rng_dup(stream_seed(o.seed, 4)),
        rng_jitter(stream_seed(o.seed, 5)) {
    present.fill(true);
    derive();
    apply_partition();
    for (auto& q : queues) q.reserve(std::min<std::size_t>(queue_limit, 256));
    hist.ring.reserve(256);
    for (auto& h : node_hist) h.ring.reserve(64);
    pending.reserve(1024);
    inbox.reserve(256);
    out.reserve(1024);
    seconds.reserve(1024);
    cache.per_second.reserve(1024);
    if (opt.trace) trace.reserve(opt.trace_reserve);
  }

  void derive() {
    frame_ns = bits_to_nanos(kFrameBits, cfg.bitrate_bps);
    nack_ns = bits_to_nanos(kNackFrameBits, cfg.bitrate_bps);
    duty_on = cfg.duty_cap < 1.0;
    window_ns = std::max<Nanos>(1, std::llround(cfg.duty_window_ms * 1e6));
    budget_ns = window_ns;
    if (duty_on) {
      budget_ns = static_cast<Nanos>(std::floor(cfg.duty_cap * static_cast<double>(window_ns)));
      if (budget_ns < frame_ns) {
        // One frame would not fit in one window: widen the window so that it does (for a
        // vanishing cap, up to the end of the clock: one frame, then the bus stays closed).
        const double wide = std::ceil(static_cast<double>(frame_ns) / cfg.duty_cap);
        window_ns = wide < static_cast<double>(kMaxTimeNs) ? static_cast<Nanos>(wide) : kMaxTimeNs;
        budget_ns =
            std::max(frame_ns,
                     static_cast<Nanos>(std::floor(cfg.duty_cap * static_cast<double>(window_ns))));
      }
    }
    guardian_on = duty_on && cfg.node_duty_share > 0.0 && cfg.node_duty_share < 1.0;
    node_budget_ns = std::max(
        frame_ns,
        static_cast<Nanos>(std::floor(cfg.node_duty_share * static_cast<double>(budget_ns))));
    latency_ns = std::llround(cfg.latency_ms * 1e6);
    jitter_ns = std::llround(cfg.jitter_ms * 1e6);
    queue_limit = static_cast<std::size_t>(cfg.queue_limit);
    if (cfg.burst.p_enter <= 0.0) ge_bad = false;
  }

  void apply_partition() {
    std::array<bool, kNodeCount> cut{};
    for (const auto& name : cfg.partition) {
      if (auto n = node_from_name(name); n && is_node(*n)) cut[*n] = true;
    }
    for (int i = 0; i < kNodeCount; ++i)
      set_partitioned(static_cast<NodeId>(i), cut[static_cast<std::size_t>(i)]);
  }

  void set_partitioned(NodeId n, bool cut) {
    part[n] = cut;
    if (cut) flush(n, FrameStatus::partitioned);
  }

  void record(const FrameRecord& r) {
    if (!opt.trace) return;
    if (trace.size() >= opt.max_trace_records) {
      ++st.trace_truncated;
      return;
    }
    trace.push_back(r);
  }

  void count_drop(NodeId n, FrameStatus s) {
    auto& ns = st.nodes[n];
    switch (s) {
      case FrameStatus::partitioned:
        ++st.dropped_partition;
        ++ns.dropped_partition;
        break;
      case FrameStatus::sender_absent:
        ++st.dropped_absent;
        ++ns.dropped_absent;
        break;
      default:
        ++st.dropped_queue;
        ++ns.dropped_queue;
        break;
    }
  }

  void flush(NodeId n, FrameStatus s) {
    auto& q = queues[n];
    while (!q.empty()) {
      const Queued& f = q.front();
      FrameRecord r;
      r.frame = f.frame;
      r.t_queued = f.t_queued;
      r.src = n;
      r.dst = f.msg.dst;
      r.wire = f.msg.wire;
      r.value = f.msg.value;
      r.status = s;
      r.attempts = f.attempts;
      record(r);
      count_drop(n, s);
      q.pop_front();
    }
  }

  void reject(NodeId src, Nanos tq, const Message& m) {
    FrameRecord r;
    r.frame = next_frame++;
    r.t_queued = tq;
    r.src = src;
    r.dst = m.dst;
    r.wire = m.wire;
    r.value = m.value;
    r.status = FrameStatus::rejected;
    ++st.submitted;
    ++st.rejected;
    if (is_node(src)) ++st.nodes[src].rejected;
    record(r);
  }

  void submit_one(NodeId src, Nanos tq, const Message& m) {
    tq = std::max<Nanos>(tq, 0);
    // A time past the end of the clock can never come (and would overflow what is added to it).
    if (tq > kMaxTimeNs) {
      reject(src, kNoTime, m);
      return;
    }
    if (!is_node(src) || !is_destination(m.dst) || m.dst == src || m.wire > kMaxWireId) {
      reject(src, tq, m);
      return;
    }
    ++st.submitted;
    ++st.nodes[src].submitted;
    ++cls(m.wire).submitted;
    const std::uint64_t frame = next_frame++;
    if (tq <= now) {
      admit(src, tq, frame, m);
      return;
    }
    // Queued in the future: admitted (queue limit, presence, partition) when the bus
    // reaches tq, so the outcome does not depend on when the caller handed it over.
    if (inbox_count[src] >= queue_limit) {
      drop(src, tq, frame, m, FrameStatus::dropped_queue);
      return;
    }
    ++inbox_count[src];
    inbox.push_back(Inbound{tq, frame, src, m});
    std::push_heap(inbox.begin(), inbox.end(), InboundLater{});
  }

  void drop(NodeId src, Nanos tq, std::uint64_t frame, const Message& m, FrameStatus why) {
    FrameRecord r;
    r.frame = frame;
    r.t_queued = tq;
    r.src = src;
    r.dst = m.dst;
    r.wire = m.wire;
    r.value = m.value;
    r.status = why;
    record(r);
    count_drop(src, why);
    ++cls(m.wire).dropped;
  }

  // The message enters src's transmit queue at max(tq, now).
  void admit(NodeId src, Nanos tq, std::uint64_t frame, const Message& m) {
    if (!present[src]) return drop(src, tq, frame, m, FrameStatus::sender_absent);
    if (part[src]) return drop(src, tq, frame, m, FrameStatus::partitioned);
    if (queues[src].size() >= queue_limit)
      return drop(src, tq, frame, m, FrameStatus::dropped_queue);
    Nanos ready = tq;
    if (tq < now) {
      ++st.late_submissions;
      ready = now;
    }
    queues[src].push_back(Queued{tq, ready, frame, m, 0});
    auto& ns = st.nodes[src];
    ns.max_queue_depth = std::max(ns.max_queue_depth, queues[src].size());
    st.max_queue_depth = std::max(st.max_queue_depth, queues[src].size());
  }

  // Earliest start allowed by the duty cap for the whole bus / for node n's guardian.
  Nanos duty_threshold() const noexcept {
    return duty_on ? hist.threshold(budget_ns, frame_ns, window_ns) : kMinStart;
  }
  Nanos guardian_threshold(std::size_t n) const noexcept {
    return guardian_on ? node_hist[n].threshold(node_budget_ns, frame_ns, window_ns) : kMinStart;
  }

  // Earliest start of each node's head frame; kNever for an empty queue. Returns the min.
  Nanos candidates(std::array<Nanos, kNodeCount>& cand) const noexcept {
    const Nanos base = std::max({free_at, now, duty_threshold()});
    Nanos s = kNever;
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      cand[n] = kNever;
      if (queues[n].empty()) continue;
      cand[n] = std::max({queues[n].front().ready, base, guardian_threshold(n)});
      s = std::min(s, cand[n]);
    }
    return s;
  }

  void add_seconds(Nanos a, Nanos b, NodeId n) {
    while (a < b) {
      const auto i = static_cast<std::size_t>(a / kNanosPerSecond);
      const Nanos seg_end = std::min(b, static_cast<Nanos>(i + 1) * kNanosPerSecond);
      if (seconds.size() <= i) seconds.resize(i + 1);
      seconds[i].total += seg_end - a;
      seconds[i].node[n] += seg_end - a;
      a = seg_end;
    }
  }

  Nanos jitter() noexcept {
    const double u = rng_jitter.uniform();
    if (jitter_ns <= 0) return 0;
    return std::min(jitter_ns, static_cast<Nanos>(u * static_cast<double>(jitter_ns + 1)));
  }

  void push_delivery(const Delivery& d) {
    pending.push_back(Pending{d.t_deliver, next_seq++, d});
    std::push_heap(pending.begin(), pending.end(), PendingLater{});
  }

  void schedule(Nanos t) {
    std::array<Nanos, kNodeCount> cand{};
    for (;;) {
      const Nanos s = candidates(cand);
      // Arrivals first, in time order; on a tie with a start they join its arbitration.
      if (!inbox.empty() && inbox.front().t_queued <= t && inbox.front().t_queued <= s) {
        std::pop_heap(inbox.begin(), inbox.end(), InboundLater{});
        const Inbound in = inbox.back();
        inbox.pop_back();
        --inbox_count[in.src];
        admit(in.src, in.t_queued, in.frame, in.msg);  // t_queued > now: not late
        continue;
      }
      // A start at t itself waits: a submission queued at t may still join its arbitration.
      if (s == kNever || s >= t) return;
      int best = -1;
      unsigned best_key = ~0u;
      for (int n = 0; n < kNodeCount; ++n) {
        const auto nu = static_cast<std::size_t>(n);
        if (cand[nu] != s) continue;
        // I²C arbitration: the lowest bit string wins, i.e. destination address, then the
        // source byte. Distinct senders always differ in the source byte.
        const unsigned key = (static_cast<unsigned>(address_of(queues[nu].front().msg.dst)) << 8) |
                             address_of(static_cast<NodeId>(n));
        if (key < best_key) {
          best_key = key;
          best = n;
        }
      }
      for (int n = 0; n < kNodeCount; ++n) {
        const auto nu = static_cast<std::size_t>(n);
        if (n == best || cand[nu] != s) continue;
        auto& head = queues[nu].front();
        if (head.attempts < 254) ++head.attempts;
        ++st.arbitration_losses;
        ++st.nodes[nu].arbitration_losses;
      }
      const auto bu = static_cast<std::size_t>(best);
      const Nanos unguarded = std::max({queues[bu].front().ready, free_at, now});
      const bool deferred = s > unguarded;
      const bool guarded = s > std::max(unguarded, duty_threshold());
      commit(static_cast<NodeId>(best), s, deferred, guarded);
    }
  }

  ClassStats& cls(std::uint16_t wire) noexcept {
    return st.classes[static_cast<std::size_t>(model::message_class(wire))];
  }

  void commit(NodeId n, Nanos s, bool deferred, bool guarded) {
    const Queued qf = queues[n].front();
    queues[n].pop_front();
    const Message& m = qf.msg;

    unsigned mask = 0;
    if (m.dst == kBroadcast) {
      for (int r = 0; r < kNodeCount; ++r) {
        const auto ru = static_cast<std::size_t>(r);
        if (r != n && present[ru] && !part[ru]) mask |= 1u << r;
      }
    } else if (present[m.dst] && !part[m.dst]) {
      mask = 1u << m.dst;
    }
    const bool ack = mask != 0;
    const int bits = ack ? kFrameBits : kNackFrameBits;
    const Nanos dur = ack ? frame_ns : nack_ns;
    const Nanos e = s + dur;

    // Bus time.
    free_at = e;
    hist.add(s, e);
    hist.prune(free_at - window_ns);
    node_hist[n].add(s, e);
    node_hist[n].prune(free_at - window_ns);
    busy_total += dur;
    node_busy[n] += dur;
    add_seconds(s, e, n);
    any_frame = true;
    last_start = s;
    last_end = e;
    last_src = n;
    last_wire = m.wire;
    st.bits += static_cast<std::uint64_t>(bits);
    ++st.frames;
    auto& ns = st.nodes[n];
    ++ns.frames;
    ns.bits += static_cast<std::uint64_t>(bits);
    ClassStats& cs = cls(m.wire);
    ++cs.frames;
    cs.bits += static_cast<std::uint64_t>(bits);
    class_busy[static_cast<std::size_t>(model::message_class(m.wire))] += dur;
    if (deferred) {
      ++st.duty_deferrals;
      ++cs.duty_deferrals;
    }
    if (guarded) {
      ++st.guardian_deferrals;
      ++cs.guardian_deferrals;
    }
    if (duty_on) {
      max_window_duty =
          std::max(max_window_duty, static_cast<double>(hist.busy_after(e - window_ns)) /
                                        static_cast<double>(window_ns));
    }
    lat.add(e - qf.t_queued);

    // A fixed number of draws per frame from each stream, so that one fault's pattern does
    // not depend on the others' settings.
    const double u_loss = rng_loss.uniform();
    const double u_ge_step = rng_burst.uniform();
    const double u_ge_loss = rng_burst.uniform();
    const double u_cor = rng_corrupt.uniform();
    const std::uint32_t bit = rng_corrupt.below(kPayloadBits);
    const double u_dup = rng_dup.uniform();
    if (cfg.burst.p_enter > 0.0) {
      ge_bad = ge_bad ? !(u_ge_step < cfg.burst.p_exit) : (u_ge_step < cfg.burst.p_enter);
    } else {
      ge_bad = false;
    }

    FrameRecord rec;
    rec.frame = qf.frame;
    rec.t_queued = qf.t_queued;
    rec.t_start = s;
    rec.t_end = e;
    rec.src = n;
    rec.dst = m.dst;
    rec.wire = m.wire;
    rec.value = m.value;
    rec.bits = static_cast<std::uint8_t>(bits);
    rec.attempts = static_cast<std::uint8_t>(qf.attempts + 1);

    Delivery d;
    d.src = n;
    d.dst = m.dst;
    d.wire = m.wire;
    d.value = m.value;
    d.t_queued = qf.t_queued;
    d.t_start = s;
    d.t_end = e;
    d.frame = qf.frame;

    if (!ack) {
      rec.status = FrameStatus::nacked;
      ++st.nacked;
      ++ns.nacked;
      d.t_deliver = e;
      d.to = n;
      d.status = FrameStatus::nacked;
      push_delivery(d);
      record(rec);
      return;
    }

    const bool burst_lost = ge_bad && u_ge_loss < cfg.burst.loss_in_bad;
    const bool rand_lost = u_loss < cfg.loss;
    if (burst_lost || rand_lost) {
      rec.status = FrameStatus::lost;
      ++st.lost;
      if (burst_lost) ++st.lost_burst;
      // No receiver acknowledged the data: the sender sees the missing ACK at the frame's end.
      ++ns.nacked;
      d.t_deliver = e;
      d.to = n;
      d.status = FrameStatus::nacked;
      push_delivery(d);
      record(rec);
      return;
    }

    std::array<std::uint8_t, kPayloadBytes> payload = {
        address_of(n), static_cast<std::uint8_t>(m.wire), static_cast<std::uint8_t>(m.value >> 8),
        static_cast<std::uint8_t>(m.value & 0xFFu)};
    const bool corrupt = u_cor < cfg.corruption;
    if (corrupt) {
      payload[bit / 8] = static_cast<std::uint8_t>(payload[bit / 8] ^ (0x80u >> (bit % 8)));
      rec.flipped_bit = static_cast<std::int8_t>(bit);
    }
    const auto decoded_src = node_at_address(payload[0]);
    if (!decoded_src) {  // only possible when corrupted: the receiver sees a bad source byte
      rec.status = FrameStatus::corrupt_detected;
      ++st.corrupt_detected;
      record(rec);
      return;
    }
    d.src = *decoded_src;
    d.wire = payload[1];
    d.value = static_cast<std::uint16_t>((payload[2] << 8) | payload[3]);
    d.corrupted = corrupt;
    d.status = corrupt ? FrameStatus::corrupted : FrameStatus::delivered;
    rec.status = d.status;
    ++st.delivered;
    if (corrupt) ++st.corrupted;

    const bool dup = u_dup < cfg.duplication;
    for (int copy = 0; copy < (dup ? 2 : 1); ++copy) {
      if (copy == 1) d.status = FrameStatus::duplicate;
      for (int r = 0; r < kNodeCount; ++r) {
        if ((mask & (1u << r)) == 0) continue;
        d.to = static_cast<NodeId>(r);
        d.t_deliver = e + latency_ns + jitter();
        push_delivery(d);
        dlat.add(d.t_deliver - qf.t_queued);
        ++st.deliveries;
        ++st.nodes[static_cast<std::size_t>(r)].received;
        if (copy == 0) ++rec.receivers;
      }
      if (copy == 0) {
        record(rec);
      } else {
        ++st.duplicated;
        FrameRecord dr = rec;
        dr.status = FrameStatus::duplicate;
        record(dr);
      }
    }
  }

  std::span<const Delivery> advance(Nanos t) {
    out.clear();
    if (t <= now || t > kMaxTimeNs) {
      if (t != now) ++st.bad_times;
      return out;
    }
    schedule(t);
    now = t;
    while (!pending.empty() && pending.front().t <= t) {
      std::pop_heap(pending.begin(), pending.end(), PendingLater{});
      out.push_back(pending.back().d);
      pending.pop_back();
    }
    return out;
  }

  // Part of the last frame after `now` (it may still be on the bus).
  Nanos in_flight_after_now() const noexcept {
    return (any_frame && last_end > now) ? last_end - std::max(last_start, now) : 0;
  }

  const Stats& refresh() {
    auto per_second = std::move(cache.per_second);
    cache = st;
    const Nanos overflow = in_flight_after_now();
    const Nanos busy = busy_total - overflow;
    const double elapsed = to_seconds(now);
    cache.sim_time_s = elapsed;
    cache.busy_s = to_seconds(busy);
    cache.utilization = now > 0 ? static_cast<double>(busy) / static_cast<double>(now) : 0.0;
    cache.max_window_duty = max_window_duty;
    for (int i = 0; i < kNodeCount; ++i) {
      const auto iu = static_cast<std::size_t>(i);
      auto& ns = cache.nodes[iu];
      Nanos b = node_busy[iu];
      if (i == last_src) b -= overflow;
      ns.busy_s = to_seconds(b);
      ns.utilization = now > 0 ? static_cast<double>(b) / static_cast<double>(now) : 0.0;
      ns.queue_depth = queues[iu].size();
    }
    for (std::size_t c = 0; c < model::kMessageClassCount; ++c) {
      // The frame still on the bus is not yet busy time (as for the totals).
      Nanos b = class_busy[c];
      if (any_frame && overflow > 0 &&
          static_cast<std::size_t>(model::message_class(last_wire)) == c)
        b -= overflow;
      cache.classes[c].busy_s = to_seconds(b);
      cache.classes[c].utilization =
          now > 0 ? static_cast<double>(b) / static_cast<double>(now) : 0.0;
    }
    cache.latency = lat.summary();
    cache.delivery_latency = dlat.summary();
    cache.dropped = st.lost + st.corrupt_detected + st.dropped_queue + st.dropped_partition +
                    st.dropped_absent + st.rejected;

    const auto n_sec = static_cast<std::size_t>((now + kNanosPerSecond - 1) / kNanosPerSecond);
    per_second.resize(n_sec);
    const Nanos ov_a = std::max(last_start, now);
    for (std::size_t i = 0; i < n_sec; ++i) {
      SecondBusy sb = i < seconds.size() ? seconds[i] : SecondBusy{};
      const Nanos lo = static_cast<Nanos>(i) * kNanosPerSecond;
      const Nanos hi = lo + kNanosPerSecond;
      if (overflow > 0) {
        const Nanos part_ns = std::max<Nanos>(0, std::min(hi, last_end) - std::max(lo, ov_a));
        sb.total -= part_ns;
        sb.node[last_src] -= part_ns;
      }
      const auto span_ns = static_cast<double>(std::min(hi, now) - lo);
      auto& u = per_second[i];
      u.t_s = to_seconds(lo);
      u.total = static_cast<double>(sb.total) / span_ns;
      for (std::size_t k = 0; k < kNodeCount; ++k) {
        u.per_node[k] = static_cast<double>(sb.node[k]) / span_ns;
      }
    }
    cache.per_second = std::move(per_second);
    return cache;
  }
};

BusModel::BusModel(const scenario::BusConfig& config, Options options) {
  if (auto err = validate(config); !err.empty()) throw std::invalid_argument(err);
  impl_ = std::make_unique<Impl>(config, options);
}
BusModel::~BusModel() = default;
BusModel::BusModel(BusModel&&) noexcept = default;
BusModel& BusModel::operator=(BusModel&&) noexcept = default;

std::string BusModel::validate(const scenario::BusConfig& c) {
  if (!in_range(c.bitrate_bps, 10.0, 1e8))
    return knob_error("bitrate_bps", c.bitrate_bps, "10..1e8");
  if (!(c.duty_cap > 0.0 && c.duty_cap <= 1.0)) return knob_error("duty_cap", c.duty_cap, "(0, 1]");
  if (!in_range(c.node_duty_share, 0.0, 1.0))
    return knob_error("node_duty_share", c.node_duty_share, "[0, 1]");
  if (!(c.duty_window_ms > 0.0 && c.duty_window_ms <= 3.6e6)) {
    return knob_error("duty_window_ms", c.duty_window_ms, "(0, 3.6e6]");
  }
  if (!in_range(c.latency_ms, 0.0, 3.6e6))
    return knob_error("latency_ms", c.latency_ms, "0..3.6e6");
  if (!in_range(c.jitter_ms, 0.0, 3.6e6)) return knob_error("jitter_ms", c.jitter_ms, "0..3.6e6");
  if (!in_range(c.loss, 0.0, 1.0)) return knob_error("loss", c.loss, "0..1");
  if (!in_range(c.burst.p_enter, 0.0, 1.0))
    return knob_error("burst.p_enter", c.burst.p_enter, "0..1");
  if (!in_range(c.burst.p_exit, 0.0, 1.0))
    return knob_error("burst.p_exit", c.burst.p_exit, "0..1");
  if (!in_range(c.burst.loss_in_bad, 0.0, 1.0)) {
    return knob_error("burst.loss_in_bad", c.burst.loss_in_bad, "0..1");
  }
  if (!in_range(c.corruption, 0.0, 1.0)) return knob_error("corruption", c.corruption, "0..1");
  if (!in_range(c.duplication, 0.0, 1.0)) return knob_error("duplication", c.duplication, "0..1");
  if (c.queue_limit < 1 || c.queue_limit > (1 << 20)) {
    return knob_error("queue_limit", c.queue_limit, "1..1048576");
  }
  for (const auto& name : c.partition) {
    auto n = node_from_name(name);
    if (!n || !is_node(*n)) return "bus.partition: '" + name + "' is not a controller node";
  }
  return {};
}

bool BusModel::apply(const scenario::BusConfig& config) {
  if (!validate(config).empty()) {
    ++impl_->st.rejected_configs;
    return false;
  }
  impl_->cfg = config;
  impl_->derive();
  impl_->apply_partition();
  return true;
}

const scenario::BusConfig& BusModel::config() const noexcept {
  return impl_->cfg;
}

bool BusModel::set_present(NodeId node, bool is_present) {
  if (!is_node(node)) return false;
  impl_->present[node] = is_present;
  if (!is_present) impl_->flush(node, FrameStatus::sender_absent);
  return true;
}
bool BusModel::present(NodeId node) const noexcept {
  return is_node(node) && impl_->present[node];
}

bool BusModel::set_partitioned(NodeId node, bool cut) {
  if (!is_node(node)) return false;
  impl_->set_partitioned(node, cut);
  return true;
}
bool BusModel::partitioned(NodeId node) const noexcept {
  return is_node(node) && impl_->part[node];
}

void BusModel::submit(NodeId src, double t_queued, std::span<const Message> batch) {
  const auto t = to_nanos(t_queued);
  if (!t) {
    for (const auto& m : batch) impl_->reject(src, kNoTime, m);
    return;
  }
  submit_ns(src, *t, batch);
}
void BusModel::submit(NodeId src, double t_queued, const Message& message) {
  submit(src, t_queued, std::span<const Message>(&message, 1));
}
void BusModel::submit_ns(NodeId src, Nanos t_queued, std::span<const Message> batch) {
  for (const auto& m : batch) impl_->submit_one(src, t_queued, m);
}

std::span<const Delivery> BusModel::advance_to(double t) {
  const auto ns = to_nanos(t);
  if (!ns) {
    ++impl_->st.bad_times;
    impl_->out.clear();
    return impl_->out;
  }
  return impl_->advance(*ns);
}
std::span<const Delivery> BusModel::advance_to_ns(Nanos t) {
  return impl_->advance(t);
}

Nanos BusModel::now_ns() const noexcept {
  return impl_->now;
}
double BusModel::now() const noexcept {
  return to_seconds(impl_->now);
}

std::optional<Nanos> BusModel::next_event_ns() const {
  const Impl& m = *impl_;
  std::optional<Nanos> r;
  if (!m.pending.empty()) r = m.pending.front().t;
  std::array<Nanos, kNodeCount> cand{};
  Nanos s = m.candidates(cand);
  if (!m.inbox.empty()) s = std::min(s, std::max(m.inbox.front().t_queued, m.now));
  if (s != kNever) {
    const Nanos first_end = s + std::min(m.frame_ns, m.nack_ns);
    if (!r || first_end < *r) r = first_end;
  }
  if (r && *r <= m.now) r = m.now + 1;
  return r;
}

std::size_t BusModel::queue_depth(NodeId node) const noexcept {
  return is_node(node) ? impl_->queues[node].size() : 0;
}
Nanos BusModel::frame_duration_ns() const noexcept {
  return impl_->frame_ns;
}
Nanos BusModel::nack_duration_ns() const noexcept {
  return impl_->nack_ns;
}

const Stats& BusModel::stats() const {
  return impl_->refresh();
}
std::span<const FrameRecord> BusModel::trace() const noexcept {
  return impl_->trace;
}
void BusModel::clear_trace() noexcept {
  impl_->trace.clear();
}

}  // namespace hannibal::bus
