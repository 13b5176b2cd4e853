// Basic vocabulary of the subsumption runtime: message values, time, ids, bus messages.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <compare>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace hannibal::behavior {

/// Every message on a wire is a 16-bit integer, as on Hannibal's I2C bus (paper §2.5).
using Value = std::int16_t;

/// All durations and instants are integer nanoseconds so that tick arithmetic is exact:
/// `seconds(0.01)` added five times equals `seconds(0.05)`.
using Duration = std::chrono::nanoseconds;

/// Converts seconds to a Duration, rounding to the nearest nanosecond.
[[nodiscard]] inline Duration seconds(double s) {
  return Duration{static_cast<std::int64_t>(std::llround(s * 1e9))};
}

/// Host (processor) ids are assigned by sorting the host names of a description, so every
/// process that builds the same description agrees on them. 255 is reserved for broadcast.
using HostId = std::uint8_t;
inline constexpr HostId kBroadcast = 0xFF;

/// Ids of wires that cross hosts (bus ports), numbered in wire order: wires from AFSM
/// outputs by AFSM name then port declaration order, then wires from sensors by name. Every
/// build of the same description (whole robot or one host) agrees on them.
using BusPortId = std::uint16_t;

/// A message that crosses hosts. Produced in `Context::transmit()`, consumed by
/// `StepInputs::bus`. `dst` is the receiving host, or kBroadcast.
struct BusMessage {
  BusPortId port = 0;
  Value value = 0;
  HostId src = 0;
  HostId dst = kBroadcast;
  friend bool operator==(const BusMessage&, const BusMessage&) = default;
};

/// Result of per-tick user code. Rules never throw; a rule that cannot do its job
/// returns `fault`, which is counted (and the first fault of a tick is recorded).
enum class Status : std::uint8_t { ok = 0, fault = 1 };

namespace detail {
template <class Tag>
struct Id {
  std::uint32_t index = std::numeric_limits<std::uint32_t>::max();
  [[nodiscard]] constexpr bool valid() const {
    return index != std::numeric_limits<std::uint32_t>::max();
  }
  friend constexpr auto operator<=>(const Id&, const Id&) = default;
};
struct AfsmTag;
struct RegisterTag;
struct SensorTag;
struct BehaviorTag;
struct WireTag;

// Allocation of large state arrays: blocks of 2 MiB or more are aligned and, on Linux,
// advised to use transparent huge pages, which removes most TLB misses when a tick touches
// a few bytes in each of many units of a large network.
void* big_allocate(std::size_t bytes);
void big_deallocate(void* p, std::size_t bytes) noexcept;

template <class T>
struct BigAlloc {
  using value_type = T;
  BigAlloc() = default;
  template <class U>
  BigAlloc(const BigAlloc<U>& /*other*/) noexcept {}  // NOLINT(google-explicit-constructor)
  T* allocate(std::size_t n) { return static_cast<T*>(big_allocate(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { big_deallocate(p, n * sizeof(T)); }
  template <class U>
  friend bool operator==(const BigAlloc& /*a*/, const BigAlloc<U>& /*b*/) noexcept {
    return true;
  }
};
template <class T>
using BigVector = std::vector<T, BigAlloc<T>>;

// Per-item state slots of a Context (public only because Api reads them inline).
struct RegSlot {
  std::uint32_t tick = 0;  ///< tick of the last message (0 = never)
  Value value = 0;
  friend bool operator==(const RegSlot&, const RegSlot&) = default;
};
struct AfsmSlot {
  std::uint16_t state = 0;
  std::uint8_t started = 0;
  friend bool operator==(const AfsmSlot&, const AfsmSlot&) = default;
};
struct TimerSlot {
  std::int64_t deadline = std::numeric_limits<std::int64_t>::max();  ///< queued iff not max
  std::uint32_t fired = 0;                                           ///< tick it last expired
  // timer wheel bookkeeping: neighbours in the deadline's bucket list
  std::uint32_t next = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t prev = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t wake_rank = 0;  ///< the owner's schedule rank (a copy, saves a lookup on expiry)
  friend bool operator==(const TimerSlot& a, const TimerSlot& b) {
    return a.deadline == b.deadline && a.fired == b.fired;
  }
};
}  // namespace detail

/// A fault on a wire (Network::set_wire_fault): it sits between the wire's source (after
/// its inhibitors) and all its destinations, local and across the bus.
enum class WireFaultKind : std::uint8_t {
  cut = 1,  ///< every message is lost
  stuck,    ///< the wire carries `value` every tick; the source's messages are lost
  noise,    ///< every message gets a uniform integer in [-value, value] added (saturating)
  delay,    ///< every message arrives `delay_ticks` ticks later, at the start of that tick
};
/// Longest delay of a `delay` wire fault, in ticks, and how many wires may be faulted at
/// once in one context (the fault state is preallocated: setting one allocates nothing).
inline constexpr std::uint16_t kMaxWireDelayTicks = 100;
inline constexpr std::size_t kMaxWireFaults = 8;
struct WireFault {
  WireFaultKind kind = WireFaultKind::cut;
  Value value = 0;                ///< stuck: the value; noise: the amplitude (> 0)
  std::uint16_t delay_ticks = 0;  ///< delay: 1 .. kMaxWireDelayTicks
  std::uint64_t seed = 0;         ///< noise: seeds the fault's random stream
  friend bool operator==(const WireFault&, const WireFault&) = default;
};

namespace detail {
/// One active wire fault of a Context: the fault, its source, the noise stream, and the
/// messages a delay holds (a ring by arrival tick; tick 0 = empty, no step is tick 0).
struct WireFaultSlot {
  static constexpr std::size_t kRing = 128;
  static_assert(kRing > kMaxWireDelayTicks);
  std::uint32_t wire = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t out = std::numeric_limits<std::uint32_t>::max();  ///< local source
  WireFault fault{};
  std::uint64_t rng = 0;
  std::array<Value, kRing> held_value{};
  std::array<std::uint32_t, kRing> held_tick{};
  friend bool operator==(const WireFaultSlot&, const WireFaultSlot&) = default;
};
}  // namespace detail

/// Handles into a built Network (valid for that network and its contexts only).
using AfsmId = detail::Id<detail::AfsmTag>;
using RegisterId = detail::Id<detail::RegisterTag>;  ///< an AFSM input register or an actuator
using SensorId = detail::Id<detail::SensorTag>;
using BehaviorId = detail::Id<detail::BehaviorTag>;
using WireId = detail::Id<detail::WireTag>;

/// Thrown by NetworkBuilder::build() (and the builder's declarations) for any wiring
/// error: unknown or duplicate names, double drivers, type mismatches, bad partitions.
/// The message names the offending entities.
class WiringError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown by Network::context_from_text() for text that does not describe a context of
/// this network.
class ContextParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace hannibal::behavior
