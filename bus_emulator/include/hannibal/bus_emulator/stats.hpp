// Statistics of a bus run: a plain struct (see stats_json.hpp for JSON).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "hannibal/bus_emulator/types.hpp"

namespace hannibal::bus {

// Percentiles from a log histogram with 1/256 relative resolution (max is exact).
struct LatencySummary {
  std::uint64_t count = 0;
  double mean_us = 0.0;
  double p50_us = 0.0;
  double p99_us = 0.0;
  double max_us = 0.0;
};

struct NodeStats {
  std::uint64_t submitted = 0;  // well-formed messages offered by this node
  std::uint64_t frames = 0;     // frames it put on the bus (NACKed ones included)
  std::uint64_t bits = 0;       // bit times of those frames
  double busy_s = 0.0;          // bus time they used (up to now)
  double utilization = 0.0;     // busy_s / sim_time_s
  std::uint64_t received = 0;   // data deliveries to this node (duplicates included)
  std::uint64_t nacked = 0;     // NACKs reported to this node (as sender)
  std::uint64_t dropped_queue = 0;
  std::uint64_t dropped_partition = 0;
  std::uint64_t dropped_absent = 0;
  std::uint64_t rejected = 0;
  std::uint64_t arbitration_losses = 0;
  std::size_t queue_depth = 0;  // now
  std::size_t max_queue_depth = 0;
};

// The traffic of one message class (model::MessageClass: inter-leg, sensor, command).
struct ClassStats {
  std::uint64_t submitted = 0;  // well-formed messages offered
  std::uint64_t frames = 0;     // frames on the bus
  std::uint64_t bits = 0;
  double busy_s = 0.0;
  double utilization = 0.0;  // busy_s / sim_time_s
  std::uint64_t duty_deferrals = 0;
  std::uint64_t guardian_deferrals = 0;
  std::uint64_t dropped = 0;  // never reached the bus: queue full, partitioned, absent sender
};

// Bus utilisation during one sim second [t_s, t_s + 1) (the last one may be partial: it is
// then the share of the elapsed part).
struct UtilizationSample {
  double t_s = 0.0;
  double total = 0.0;
  std::array<double, kNodeCount> per_node{};
};

struct Stats {
  double sim_time_s = 0.0;
  double busy_s = 0.0;
  double utilization = 0.0;      // busy_s / sim_time_s
  double max_window_duty = 0.0;  // highest busy share of any duty window seen (<= duty_cap)
  std::uint64_t bits = 0;        // bit times on the bus
  std::uint64_t frames = 0;      // frames on the bus (delivered, lost, corrupted, NACKed)
  std::uint64_t submitted = 0;   // every message offered, malformed ones included
  std::uint64_t delivered = 0;   // frames delivered to >= 1 receiver (corrupted ones included)
  std::uint64_t deliveries = 0;  // per-receiver data deliveries (duplicates included)
  std::uint64_t nacked = 0;
  std::uint64_t lost = 0;        // random + burst
  std::uint64_t lost_burst = 0;  // of which in a Gilbert–Elliott bad state
  std::uint64_t corrupted = 0;   // delivered with a flipped bit
  std::uint64_t corrupt_detected = 0;
  std::uint64_t duplicated = 0;  // frames delivered twice
  std::uint64_t dropped_queue = 0;
  std::uint64_t dropped_partition = 0;
  std::uint64_t dropped_absent = 0;
  std::uint64_t rejected = 0;
  // Messages that never reached their receiver, other than those nobody was there to
  // acknowledge (nacked); lost frames are in it, though their senders get a NACK:
  // lost + corrupt_detected + dropped_queue + dropped_partition + dropped_absent + rejected.
  std::uint64_t dropped = 0;
  std::uint64_t arbitration_losses = 0;
  std::uint64_t duty_deferrals = 0;  // frames whose start the duty cap delayed
  // Of those, frames the bus guardian delayed (their node had used its share of the window,
  // BusConfig::node_duty_share).
  std::uint64_t guardian_deferrals = 0;
  std::uint64_t late_submissions = 0;  // queued before "now": scheduled from now
  std::uint64_t bad_times = 0;  // advance_to with NaN/inf, going backwards or past kMaxTimeNs
  std::uint64_t rejected_configs = 0;  // apply() calls refused
  std::uint64_t trace_truncated = 0;   // rows not traced (Options::max_trace_records)
  std::size_t max_queue_depth = 0;
  LatencySummary latency;           // t_end - t_queued of every frame on the bus
  LatencySummary delivery_latency;  // t_deliver - t_queued of every data delivery
  std::array<NodeStats, kNodeCount> nodes{};
  std::array<ClassStats, model::kMessageClassCount> classes{};  // by model::MessageClass
  std::vector<UtilizationSample> per_second;
};

}  // namespace hannibal::bus
