// Frames scheduled per wall-clock second (goal >= 1M/s so the emulator is never the
// bottleneck). Counters: frames/s = frames committed to the bus per second of CPU time.
#include <array>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include "hannibal/bus_emulator/bus_model.hpp"

namespace hb = hannibal::bus;

namespace {

hannibal::scenario::BusConfig saturating_config(bool faults) {
  hannibal::scenario::BusConfig c;
  c.duty_cap = faults ? 0.30 : 1.0;
  c.queue_limit = 1024;
  if (faults) {
    c.loss = 0.01;
    c.burst = {0.01, 0.3, 1.0};
    c.corruption = 0.01;
    c.duplication = 0.01;
    c.latency_ms = 1.0;
    c.jitter_ms = 0.5;
  }
  return c;
}

// Every node queues 64 messages (a mix of unicasts and broadcasts), then the bus runs until
// all of them have gone: arbitration among 7 queues, duty cap, faults, deliveries.
void run_saturated(benchmark::State& state, bool faults, bool trace) {
  hb::BusModel bus(saturating_config(faults), {.seed = 7, .trace = trace});
  std::array<std::vector<hb::Message>, hb::kNodeCount> batches;
  for (int n = 0; n < hb::kNodeCount; ++n) {
    for (int i = 0; i < 64; ++i) {
      const auto dst = static_cast<hb::NodeId>((n + 1 + i % 6) % hb::kNodeCount);
      batches[static_cast<std::size_t>(n)].push_back({i % 8 == 0 ? hb::kBroadcast : dst,
                                                      static_cast<std::uint16_t>(i),
                                                      static_cast<std::uint16_t>(n * 1000 + i)});
    }
  }
  const hb::Nanos step =
      hb::Nanos{64} * hb::kNodeCount * bus.frame_duration_ns() * (faults ? 4 : 1) + 10'000'000;
  hb::Nanos t = 0;
  std::uint64_t frames0 = bus.stats().frames;
  std::size_t delivered = 0;
  for (auto _ : state) {
    for (int n = 0; n < hb::kNodeCount; ++n) {
      bus.submit_ns(static_cast<hb::NodeId>(n), t, batches[static_cast<std::size_t>(n)]);
    }
    t += step;
    delivered += bus.advance_to_ns(t).size();
    if (trace) bus.clear_trace();
  }
  const auto frames = static_cast<double>(bus.stats().frames - frames0);
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["frames/iter"] = benchmark::Counter(frames, benchmark::Counter::kAvgIterations);
  benchmark::DoNotOptimize(delivered);
}

void BM_Saturated(benchmark::State& state) {
  run_saturated(state, false, false);
}
void BM_SaturatedTrace(benchmark::State& state) {
  run_saturated(state, false, true);
}
void BM_SaturatedFaultsDutyCap(benchmark::State& state) {
  run_saturated(state, true, true);
}

// The lockstep shape: 10 ms ticks, every node submits one message per tick, default bus
// (100 kbit/s, 30 % duty cap). Frames per tick are limited by the bus (~6.4), so this
// measures the per-tick overhead.
void BM_LockstepTick(benchmark::State& state) {
  hb::BusModel bus({}, {.seed = 3, .trace = true});
  hb::Nanos t = 0;
  std::uint16_t v = 0;
  const std::uint64_t frames0 = bus.stats().frames;
  for (auto _ : state) {
    for (int n = 0; n < hb::kNodeCount; ++n) {
      const hb::Message m{static_cast<hb::NodeId>((n + 1) % hb::kNodeCount), 3, v++};
      bus.submit_ns(static_cast<hb::NodeId>(n), t, std::span<const hb::Message>(&m, 1));
    }
    t += 10'000'000;
    benchmark::DoNotOptimize(bus.advance_to_ns(t).data());
    if (bus.trace().size() > 100000) bus.clear_trace();
  }
  const auto frames = static_cast<double>(bus.stats().frames - frames0);
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["ticks/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_Saturated);
BENCHMARK(BM_SaturatedTrace);
BENCHMARK(BM_SaturatedFaultsDutyCap);
BENCHMARK(BM_LockstepTick);
BENCHMARK_MAIN();
