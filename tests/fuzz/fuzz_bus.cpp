// libFuzzer target: the I²C bus model's frame handling. The input drives a BusModel with
// arbitrary configurations (valid or not), node ids, destinations, wire ids, values and
// times (NaN, backwards, huge jumps), presence and partition changes. The model must never
// crash or hit undefined behaviour, and what it hands out must hold its documented
// invariants: deliveries in (previous now, now], ordered, to real nodes; validate()
// agrees with the constructor and apply(); next_event_ns() is in the future.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include "hannibal/bus_emulator/bus_model.hpp"

namespace {

using hannibal::bus::BusModel;
using hannibal::bus::Delivery;
using hannibal::bus::Message;
using hannibal::bus::Nanos;
using hannibal::bus::NodeId;

constexpr Nanos kLongRunNs = 36'000 * hannibal::bus::kNanosPerSecond;

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "bus model invariant broken: %s\n", what);
  std::abort();
}

// Mostly a value in [lo, hi], sometimes one of the values a hostile sender would try.
double knob(FuzzedDataProvider& in, double lo, double hi) {
  switch (in.ConsumeIntegralInRange(0, 15)) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -std::numeric_limits<double>::infinity();
    case 3: return lo - 1.0;
    case 4: return hi * 2.0 + 1.0;
    case 5: return lo;
    case 6: return hi;
    default: return in.ConsumeFloatingPointInRange(lo, hi);
  }
}

hannibal::scenario::BusConfig config_from(FuzzedDataProvider& in) {
  hannibal::scenario::BusConfig c;
  c.bitrate_bps = knob(in, 1000.0, 1e6);
  c.duty_cap = knob(in, 0.0, 1.0);
  c.duty_window_ms = knob(in, 0.1, 1000.0);
  c.latency_ms = knob(in, 0.0, 100.0);
  c.jitter_ms = knob(in, 0.0, 100.0);
  c.loss = knob(in, 0.0, 1.0);
  c.burst.p_enter = knob(in, 0.0, 1.0);
  c.burst.p_exit = knob(in, 0.0, 1.0);
  c.burst.loss_in_bad = knob(in, 0.0, 1.0);
  c.corruption = knob(in, 0.0, 1.0);
  c.duplication = knob(in, 0.0, 1.0);
  c.queue_limit = in.ConsumeIntegralInRange(-1, 300);
  static const char* const kNames[] = {"body", "leg_L1",  "L2", "leg_R3",
                                       "all",  "physics", "",   "leg_X9"};
  for (int n = in.ConsumeIntegralInRange(0, 2); n > 0; --n) {
    c.partition.emplace_back(
        kNames[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kNames) - 1)]);
  }
  return c;
}

double time_from(FuzzedDataProvider& in, double now) {
  switch (in.ConsumeIntegralInRange(0, 7)) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return in.ConsumeFloatingPoint<double>();  // anything finite, 1e308 included
    case 2: return now - in.ConsumeFloatingPointInRange(0.0, 1.0);  // backwards
    default: return now + in.ConsumeFloatingPointInRange(0.0, 0.2);
  }
}

void check_deliveries(const BusModel& bus, std::span<const Delivery> out, Nanos before) {
  Nanos last = before;
  for (const Delivery& d : out) {
    if (d.t_deliver <= before || d.t_deliver > bus.now_ns())
      broken("delivery outside (previous now, now]");
    if (d.t_deliver < last) broken("deliveries out of order");
    if (!hannibal::bus::is_node(d.to)) broken("delivery to a node that does not exist");
    // A NACK (nobody acknowledged the address, or a lost frame's data) goes back to its
    // sender at the frame's end; data never goes back to it (unless a flipped source bit
    // names the receiver: the receiver cannot tell).
    if (d.status == hannibal::bus::FrameStatus::nacked) {
      if (d.to != d.src) broken("a NACK delivered to another node than its sender");
      if (d.t_deliver != d.t_end) broken("a NACK delivered after the frame's end");
    } else if (d.to == d.src && !d.corrupted) {
      broken("data delivered to its own sender");
    }
    last = d.t_deliver;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  hannibal::scenario::BusConfig config = config_from(in);
  hannibal::bus::Options options;
  options.seed = in.ConsumeIntegral<std::uint64_t>();
  config.node_duty_share = in.ConsumeFloatingPointInRange(0.0, 1.0);
  options.trace = in.ConsumeBool();
  options.max_trace_records = in.ConsumeIntegralInRange<std::size_t>(0, 512);
  const bool valid = BusModel::validate(config).empty();
  std::optional<BusModel> model;
  try {
    model.emplace(config, options);
  } catch (const std::invalid_argument&) {
    if (valid) broken("the constructor refused a configuration validate() accepts");
    return 0;
  }
  if (!valid) broken("the constructor took a configuration validate() refuses");
  BusModel& bus = *model;

  std::vector<Message> batch;
  for (int op = 0; op < 256 && in.remaining_bytes() > 0; ++op) {
    switch (in.ConsumeIntegralInRange(0, 8)) {
      case 0:
      case 1: {  // a transmit batch: any sender, destination, wire id and value
        const auto src = in.ConsumeIntegral<NodeId>();
        batch.clear();
        for (int n = in.ConsumeIntegralInRange(0, 16); n > 0; --n) {
          batch.push_back({in.ConsumeIntegral<NodeId>(), in.ConsumeIntegral<std::uint16_t>(),
                           in.ConsumeIntegral<std::uint16_t>()});
        }
        if (in.ConsumeBool()) {
          bus.submit(src, time_from(in, bus.now()), batch);
        } else {
          bus.submit_ns(src, in.ConsumeIntegral<Nanos>(), batch);
        }
        break;
      }
      case 2:
      case 3: {
        const Nanos before = bus.now_ns();
        check_deliveries(bus, bus.advance_to(time_from(in, bus.now())), before);
        break;
      }
      case 4: {
        const Nanos before = bus.now_ns();
        const Nanos t = in.ConsumeBool()
                            ? in.ConsumeIntegral<Nanos>()
                            : before + in.ConsumeIntegralInRange<Nanos>(0, 100'000'000);
        check_deliveries(bus, bus.advance_to_ns(t), before);
        break;
      }
      case 5: {
        const auto node = in.ConsumeIntegral<NodeId>();
        const bool accepted = bus.set_present(node, in.ConsumeBool());
        if (accepted != hannibal::bus::is_node(node))
          broken("set_present accepted a bad node id or refused a good one");
        break;
      }
      case 6: {
        const auto node = in.ConsumeIntegral<NodeId>();
        const bool accepted = bus.set_partitioned(node, in.ConsumeBool());
        if (accepted != hannibal::bus::is_node(node))
          broken("set_partitioned accepted a bad node id or refused a good one");
        break;
      }
      case 7: {
        const hannibal::scenario::BusConfig next = config_from(in);
        if (bus.apply(next) != BusModel::validate(next).empty())
          broken("apply() and validate() disagree");
        break;
      }
      default: {
        if (const auto t = bus.next_event_ns(); t && *t <= bus.now_ns())
          broken("next_event_ns() is not after now");
        (void)bus.queue_depth(in.ConsumeIntegral<NodeId>());
        // stats() costs one step per sim second (bounded by kMaxTimeNs, unit-tested); past
        // a long run it would only slow the fuzzer down.
        if (bus.now_ns() <= kLongRunNs && std::isnan(bus.stats().utilization))
          broken("utilisation is NaN");
        if (in.ConsumeBool()) bus.clear_trace();
        break;
      }
    }
  }
  return 0;
}
