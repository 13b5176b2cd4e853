// The I²C bus model: one shared medium that serialises, arbitrates, throttles and
// corrupts the frames of the seven nodes (bus_emulator/README.md; knobs:
// docs/contracts.md §5.5). Pure C++, no DDS, deterministic.
//
// Lockstep use (docs/architecture.md §3.1), tick k at t(k):
//
//   BusModel bus(scenario.bus, {.seed = scenario.seed});
//   for (k = 1; ...; ++k) {
//     for each node n: bus.submit(n, t(k-1), its transmit batch of tick k-1);
//     for (const Delivery& d : bus.advance_to(t(k)))   // transfers done in (t(k-1), t(k)]
//       append d to the delivery batch of node d.to;
//     publish the seven delivery batches of tick k;
//   }
//
// Realtime use: call advance_to(wall-clock seconds since start) whenever convenient (a
// timer at next_event_ns() is enough); submit with the time the batch arrived. Results do
// not depend on how time is chopped into advance_to calls, only on what was submitted when.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "hannibal/bus_emulator/stats.hpp"
#include "hannibal/bus_emulator/types.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::bus {

struct Options {
  std::uint64_t seed = 1;                     // all faults derive from it
  bool trace = true;                          // keep FrameRecords for bus.csv
  std::size_t trace_reserve = 0;              // rows to reserve up front
  std::size_t max_trace_records = 4'000'000;  // beyond this, rows are counted, not kept
};

class BusModel {
 public:
  // Throws std::invalid_argument if validate(config) is not empty.
  explicit BusModel(const scenario::BusConfig& config = {}, Options options = {});
  ~BusModel();
  BusModel(BusModel&& other) noexcept;
  BusModel& operator=(BusModel&& other) noexcept;
  BusModel(const BusModel&) = delete;
  BusModel& operator=(const BusModel&) = delete;

  // ---- configuration (any time; affects frames that start afterwards) ----
  // "" if usable, else what is wrong (knob name and value).
  static std::string validate(const scenario::BusConfig& config);
  // Replaces the whole configuration, partition list included (nodes not listed are
  // healed). Returns false and changes nothing if validate() fails.
  bool apply(const scenario::BusConfig& config);
  const scenario::BusConfig& config() const noexcept;

  // A node that is not present does not acknowledge (frames to it are NACKed) and does not
  // transmit: its queue is flushed and its submissions dropped (status sender_absent).
  // All nodes start present. Returns false for a bad node id.
  bool set_present(NodeId node, bool present);
  bool present(NodeId node) const noexcept;
  // A partitioned node is cut off: frames to it are NACKed, its own frames are dropped
  // (status partitioned) without using bus time. Returns false for a bad node id.
  bool set_partitioned(NodeId node, bool cut);
  bool partitioned(NodeId node) const noexcept;

  // ---- traffic ----
  // Queue messages from `src`, queued at t_queued (seconds or ns). A time before now()
  // is scheduled from now() (counted as late). Malformed messages (bad node ids, wire id,
  // a time that is not finite or past kMaxTimeNs) are rejected and counted; queue overflow
  // is dropped and counted. Never throws.
  void submit(NodeId src, double t_queued, std::span<const Message> batch);
  void submit(NodeId src, double t_queued, const Message& message);
  void submit_ns(NodeId src, Nanos t_queued, std::span<const Message> batch);

  // Run the bus up to t and return the deliveries (data and NACKs) with t_deliver in
  // (previous t, t], ordered by (t_deliver, creation). The span stays valid until the next
  // non-const call. A t that is not after now() or is past kMaxTimeNs returns nothing
  // (NaN, backwards, too late: counted in Stats::bad_times).
  // Work is bounded by the frames queued and pending, never by the size of the jump.
  std::span<const Delivery> advance_to(double t);
  std::span<const Delivery> advance_to_ns(Nanos t);

  Nanos now_ns() const noexcept;
  double now() const noexcept;
  // A time (> now) no later than the next delivery advance_to could return, if anything
  // is queued or in flight; for realtime timers.
  std::optional<Nanos> next_event_ns() const;
  std::size_t queue_depth(NodeId node) const noexcept;
  // Full-frame and NACK-frame durations at the current bitrate.
  Nanos frame_duration_ns() const noexcept;
  Nanos nack_duration_ns() const noexcept;

  // ---- results ----
  const Stats& stats() const;  // refreshed on each call; reference valid until next call
  std::span<const FrameRecord> trace() const noexcept;
  void clear_trace() noexcept;  // after writing rows out, for long realtime runs

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hannibal::bus
