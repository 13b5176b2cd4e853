// step() allocates nothing: a counting global operator new watches every tick of the
// Genghis network (centralised with the trace on, and distributed with bus traffic) and of
// the benchmark network.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "bench_network.hpp"
#include "genghis.hpp"

// GCC flags free() in the replacement operator delete as mismatched with operator new
// (it cannot see that the replacement operator new uses malloc).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace {
std::atomic<std::uint64_t> g_allocs{0};
}

void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t& /*tag*/) noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return operator new(n, t);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t /*size*/) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t /*size*/) noexcept {
  std::free(p);
}

namespace hb = hannibal::behavior;

TEST(Alloc, CounterWorks) {
  const auto before = g_allocs.load();
  int* volatile p = new int(3);  // volatile: the allocation cannot be elided
  EXPECT_GT(g_allocs.load(), before);
  delete p;
}

TEST(Alloc, GenghisCentralisedWithTraceStepsWithoutAllocating) {
  const auto types = genghis::make_types();
  hb::NetworkBuilder b;
  genghis::declare(b, types, false);
  const auto net = b.build();
  auto ctx = net.make_context({.trace_capacity = 256});
  // preallocated inputs: enable once, then a lift-angle pattern
  std::vector<hb::SensorInput> inputs;
  inputs.reserve(16);
  std::vector<hb::SensorId> beta;
  beta.reserve(genghis::kLegs.size());
  for (const auto& leg : genghis::kLegs) beta.push_back(net.sensor(leg + "/beta_sensor"));
  const auto enable = net.sensor("walk_enable");
  const auto before = g_allocs.load();
  for (std::uint32_t k = 1; k <= 1000; ++k) {
    inputs.clear();
    if (k == 1) inputs.push_back({enable, 1});
    for (std::size_t i = 0; i < beta.size(); ++i)
      inputs.push_back({beta[i], static_cast<hb::Value>(((k + 13 * i) % 100) < 30 ? 100 : 0)});
    net.step(ctx, 0.01, {{}, inputs});
  }
  EXPECT_EQ(g_allocs.load() - before, 0U);
  EXPECT_GT(ctx.totals().suppressed, 0U);
  EXPECT_GT(ctx.totals().inhibited, 0U);
  EXPECT_GT(ctx.trace_dropped(), 0U);
}

TEST(Alloc, DistributedStepsWithoutAllocating) {
  const auto types = genghis::make_types();
  hb::NetworkBuilder b;
  genghis::declare(b, types, true);
  const auto body = b.build({.hosts = {"body"}});
  const auto leg = b.build({.hosts = {"leg_L1"}});
  auto bctx = body.make_context();
  auto lctx = leg.make_context();
  std::vector<hb::BusMessage> to_leg, to_body;
  to_leg.reserve(64);
  to_body.reserve(64);
  const std::vector<hb::SensorInput> enable{{body.sensor("walk_enable"), 1}};
  std::vector<hb::SensorInput> beta{{leg.sensor("L1/beta_sensor"), 0}};
  const auto reg = leg.reg("L1/beta_motor");
  std::uint64_t carried = 0;
  // wire faults set and cleared while it runs (one of each kind on the leg's own wires)
  const hb::WireId beta_wire = leg.find_wire("L1/beta_sensor").value();
  const auto before = g_allocs.load();
  for (std::uint32_t k = 1; k <= 1000; ++k) {
    if (k % 100 == 50) {
      const auto kind = static_cast<hb::WireFaultKind>(1 + (k / 100) % 4);
      leg.set_wire_fault(lctx, beta_wire, {.kind = kind, .value = 3, .delay_ticks = 5, .seed = k});
    }
    if (k % 100 == 90) leg.clear_wire_fault(lctx, beta_wire);
    const std::span<const hb::SensorInput> body_in =
        k == 1 ? std::span<const hb::SensorInput>(enable) : std::span<const hb::SensorInput>{};
    body.step(bctx, 0.01, {to_body, body_in});
    beta[0].value = lctx.value(reg);
    leg.step(lctx, 0.01, {to_leg, beta});
    to_leg.clear();
    to_body.clear();
    for (const auto& m : bctx.transmit())
      to_leg.push_back(m);  // the leg ignores other legs' messages
    for (const auto& m : lctx.transmit()) to_body.push_back(m);
    carried += to_leg.size() + to_body.size();
  }
  EXPECT_EQ(g_allocs.load() - before, 0U);
  EXPECT_GT(carried, 1000U);
  EXPECT_GT(lctx.totals().received_bus, 500U);
}

TEST(Alloc, BenchNetworkStepsWithoutAllocating) {
  const auto types = benchnet::make_types();
  hb::NetworkBuilder b;
  benchnet::declare(b, types, 2000);
  const auto net = b.build({.prefetch = hb::Prefetch::always});
  const auto inputs = benchnet::make_inputs(net, 2000);
  auto ctx = net.make_context();
  const auto before = g_allocs.load();
  for (int k = 0; k < 500; ++k)
    net.step(ctx, 0.01, {{}, inputs[static_cast<std::size_t>(k % benchnet::kTriggerEvery)]});
  EXPECT_EQ(g_allocs.load() - before, 0U);
  EXPECT_GT(ctx.totals().runs, 10000U);
}
