// Helpers shared by the bus model tests.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "hannibal/bus_emulator/bus_model.hpp"
#include "hannibal/bus_emulator/rng.hpp"

namespace hannibal::bus::test {

inline constexpr Nanos kMs = 1'000'000;
inline constexpr Nanos kUs = 1'000;

// Frames that used the bus (no drops, no duplicate rows), in start order.
inline std::vector<FrameRecord> bus_frames(const BusModel& bus) {
  std::vector<FrameRecord> v;
  for (const auto& r : bus.trace()) {
    if (r.t_start != kNoTime && r.status != FrameStatus::duplicate) v.push_back(r);
  }
  std::stable_sort(v.begin(), v.end(), [](const FrameRecord& a, const FrameRecord& b) {
    return a.t_start < b.t_start;
  });
  return v;
}

inline std::vector<Delivery> collect(std::span<const Delivery> s) {
  return {s.begin(), s.end()};
}

// A config with no duty cap and room for long queues: the bus just serialises.
inline scenario::BusConfig open_bus() {
  scenario::BusConfig c;
  c.duty_cap = 1.0;
  c.queue_limit = 1 << 20;
  return c;
}

// Queue n messages from src to dst at t and run the bus until all have gone.
inline std::vector<Delivery> send_and_drain(BusModel& bus, NodeId src, NodeId dst, int n,
                                            Nanos t = 0) {
  std::vector<Message> batch;
  batch.reserve(static_cast<std::size_t>(std::max(n, 0)));
  for (int i = 0; i < n; ++i) {
    batch.push_back({dst, static_cast<std::uint16_t>(i % 256), static_cast<std::uint16_t>(i)});
  }
  bus.submit_ns(src, t, batch);
  const Nanos horizon = t + static_cast<Nanos>(n + 1) * bus.frame_duration_ns() * 40 + 1000 * kMs;
  return collect(bus.advance_to_ns(horizon));
}

}  // namespace hannibal::bus::test
