// Physics as a stage of the one tick loop (lockstep/server.hpp): per tick k it offers the
// sensor frames of tick k, takes the seven commands of tick k, records the telemetry row of
// tick k (joined with the controllers' reports, telemetry_rows.hpp), and steps the world to
// t(k+1). With `lockstep.actuation_delay_ticks` 0 that step
// is driven by the commands of tick k, so it waits for them (end_tick); with 1 it is driven
// by those of tick k-1 and runs while the nodes compute (overlap_tick). The physics process
// runs it over DDS, the in-process mode directly; both therefore compute the same bytes.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>

#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/physics_server/telemetry_csv.hpp"
#include "hannibal/physics_server/telemetry_rows.hpp"
#include "hannibal/physics_server/world.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::physics {

class PhysicsStage final : public lockstep::Stage {
 public:
  // With an empty run_dir nothing is written.
  PhysicsStage(const scenario::Scenario& s, std::filesystem::path run_dir);

  World& world() noexcept { return world_; }
  const World& world() const noexcept { return world_; }
  // Opens telemetry.csv (the process does so once its peers are matched).
  void open_files();

  // Outputs of the current tick (read after begin_tick).
  const LegSensors& leg_sensors(int leg) const noexcept {
    return leg_sensors_[static_cast<std::size_t>(leg)];
  }
  const BodySensors& body_sensors() const noexcept { return body_sensors_; }
  // Inputs of the current tick: each node's command, naming its newest report.
  CommandStatus accept_leg(model::NodeId node, const LegCommand& cmd,
                           std::uint32_t report_tick) noexcept;
  CommandStatus accept_body(const BodyCommand& cmd, std::uint32_t report_tick) noexcept;
  // A controller's report, whenever it arrives (in the node's writing order).
  void accept_report(model::NodeId node, const ControllerReport& report) noexcept;
  // Telemetry rows still waiting for a report.
  std::size_t rows_waiting() const noexcept { return rows_.waiting(); }

  double distance() const noexcept { return last_x_; }
  // Closes telemetry and writes physics_stats.json (with the tick lateness of a realtime run).
  // `departures`: the controllers that left unannounced; `injected`: the run-time faults
  // physics applied (both from lockstep::LockstepServer).
  void finish(bool complete, double wall_s, std::uint64_t deadline_misses,
              std::string_view hosting = {},
              const std::optional<lockstep::TickLateness>& lateness = std::nullopt,
              std::span<const lockstep::Departure> departures = {},
              std::span<const lockstep::InjectedFault> injected = {});

  bool owns(const scenario::Fault& fault) const noexcept override;
  bool apply(const scenario::Fault& fault) noexcept override;
  void begin_tick(std::uint32_t k, double t, const lockstep::NodeSet& expected) noexcept override;
  void overlap_tick(std::uint32_t k, double t, bool last) noexcept override;
  void end_tick(std::uint32_t k, double t, const lockstep::NodeSet& present,
                bool last) noexcept override;
  std::uint32_t progress_every() const noexcept override { return 10; }

 private:
  void log_rejected(std::uint32_t k, std::string_view who, CommandStatus st) noexcept;
  CommandStatus apply_leg(model::NodeId node, const LegCommand& cmd) noexcept;
  CommandStatus apply_body(const BodyCommand& cmd) noexcept;
  void apply_presence(const lockstep::NodeSet& present) noexcept;
  void record(double t, const Telemetry& tel, const lockstep::NodeSet& present) noexcept;

  // The commands of the last tick, held for the next step (actuation delay 1).
  struct Pending {
    std::array<LegCommand, model::kNumLegs> leg{};
    std::array<bool, model::kNumLegs> has_leg{};
    BodyCommand body{};
    bool has_body = false;
    lockstep::NodeSet present = lockstep::NodeSet().set();
  };

  World world_;
  std::filesystem::path run_dir_;
  double tick_s_;
  std::unique_ptr<TelemetryCsv> telemetry_;
  TelemetryRows rows_{nullptr};
  std::array<LegSensors, model::kNumLegs> leg_sensors_{};
  BodySensors body_sensors_{};
  int actuation_delay_ticks_;
  Pending pending_;
  Telemetry tick_telemetry_{};  // the state at t(k), taken before the overlapped step
  std::uint32_t tick_ = 0;
  int rejected_logged_ = 0;
  double last_x_ = 0.0;
};

}  // namespace hannibal::physics
