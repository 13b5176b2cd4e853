#include "hannibal/physics_server/physics_stage.hpp"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace hannibal::physics {

PhysicsStage::PhysicsStage(const scenario::Scenario& s, std::filesystem::path run_dir)
    : world_(model::kHannibal, s.physics, s.terrain, s.seed),
      run_dir_(std::move(run_dir)),
      tick_s_(s.controller.tick_ms / 1000.0),
      actuation_delay_ticks_(s.lockstep.actuation_delay_ticks) {
  // Checked once here, so that World::step_tick cannot refuse a tick (TickStatus) later.
  if (!(std::isfinite(tick_s_) && tick_s_ > 0.0)) {
    throw std::invalid_argument(fmt::format(
        "controller.tick_ms: {} is not a positive number of milliseconds", s.controller.tick_ms));
  }
}

void PhysicsStage::open_files() {
  if (run_dir_.empty()) return;
  telemetry_ = std::make_unique<TelemetryCsv>(run_dir_ / "telemetry.csv");
  rows_ = TelemetryRows(telemetry_.get());
}

bool PhysicsStage::owns(const scenario::Fault& f) const noexcept {
  return f.action == scenario::FaultAction::sensor || f.action == scenario::FaultAction::joint;
}

bool PhysicsStage::apply(const scenario::Fault& f) noexcept {
  return world_.apply_fault(f);
}

void PhysicsStage::begin_tick(std::uint32_t k, double /*t*/,
                              const lockstep::NodeSet& /*expected*/) noexcept {
  tick_ = k;
  leg_sensors_ = world_.leg_sensor_frames();
  body_sensors_ = world_.body_sensors();
}

void PhysicsStage::log_rejected(std::uint32_t k, std::string_view who, CommandStatus st) noexcept {
  if (st != CommandStatus::accepted && rejected_logged_++ < 20) {
    spdlog::warn("tick {}: {} command rejected: {}", k, who, to_string(st));
  }
}

CommandStatus PhysicsStage::apply_leg(model::NodeId node, const LegCommand& cmd) noexcept {
  const auto leg = model::leg_index(node);
  if (!leg) return CommandStatus::bad_node;
  const CommandStatus st = world_.set_leg_command(*leg, cmd);
  log_rejected(tick_, model::node_name(node), st);
  return st;
}

CommandStatus PhysicsStage::apply_body(const BodyCommand& cmd) noexcept {
  const CommandStatus st = world_.set_body_command(cmd);
  log_rejected(tick_, "body", st);
  return st;
}

void PhysicsStage::apply_presence(const lockstep::NodeSet& present) noexcept {
  for (std::size_t n = 0; n < model::kNodeCount; ++n)
    world_.set_node_absent(static_cast<model::NodeId>(n), !present[n]);
}

void PhysicsStage::accept_report(model::NodeId node, const ControllerReport& report) noexcept {
  rows_.report(node, report);
}

CommandStatus PhysicsStage::accept_leg(model::NodeId node, const LegCommand& cmd,
                                       std::uint32_t report_tick) noexcept {
  const auto leg = model::leg_index(node);
  if (!leg) return CommandStatus::bad_node;
  const auto i = static_cast<std::size_t>(*leg);
  rows_.command(node, report_tick);
  if (actuation_delay_ticks_ == 0) return apply_leg(node, cmd);
  pending_.leg[i] = cmd;  // checked when it takes effect, at the next step
  pending_.has_leg[i] = true;
  return CommandStatus::accepted;
}

CommandStatus PhysicsStage::accept_body(const BodyCommand& cmd,
                                        std::uint32_t report_tick) noexcept {
  rows_.command(model::kBodyNode, report_tick);
  if (actuation_delay_ticks_ == 0) return apply_body(cmd);
  pending_.body = cmd;
  pending_.has_body = true;
  return CommandStatus::accepted;
}

void PhysicsStage::overlap_tick(std::uint32_t /*k*/, double /*t*/, bool last) noexcept {
  if (actuation_delay_ticks_ == 0) return;
  tick_telemetry_ = world_.telemetry();
  // The commands of tick k-1 (and who sent them) drive the step from t(k) to t(k+1).
  apply_presence(pending_.present);
  for (int leg = 0; leg < model::kNumLegs; ++leg) {
    const auto i = static_cast<std::size_t>(leg);
    if (pending_.has_leg[i]) apply_leg(model::leg_node(leg), pending_.leg[i]);
    pending_.has_leg[i] = false;
  }
  if (pending_.has_body) apply_body(pending_.body);
  pending_.has_body = false;
  if (!last) (void)world_.step_tick(tick_s_);  // tick_s_ checked at construction
}

void PhysicsStage::record(double t, const Telemetry& tel,
                          const lockstep::NodeSet& present) noexcept {
  rows_.row(t, tel, static_cast<unsigned>(present.to_ulong()));
  last_x_ = tel.x;
}

void PhysicsStage::end_tick(std::uint32_t /*k*/, double t, const lockstep::NodeSet& present,
                            bool last) noexcept {
  if (actuation_delay_ticks_ != 0) {
    // Already stepped (overlap_tick); the commands just taken act from the next tick.
    record(t, tick_telemetry_, present);
    pending_.present = present;
    return;
  }
  apply_presence(present);
  record(t, world_.telemetry(), present);
  if (!last) (void)world_.step_tick(tick_s_);  // tick_s_ checked at construction
}

void PhysicsStage::finish(bool complete, double wall_s, std::uint64_t deadline_misses,
                          std::string_view hosting,
                          const std::optional<lockstep::TickLateness>& lateness,
                          std::span<const lockstep::Departure> departures,
                          std::span<const lockstep::InjectedFault> injected) {
  rows_.flush_all();
  const std::uint64_t rows_incomplete = rows_.incomplete_rows();
  const std::uint64_t reports_overflowed = rows_.overflowed_reports();
  if (rows_incomplete > 0 || reports_overflowed > 0)
    spdlog::warn(
        "{} telemetry rows written without their controllers' reports, {} reports applied out "
        "of turn (a full queue)",
        rows_incomplete, reports_overflowed);
  rows_ = TelemetryRows(nullptr);
  telemetry_.reset();
  if (run_dir_.empty()) return;
  nlohmann::json stats = {{"complete", complete},
                          {"ticks", world_.ticks()},
                          {"physics_steps", world_.physics_steps()},
                          {"sim_time_s", world_.sim_time()},
                          {"wall_time_s", wall_s},
                          {"deadline_misses", deadline_misses},
                          {"rejected_commands", world_.rejected_commands()},
                          {"incomplete_telemetry_rows", rows_incomplete},
                          {"overflowed_telemetry_reports", reports_overflowed}};
  if (!hosting.empty()) stats["hosting"] = hosting;
  nlohmann::json left = nlohmann::json::array();
  for (const lockstep::Departure& d : departures) {
    nlohmann::json j = {{"node", model::node_name(d.node)},
                        {"process", model::process_name(d.node)},
                        {"tick", d.tick},
                        {"t", d.t},
                        {"how", d.how},
                        {"waited_ms", d.waited_ms},
                        {"wall_time", d.wall_time}};
    // From the launcher's reaping of the process to physics' marking it absent.
    if (d.exit_wall_time > 0) j["announce_latency_ms"] = 1000.0 * (d.wall_time - d.exit_wall_time);
    left.push_back(std::move(j));
  }
  stats["departures"] = std::move(left);
  stats["injected_faults"] = lockstep::injected_faults_json(injected);
  if (lateness) {
    const auto us = [](const lockstep::LatenessSummary& l) {
      return nlohmann::json{
          {"ticks", l.ticks}, {"p50", l.p50_us}, {"p99", l.p99_us}, {"max", l.max_us}};
    };
    stats["tick_lateness_us"] = us(lateness->start);
    stats["wake_lateness_us"] = us(lateness->wake);
    nlohmann::json late = nlohmann::json::object();
    for (std::size_t n = 0; n < model::kNodeCount; ++n) {
      late[std::string(model::process_name(static_cast<model::NodeId>(n)))] =
          lateness->late_by_node[n];
    }
    stats["late_ticks_by_process"] = std::move(late);
    nlohmann::json response = nlohmann::json::object();
    for (std::size_t n = 0; n < model::kNodeCount; ++n) {
      response[std::string(model::process_name(static_cast<model::NodeId>(n)))] =
          us(lateness->response_by_node[n]);
    }
    stats["response_us_by_process"] = std::move(response);
    // When the misses happened, to line them up with the machine's records, and what the
    // machine took from the loop meanwhile.
    nlohmann::json ticks = nlohmann::json::array();
    for (const lockstep::LateTick& lt : lateness->late_ticks) {
      nlohmann::json nodes = nlohmann::json::array();
      for (std::size_t n = 0; n < model::kNodeCount; ++n) {
        if ((lt.late_nodes >> n) & 1U)
          nodes.push_back(model::process_name(static_cast<model::NodeId>(n)));
      }
      ticks.push_back({{"tick", lt.tick},
                       {"t", static_cast<double>(lt.tick) * tick_s_},
                       {"late", std::move(nodes)},
                       {"start_lateness_us", lt.start_us},
                       {"wake_lateness_us", lt.wake_us}});
    }
    stats["late_ticks"] = std::move(ticks);
    stats["late_ticks_total"] = lateness->late_ticks_total;
    stats["realtime_origin_epoch_s"] = lateness->origin_epoch_s;
    stats["host_steal_s"] = lateness->interference.steal_s
                                ? nlohmann::json(*lateness->interference.steal_s)
                                : nlohmann::json(nullptr);
    stats["loop_involuntary_switches"] = lateness->interference.involuntary_switches;
  }
  std::ofstream(run_dir_ / "physics_stats.json") << stats.dump(2) << "\n";
}

}  // namespace hannibal::physics
