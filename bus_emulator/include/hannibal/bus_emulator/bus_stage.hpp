// The bus as a stage of the one tick loop (lockstep/server.hpp): per tick k it offers each
// node the frames whose transfer ended in (t(k-1), t(k)], takes the frames each node writes
// in tick k (queued at t(k)), and runs the I²C model to t(k+1). Applies the scenario's and
// the run-time bus, partition and heal faults. The bus process runs it over DDS, the
// in-process mode directly.
#pragma once

#include <array>
#include <chrono>
#include <deque>
#include <filesystem>
#include <memory>
#include <span>

#include <nlohmann/json.hpp>

#include "hannibal/bus_emulator/bus_model.hpp"
#include "hannibal/bus_emulator/run_files.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/bus_frame.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::bus {

class BusStage final : public lockstep::Stage {
 public:
  // With an empty run_dir nothing is written.
  BusStage(const scenario::Scenario& s, std::filesystem::path run_dir);

  BusModel& model() noexcept { return model_; }
  // Opens bus.csv (the process does so once its peers are matched).
  void open_files();

  // Output of the current tick for node n (read after begin_tick): the frames as the
  // receiver sees them, with their status (timing is in the trace).
  std::span<const model::BusFrame> deliveries(NodeId n) const noexcept {
    return {batches_[n].data(), batch_len_[n]};
  }
  // Input of the current tick: what node `src` writes, queued at t.
  void accept(NodeId src, double t, std::span<const model::BusFrame> frames) noexcept;

  std::uint64_t deferred_batches() const noexcept { return deferred_batches_; }
  // Drains the trace and writes bus_stats.json (with `extra` keys) and bus_utilization.csv.
  void finish(bool complete, nlohmann::json extra = nlohmann::json::object());

  bool owns(const scenario::Fault& fault) const noexcept override;
  bool apply(const scenario::Fault& fault) noexcept override;
  void begin_tick(std::uint32_t k, double t, const lockstep::NodeSet& expected) noexcept override;
  void end_tick(std::uint32_t k, double t, const lockstep::NodeSet& present,
                bool last) noexcept override;
  std::uint32_t progress_every() const noexcept override { return 100; }

 private:
  BusModel model_;
  std::filesystem::path run_dir_;
  double tick_s_;
  std::unique_ptr<TraceCsvFile> trace_;
  std::array<bool, kNodeCount> partitioned_{};
  lockstep::NodeSet expected_;
  std::array<std::deque<Delivery>, kNodeCount> pending_;
  std::array<std::array<model::BusFrame, model::kMaxFramesPerTick>, kNodeCount> batches_{};
  std::array<std::size_t, kNodeCount> batch_len_{};
  std::uint64_t deferred_batches_ = 0;
  // bus.csv is written every progress_every() ticks or lockstep::kRunFileFlushInterval of
  // wall time, whichever comes first (the live viewer reads it as it grows).
  std::chrono::steady_clock::time_point last_drain_ = std::chrono::steady_clock::now();
};

}  // namespace hannibal::bus
