// behavior_ticks <afsms> <ticks>: builds the benchmark network (bench_network.hpp), warms it
// up as BM_NetworkTick does, then runs a fixed number of ticks. For instruction counts that
// do not depend on timing (Google Benchmark 1.7 has no fixed iteration count): the
// difference between a run of T ticks and a run of 0, both under
//   valgrind --tool=callgrind --toggle-collect='hannibal::behavior::Network::step*'
// divided by T is the exact cost of a steady-state tick (T a multiple of 12, the input cycle).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <string>

#include "bench_network.hpp"

int main(int argc, char** argv) {
  namespace hb = hannibal::behavior;
  if (argc != 3) {
    std::fprintf(stderr, "usage: behavior_ticks <afsms> <ticks>\n");
    return 2;
  }
  const int units = std::stoi(argv[1]) / benchnet::kAfsmsPerUnit;
  const int ticks = std::stoi(argv[2]);
  const auto types = benchnet::make_types();
  hb::NetworkBuilder b;
  benchnet::declare(b, types, units);
  const hb::Network net = b.build();
  const auto inputs = benchnet::make_inputs(net, units);
  auto ctx = net.make_context();
  const auto phase = [&](int k) {
    return std::span<const hb::SensorInput>(
        inputs[static_cast<std::size_t>(k % benchnet::kTriggerEvery)]);
  };
  for (int k = 0; k < 2 * benchnet::kTriggerEvery; ++k) net.step(ctx, 0.01, {{}, phase(k)});
  std::uint64_t runs = 0;
  for (int k = 0; k < ticks; ++k) runs += net.step(ctx, 0.01, {{}, phase(k)}).counters.runs;
  std::printf("%d ticks, %llu runs\n", ticks, static_cast<unsigned long long>(runs));
  return 0;
}
