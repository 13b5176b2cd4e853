// The telemetry rows of a run, joined with the controllers' reports. Physics has the state
// of tick k as soon as it has stepped; each controller's part of row k (its oscillator clock,
// recovery, M and active behaviours) comes on the node's own report topic, written only when
// it changes. A node's command of tick k names its newest report, so row k is complete once
// physics holds, for every node that has commanded, the report its last command named; rows
// wait here until then and are written in tick order. What is written therefore does not
// depend on arrival order, and cluster and in-process runs give the same bytes.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "hannibal/model/node.hpp"
#include "hannibal/physics_server/telemetry_csv.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hannibal::physics {

// A controller's state for the telemetry rows from `tick` on.
struct ControllerReport {
  std::uint32_t tick = 0;
  int clock = 0;            // legs: oscillator clock 1..M (0 while standing)
  bool recovery = false;    // legs: recovery phase excited (figure 10 waveform)
  int stages = 0;           // body: M broadcast by the speed agent
  unsigned behaviours = 0;  // active behaviours (a bit mask, logged as is)
};

class TelemetryRows {
 public:
  // Rows that may wait for reports; when full, the oldest is written with the reports at hand.
  static constexpr std::size_t kMaxWaitingRows = 256;

  // `out` may be null (nothing is written); it must outlive this object.
  explicit TelemetryRows(RowSink* out);

  // A report of `node`, in the order the node wrote them.
  void report(model::NodeId node, const ControllerReport& r) noexcept;
  // The node's command counted at this tick names its newest report.
  void command(model::NodeId node, std::uint32_t report_tick) noexcept;
  // The physics state of the tick whose commands have just been counted; written now if
  // complete, else when its reports arrive.
  void row(double t, const Telemetry& tel, unsigned present_mask) noexcept;

  std::size_t waiting() const noexcept { return count_; }
  // At the end of the run: writes the waiting rows with the reports at hand; returns how
  // many were incomplete.
  std::size_t flush_all() noexcept;
  // Rows written without the exact report their node's command named (a full queue, the end
  // of the run, or a report that never came while later ones did).
  std::uint64_t incomplete_rows() const noexcept { return incomplete_; }
  // Reports that arrived when the node's queue was full (applied at once, out of turn).
  std::uint64_t overflowed_reports() const noexcept { return overflowed_; }

 private:
  static constexpr std::int64_t kNone = -1;
  struct Row {
    double t = 0.0;
    Telemetry tel{};
    unsigned present_mask = 0;
    std::array<std::int64_t, model::kNodeCount> needs{};  // report tick per node, kNone: none
  };
  // Reports received and not yet applied to a written row, oldest first.
  struct NodeReports {
    std::vector<ControllerReport> queue;  // a ring of kMaxWaitingRows
    std::size_t head = 0;
    std::size_t count = 0;
    std::int64_t newest = kNone;        // tick of the newest report received
    std::int64_t named = kNone;         // tick named by the node's last counted command
    ControllerReport current{};         // what the last written row showed
    std::int64_t current_tick = kNone;  // its tick (kNone: no report applied yet)
  };

  // Every report the row needs has arrived, or a later one from its node (then it never will).
  bool ready(const Row& row) const noexcept;
  void write_oldest() noexcept;
  void write_complete() noexcept;

  RowSink* out_;
  std::vector<Row> rows_;  // a ring of kMaxWaitingRows
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  std::array<NodeReports, model::kNodeCount> nodes_;
  std::uint64_t incomplete_ = 0;
  std::uint64_t overflowed_ = 0;
};

}  // namespace hannibal::physics
