// BM_NetworkTick/<N>: one tick of a network of N AFSMs (benchnet: leg-like units with
// suppressors, inhibitors, timers and loops; about 10 % of the AFSMs receive a message per
// tick). Reports ns per tick (the benchmark time) and ns per AFSM (counter).
#include <chrono>
#include <ctime>
#include <map>
#include <memory>

#include <benchmark/benchmark.h>

#include "bench_network.hpp"

namespace {

namespace hb = hannibal::behavior;

struct Fixture {
  hb::Network net;
  std::vector<std::vector<hb::SensorInput>> inputs;
  double setup_s = 0;      // wall time of declare + build + input lists
  double setup_cpu_s = 0;  // process CPU time of the same
};

// Networks are built once per size and reused across repetitions.
Fixture& fixture(int afsms) {
  static std::map<int, std::unique_ptr<Fixture>> cache;
  auto& f = cache[afsms];
  if (!f) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f = std::make_unique<Fixture>();
    const int units = afsms / benchnet::kAfsmsPerUnit;
    static const auto types = benchnet::make_types();
    hb::NetworkBuilder b;
    benchnet::declare(b, types, units);
    f->net = b.build();
    f->inputs = benchnet::make_inputs(f->net, units);
    f->setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    f->setup_cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  }
  return *f;
}

void BM_NetworkTick(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Fixture& f = fixture(n);
  auto ctx = f.net.make_context();
  // warm up past the first ticks so timers, suppressors and inhibitors are in steady state
  for (int k = 0; k < 2 * benchnet::kTriggerEvery; ++k)
    f.net.step(ctx, 0.01, {{}, f.inputs[static_cast<std::size_t>(k % benchnet::kTriggerEvery)]});
  std::size_t k = 0;
  std::uint64_t runs = 0, messages = 0;
  for (auto _ : state) {
    const auto rep = f.net.step(ctx, 0.01, {{}, f.inputs[k]});
    runs += rep.counters.runs;
    messages += rep.counters.messages;
    k = (k + 1) % f.inputs.size();
  }
  const auto iters = static_cast<double>(state.iterations());
  state.counters["afsms"] = static_cast<double>(f.net.afsm_count());
  state.counters["ns_per_afsm"] = benchmark::Counter(
      static_cast<double>(f.net.afsm_count()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["runs_per_tick"] = static_cast<double>(runs) / iters;
  state.counters["msgs_per_tick"] = static_cast<double>(messages) / iters;
  state.counters["setup_s"] = f.setup_s;
  state.counters["setup_cpu_s"] = f.setup_cpu_s;
}

}  // namespace

BENCHMARK(BM_NetworkTick)->Arg(1500)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
