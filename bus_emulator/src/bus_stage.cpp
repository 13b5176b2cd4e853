#include "hannibal/bus_emulator/bus_stage.hpp"

#include <spdlog/spdlog.h>

namespace hannibal::bus {

BusStage::BusStage(const scenario::Scenario& s, std::filesystem::path run_dir)
    : model_(s.bus, Options{.seed = s.seed, .trace = !run_dir.empty()}),
      run_dir_(std::move(run_dir)),
      tick_s_(s.controller.tick_ms / 1000.0) {
  for (const std::string& p : s.bus.partition) {
    if (auto n = node_from_name(p); n && is_node(*n)) partitioned_[*n] = true;
  }
}

void BusStage::open_files() {
  if (!run_dir_.empty()) trace_ = std::make_unique<TraceCsvFile>(run_dir_ / "bus.csv");
}

bool BusStage::owns(const scenario::Fault& f) const noexcept {
  using A = scenario::FaultAction;
  return f.action == A::bus || f.action == A::partition || f.action == A::heal;
}

bool BusStage::apply(const scenario::Fault& f) noexcept {
  if (f.action == scenario::FaultAction::bus) {
    scenario::BusConfig c = model_.config();
    for (const scenario::BusKnob& k : scenario::kBusKnobs) {
      if (const auto& v = f.*k.fault) c.*k.config = *v;
    }
    return model_.apply(c);
  }
  const auto n = node_from_name(f.target);
  if (!n || !is_node(*n)) return false;
  partitioned_[*n] = f.action == scenario::FaultAction::partition;
  return true;
}

void BusStage::begin_tick(std::uint32_t /*k*/, double /*t*/,
                          const lockstep::NodeSet& expected) noexcept {
  // Partitions are ours, not the configuration's (a knob change re-reads its list).
  for (std::size_t n = 0; n < kNodeCount; ++n)
    model_.set_partitioned(static_cast<NodeId>(n), partitioned_[n]);
  // Presence first: a node that is back this tick may transmit this tick.
  for (std::size_t n = 0; n < kNodeCount; ++n)
    model_.set_present(static_cast<NodeId>(n), expected[n]);
  expected_ = expected;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    std::size_t len = 0;
    while (!pending_[n].empty() && len < batches_[n].size()) {
      const Delivery& d = pending_[n].front();
      batches_[n][len++] = model::BusFrame{d.src, d.dst, d.wire, d.value, d.status};
      pending_[n].pop_front();
    }
    if (!pending_[n].empty()) ++deferred_batches_;  // the rest waits a tick
    batch_len_[n] = len;
  }
}

void BusStage::accept(NodeId src, double t, std::span<const model::BusFrame> frames) noexcept {
  std::array<Message, model::kMaxFramesPerTick> msgs{};
  std::size_t count = 0;
  for (const model::BusFrame& f : frames) {
    if (count == msgs.size()) break;
    msgs[count++] = Message{f.dst, f.wire, f.value};
  }
  if (count > 0) model_.submit(src, t, std::span<const Message>(msgs.data(), count));
}

void BusStage::end_tick(std::uint32_t k, double /*t*/, const lockstep::NodeSet& present,
                        bool /*last*/) noexcept {
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (expected_[n] && !present[n]) model_.set_present(static_cast<NodeId>(n), false);
  }
  for (const Delivery& d : model_.advance_to(static_cast<double>(k + 1) * tick_s_)) {
    if (d.to < kNodeCount) pending_[d.to].push_back(d);
  }
  if (trace_) {
    const auto now = std::chrono::steady_clock::now();
    if (k % progress_every() == 0 || now - last_drain_ >= lockstep::kRunFileFlushInterval) {
      trace_->drain(model_);
      last_drain_ = now;
    }
  }
}

void BusStage::finish(bool complete, nlohmann::json extra) {
  if (trace_) trace_->drain(model_);
  trace_.reset();
  if (run_dir_.empty()) return;
  extra["complete"] = complete;
  extra["deferred_delivery_batches"] = deferred_batches_;
  extra["frame_bits"] = kFrameBits;
  const Stats& st = model_.stats();
  write_stats_json(run_dir_ / "bus_stats.json", st, extra);
  write_utilization_csv(run_dir_ / "bus_utilization.csv", st);
}

}  // namespace hannibal::bus
