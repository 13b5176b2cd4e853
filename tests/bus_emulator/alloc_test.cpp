// After warm-up, the lockstep per-tick path (submit + advance_to) does not allocate.
// A separate executable: it replaces the global operator new to count allocations.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "bus_test_util.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

// The replacement pair is malloc/free on purpose; GCC cannot see that they match.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t /*size*/) noexcept {
  std::free(p);
}

namespace hannibal::bus {
namespace {
using namespace test;

TEST(BusAllocation, PerTickPathIsAllocationFreeAfterWarmUp) {
  scenario::BusConfig cfg;
  cfg.latency_ms = 2.0;
  cfg.jitter_ms = 5.0;
  cfg.loss = 0.05;
  cfg.burst = {0.02, 0.3, 1.0};
  cfg.corruption = 0.05;
  cfg.duplication = 0.05;
  BusModel bus(cfg, {.seed = 3, .trace = false});
  bus.set_present(kR2, false);
  Xoshiro256 rng(1);
  std::array<std::array<Message, 4>, kNodeCount> batches{};
  auto tick = [&](int k) {
    const Nanos t = Nanos{k} * 10 * kMs;
    for (int n = 0; n < kNodeCount; ++n) {
      const auto count = rng.below(4);
      auto& b = batches[static_cast<std::size_t>(n)];
      for (std::uint32_t i = 0; i < count; ++i) {
        auto dst = static_cast<NodeId>(rng.below(8));
        if (dst == 7 || dst == n) dst = kBroadcast;
        b[i] = Message{dst, 1, static_cast<std::uint16_t>(k)};
      }
      bus.submit_ns(static_cast<NodeId>(n), t, std::span<const Message>(b.data(), count));
    }
    return bus.advance_to_ns(t + 10 * kMs).size();
  };
  std::size_t delivered = 0;
  for (int k = 0; k < 500; ++k) delivered += tick(k);  // warm-up
  const long before = g_allocations.load();
  for (int k = 500; k < 1500; ++k) delivered += tick(k);
  const long after = g_allocations.load();
  EXPECT_GT(delivered, 1000u);
  EXPECT_EQ(after - before, 0) << "allocations in 1000 ticks";
}

}  // namespace
}  // namespace hannibal::bus
