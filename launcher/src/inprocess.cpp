#include "hannibal/launcher/inprocess.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "hannibal/bus_emulator/fault_schedule.hpp"
#include "hannibal/bus_emulator/run_files.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/physics_server/telemetry_csv.hpp"
#include "hannibal/physics_server/world.hpp"
#include "hannibal/transport/lockstep_server.hpp"

namespace hannibal::launcher {

namespace {

namespace ctl = hannibal::controller;
namespace ph = hannibal::physics;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kNodes = 7;  // 0 body, 1..6 legs

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The bus in the distributed hosting: exactly the bus process's per-tick data flow.
class InProcessBus {
 public:
  InProcessBus(const scenario::Scenario& s, bool trace)
      : model_(s.bus, bus::Options{.seed = s.seed, .trace = trace}), faults_(s) {}

  void begin_tick(double t, const std::array<bool, kNodes>& expected) {
    faults_.apply_due(model_, t);
    for (std::size_t n = 0; n < kNodes; ++n) model_.set_present(static_cast<bus::NodeId>(n), expected[n]);
  }

  void submit(std::size_t node, double t, std::span<const ctl::WireMessage> msgs) {
    std::array<bus::Message, ctl::kMaxMessagesPerTick> out{};
    std::size_t n = 0;
    for (const ctl::WireMessage& m : msgs) out[n++] = bus::Message{m.dst, m.wire, m.value};
    if (n > 0) model_.submit(static_cast<bus::NodeId>(node), t, std::span<const bus::Message>(out.data(), n));
  }

  // Runs to t and sorts the deliveries into per-node batches (at most 64 a tick, the rest
  // waits), as the bus process does.
  void advance_to(double t) {
    for (const bus::Delivery& d : model_.advance_to(t)) {
      if (d.to < kNodes) pending_[d.to].push_back(d);
    }
    for (std::size_t n = 0; n < kNodes; ++n) {
      batch_len_[n] = 0;
      while (!pending_[n].empty() && batch_len_[n] < ctl::kMaxMessagesPerTick) {
        const bus::Delivery& d = pending_[n].front();
        batches_[n][batch_len_[n]++] = ctl::WireMessage{d.src, d.dst, d.wire, d.value};
        pending_[n].pop_front();
      }
    }
  }

  std::span<const ctl::WireMessage> delivered(std::size_t node) const {
    return {batches_[node].data(), batch_len_[node]};
  }
  bus::BusModel& model() { return model_; }

 private:
  bus::BusModel model_;
  bus::FaultSchedule faults_;
  std::array<std::deque<bus::Delivery>, kNodes> pending_;
  std::array<std::array<ctl::WireMessage, ctl::kMaxMessagesPerTick>, kNodes> batches_{};
  std::array<std::size_t, kNodes> batch_len_{};
};

}  // namespace

InProcessResult run_inprocess(const scenario::Scenario& s, const InProcessOptions& o) {
  InProcessResult result;
  const auto wall0 = Clock::now();
  ctl::ControllerParams params;
  params.stage_s = s.controller.stage_s;
  params.tick_s = s.controller.tick_ms / 1000.0;
  params.stride_m = s.controller.stride_m;
  const double tick_s = params.tick_s;
  const auto total_ticks = static_cast<std::uint32_t>(std::llround(s.duration_s / tick_s));
  const bool write = !o.out_dir.empty();

  ph::World world(model::kHannibal, s.physics, s.terrain, s.seed);
  std::unique_ptr<ph::TelemetryCsv> telemetry;
  std::unique_ptr<bus::TraceCsvFile> trace;
  if (write) {
    std::filesystem::create_directories(o.out_dir);
    telemetry = std::make_unique<ph::TelemetryCsv>(o.out_dir / "telemetry.csv");
  }

  const bool distributed = o.hosting == Hosting::distributed;
  // Distributed: one node per host. Centralised: one network for all hosts, cross-host
  // wires delivered within the tick, the bus untouched.
  std::unique_ptr<ctl::BodyNode> body;
  std::array<std::unique_ptr<ctl::LegNode>, 6> legs;
  behavior::Network central;
  behavior::Context central_ctx;
  std::unique_ptr<ctl::BodyIo> central_body_io;
  std::array<std::unique_ptr<ctl::LegIo>, 6> central_leg_io;
  std::unique_ptr<InProcessBus> bus;
  if (distributed) {
    body = std::make_unique<ctl::BodyNode>(params);
    for (std::size_t i = 0; i < 6; ++i) legs[i] = std::make_unique<ctl::LegNode>(params, std::string(ctl::kLegHosts[i]));
    result.afsm_count = body->network().afsm_count();
    for (const auto& l : legs) result.afsm_count += l->network().afsm_count();
    bus = std::make_unique<InProcessBus>(s, write);
    if (write) trace = std::make_unique<bus::TraceCsvFile>(o.out_dir / "bus.csv");
  } else {
    central = ctl::build_centralised(params, behavior::CrossHostWires::immediate);
    central_ctx = central.make_context();
    central_body_io = std::make_unique<ctl::BodyIo>(central);
    for (std::size_t i = 0; i < 6; ++i) central_leg_io[i] = std::make_unique<ctl::LegIo>(central, ctl::kLegHosts[i]);
    result.afsm_count = central.afsm_count();
  }

  const std::vector<scenario::AbsenceWindow> away = scenario::absence_windows(s);
  scenario::CommandTimeline timeline(s);
  std::array<bool, kNodes> was_away{};
  ph::ControllerState state;
  std::size_t next_fault = 0;
  std::array<behavior::SensorInput, 64> central_sensors{};

  for (std::uint32_t k = 0;; ++k) {
    const double t = static_cast<double>(k) * tick_s;
    while (next_fault < s.faults.size() && s.faults[next_fault].t <= t + 1e-9) {
      const scenario::Fault& f = s.faults[next_fault++];
      if (f.action == scenario::FaultAction::sensor || f.action == scenario::FaultAction::joint) world.apply_fault(f);
    }
    std::array<bool, kNodes> expected{};
    for (std::size_t n = 0; n < kNodes; ++n) {
      const bool is_away = scenario::is_away(away, transport::controller_process(n), t);
      // A node that comes back was restarted (fresh state) or resumed (state kept).
      if (!is_away && was_away[n] && distributed) {
        bool restarted = false;
        for (const auto& f : s.faults) {
          if (f.action == scenario::FaultAction::restart && f.target == transport::controller_process(n) && std::abs(f.t - t) < tick_s) {
            restarted = true;
          }
        }
        if (restarted) {
          if (n == 0) body->reset();
          else legs[n - 1]->reset();
        }
      }
      was_away[n] = is_away;
      expected[n] = !is_away;
    }

    const auto c0 = Clock::now();
    state.present_mask = 0;
    const scenario::TimelineStep due = timeline.advance_to(t);
    if (distributed) {
      bus->begin_tick(t, expected);
      for (std::size_t n = 0; n < kNodes; ++n) {
        if (!expected[n]) continue;
        state.present_mask |= 1u << n;
        if (n == 0) {
          const ph::BodySensors b = world.body_sensors();
          const ctl::BodyCommandOut out =
              body->step(t, {b.pitch, b.roll}, {due.stages, due.direction, due.turn}, bus->delivered(0));
          world.set_body_command({out.spine_target, out.spine_max_velocity, out.spine_max_force});
          state.stages = out.stages;
        } else {
          const int leg = static_cast<int>(n) - 1;
          const ph::LegSensors ls = world.leg_sensors(leg);
          const ctl::LegCommandOut out =
              legs[n - 1]->step(t, {ls.angle[0], ls.angle[1], ls.angle[2], ls.load, ls.horizontal_force, ls.ankle},
                                bus->delivered(n));
          ph::LegCommand cmd;
          for (std::size_t j = 0; j < 3; ++j) {
            cmd.target[j] = out.target[j];
            cmd.max_velocity[j] = out.max_velocity[j];
            cmd.max_force[j] = out.max_force[j];
          }
          world.set_leg_command(leg, cmd);
          state.clock[static_cast<std::size_t>(leg)] = out.clock;
          state.recovery[static_cast<std::size_t>(leg)] = out.recovery;
        }
      }
      const auto b0 = Clock::now();
      result.controller_s += std::chrono::duration<double>(b0 - c0).count();
      for (std::size_t n = 0; n < kNodes; ++n) {
        if (!expected[n]) continue;
        bus->submit(n, t, n == 0 ? body->transmit() : legs[n - 1]->transmit());
      }
      bus->advance_to(static_cast<double>(k + 1) * tick_s);
      if (trace && k % 100 == 0) trace->drain(bus->model());
      result.bus_s += seconds_since(b0);
    } else {
      // One network: every host's sensors in one step.
      std::size_t n = 0;
      const ph::BodySensors b = world.body_sensors();
      for (const auto& in : central_body_io->with_commands({b.pitch, b.roll}, due.stages, due.direction, due.turn)) {
        central_sensors[n++] = in;
      }
      for (std::size_t i = 0; i < 6; ++i) {
        const ph::LegSensors ls = world.leg_sensors(static_cast<int>(i));
        for (const auto& in : central_leg_io[i]->sensors(
                 {ls.angle[0], ls.angle[1], ls.angle[2], ls.load, ls.horizontal_force, ls.ankle})) {
          central_sensors[n++] = in;
        }
      }
      const behavior::Duration dt = behavior::seconds(t) - central_ctx.time();
      central.step(central_ctx, dt.count() > 0 ? dt : behavior::Duration::zero(),
                   {.bus = {}, .sensors = {central_sensors.data(), n}});
      const model::RobotModel& m = params.model;
      world.set_body_command({central_body_io->spine_target(central_ctx), m.spine.max_velocity, m.spine.max_force});
      state.stages = central_body_io->stages(central_ctx);
      for (std::size_t i = 0; i < 6; ++i) {
        const ctl::LegTargets lt = central_leg_io[i]->targets(central_ctx);
        ph::LegCommand cmd;
        if (central_leg_io[i]->has_targets(central_ctx)) {
          cmd.target = {lt.lift, lt.swing, lt.extension};
        } else {
          cmd.target = world.leg_sensors(static_cast<int>(i)).angle;
        }
        for (std::size_t j = 0; j < 3; ++j) {
          cmd.max_velocity[j] = m.limits(j).max_velocity;
          cmd.max_force[j] = m.limits(j).max_force;
        }
        world.set_leg_command(static_cast<int>(i), cmd);
        state.clock[i] = lt.clock;
        state.recovery[i] = lt.recovery;
      }
      state.present_mask = 0x7f;
      result.controller_s += seconds_since(c0);
    }
    for (std::size_t n = 0; n < kNodes; ++n) world.set_node_absent(n == 0 ? ph::kBodyNode : static_cast<int>(n) - 1, !expected[n]);
    if (telemetry) telemetry->write(t, world.telemetry(), state);
    if (k >= total_ticks) break;
    const auto p0 = Clock::now();
    world.step_tick(tick_s);
    result.physics_s += seconds_since(p0);
  }
  result.ticks = world.ticks();
  result.sim_time_s = world.sim_time();
  result.wall_time_s = seconds_since(wall0);
  if (bus) result.bus_frames = bus->model().stats().frames;
  if (write) {
    telemetry.reset();
    if (bus) {
      if (trace) trace->drain(bus->model());
      trace.reset();
      const bus::Stats& st = bus->model().stats();
      bus::write_stats_json(o.out_dir / "bus_stats.json", st, {{"complete", true}, {"frame_bits", bus::kFrameBits}});
      bus::write_utilization_csv(o.out_dir / "bus_utilization.csv", st);
    }
    nlohmann::json stats = {{"complete", true},
                            {"ticks", world.ticks()},
                            {"physics_steps", world.physics_steps()},
                            {"sim_time_s", world.sim_time()},
                            {"wall_time_s", result.wall_time_s},
                            {"deadline_misses", 0},
                            {"rejected_commands", world.rejected_commands()},
                            {"hosting", distributed ? "distributed" : "centralised"}};
    std::ofstream(o.out_dir / "physics_stats.json") << stats.dump(2) << "\n";
  }
  return result;
}

}  // namespace hannibal::launcher
