#include "hannibal/physics_server/telemetry_rows.hpp"

namespace hannibal::physics {

TelemetryRows::TelemetryRows(RowSink* out) : out_(out), rows_(kMaxWaitingRows) {
  for (NodeReports& n : nodes_) n.queue.resize(kMaxWaitingRows);
}

void TelemetryRows::report(model::NodeId node, const ControllerReport& r) noexcept {
  if (!model::is_node(node)) return;
  NodeReports& n = nodes_[node];
  if (n.count == n.queue.size()) {
    n.current = n.queue[n.head];  // out of turn, but nothing is lost for later rows
    n.current_tick = n.current.tick;
    n.head = (n.head + 1) % n.queue.size();
    --n.count;
    ++overflowed_;
  }
  n.queue[(n.head + n.count) % n.queue.size()] = r;
  ++n.count;
  if (static_cast<std::int64_t>(r.tick) > n.newest) n.newest = r.tick;
  write_complete();
}

void TelemetryRows::command(model::NodeId node, std::uint32_t report_tick) noexcept {
  if (model::is_node(node)) nodes_[node].named = report_tick;
}

void TelemetryRows::row(double t, const Telemetry& tel, unsigned present_mask) noexcept {
  if (count_ == rows_.size()) write_oldest();
  Row& r = rows_[(head_ + count_) % rows_.size()];
  r.t = t;
  r.tel = tel;
  r.present_mask = present_mask;
  for (std::size_t n = 0; n < model::kNodeCount; ++n) r.needs[n] = nodes_[n].named;
  ++count_;
  write_complete();
}

bool TelemetryRows::ready(const Row& row) const noexcept {
  for (std::size_t n = 0; n < model::kNodeCount; ++n) {
    if (row.needs[n] != kNone && nodes_[n].newest < row.needs[n]) return false;
  }
  return true;
}

void TelemetryRows::write_oldest() noexcept {
  const Row& row = rows_[head_];
  bool exact = true;
  ControllerState c;
  for (std::size_t i = 0; i < model::kNodeCount; ++i) {
    NodeReports& n = nodes_[i];
    // The report the node's command named is the newest one at or before it.
    while (n.count > 0 && row.needs[i] != kNone &&
           static_cast<std::int64_t>(n.queue[n.head].tick) <= row.needs[i]) {
      n.current = n.queue[n.head];
      n.current_tick = n.current.tick;
      n.head = (n.head + 1) % n.queue.size();
      --n.count;
    }
    if (row.needs[i] != kNone && n.current_tick != row.needs[i]) exact = false;
    const auto node = static_cast<model::NodeId>(i);
    if (const auto leg = model::leg_index(node)) {
      const auto l = static_cast<std::size_t>(*leg);
      c.clock[l] = n.current.clock;
      c.recovery[l] = n.current.recovery;
      c.behaviours[l] = n.current.behaviours;
    } else {
      c.stages = n.current.stages;
      c.body_behaviours = n.current.behaviours;
    }
  }
  if (!exact) ++incomplete_;
  c.present_mask = row.present_mask;
  if (out_ != nullptr) out_->write(row.t, row.tel, c);
  head_ = (head_ + 1) % rows_.size();
  --count_;
}

void TelemetryRows::write_complete() noexcept {
  while (count_ > 0 && ready(rows_[head_])) write_oldest();
}

std::size_t TelemetryRows::flush_all() noexcept {
  const std::uint64_t before = incomplete_;
  while (count_ > 0) write_oldest();
  return static_cast<std::size_t>(incomplete_ - before);
}

}  // namespace hannibal::physics
