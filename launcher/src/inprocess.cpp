#include "hannibal/launcher/inprocess.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <memory>

#include "hannibal/bus_emulator/bus_stage.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/params.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/physics_server/physics_stage.hpp"

namespace hannibal::launcher {

namespace {

namespace ctl = hannibal::controller;
namespace ph = hannibal::physics;
namespace md = hannibal::model;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// True if `node` comes back at t by a restart (fresh state) rather than a resume.
bool restarted_at(const scenario::Scenario& s, md::NodeId node, double t, double tick_s) {
  for (const scenario::Fault& f : s.faults) {
    if (f.action == scenario::FaultAction::restart && f.target == md::process_name(node) &&
        std::abs(f.t - t) < tick_s) {
      return true;
    }
  }
  return false;
}

ph::LegCommand leg_command(const ctl::LegCommandOut& out) {
  ph::LegCommand cmd;
  for (std::size_t j = 0; j < 3; ++j) {
    cmd.target[j] = out.target[j];
    cmd.max_velocity[j] = out.max_velocity[j];
    cmd.max_force[j] = out.max_force[j];
  }
  return cmd;
}

ctl::LegReadings readings(const ph::LegSensors& s) {
  return {s.angle[0], s.angle[1], s.angle[2], s.load, s.horizontal_force, s.ankle};
}

// The seven networks of the distributed hosting, each fed what the cluster's node process
// would receive: its sensor frame and its delivery batch of tick k.
class DistributedControllers {
 public:
  explicit DistributedControllers(const ctl::ControllerParams& params) : body_(params) {
    for (int i = 0; i < md::kNumLegs; ++i) {
      legs_[static_cast<std::size_t>(i)] = std::make_unique<ctl::LegNode>(
          params, std::string(md::kLegNames[static_cast<std::size_t>(i)]));
    }
  }
  std::size_t afsm_count() const {
    std::size_t n = body_.network().afsm_count();
    for (const auto& l : legs_) n += l->network().afsm_count();
    return n;
  }
  void reset(md::NodeId node) {
    if (node == md::kBodyNode)
      body_.reset();
    else
      legs_[static_cast<std::size_t>(node - 1)]->reset();
  }

  void step(std::uint32_t k, double t, const lockstep::NodeSet& expected,
            const scenario::TimelineStep& due, ph::PhysicsStage& physics, bus::BusStage& bus) {
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      if (!expected[n]) continue;
      const auto node = static_cast<md::NodeId>(n);
      const std::span<const md::BusFrame> inbox = bus.deliveries(node);
      if (node == md::kBodyNode) {
        const ph::BodySensors& b = physics.body_sensors();
        const ctl::BodyCommandOut out =
            body_.step(t, {b.pitch, b.roll, b.spine}, {due.stages, due.direction, due.turn}, inbox);
        physics.accept_report(node,
                              {.tick = k, .stages = out.stages, .behaviours = out.behaviours});
        physics.accept_body({out.spine_target, out.spine_max_velocity, out.spine_max_force}, k);
      } else {
        const int leg = static_cast<int>(n) - 1;
        ctl::LegNode& l = *legs_[static_cast<std::size_t>(leg)];
        const ctl::LegCommandOut out = l.step(t, readings(physics.leg_sensors(leg)), inbox);
        physics.accept_report(node, {.tick = k,
                                     .clock = out.clock,
                                     .recovery = out.recovery,
                                     .behaviours = out.behaviours});
        physics.accept_leg(node, leg_command(out), k);
      }
    }
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      if (!expected[n]) continue;
      const auto node = static_cast<md::NodeId>(n);
      bus.accept(node, t, node == md::kBodyNode ? body_.transmit() : legs_[n - 1]->transmit());
    }
  }

 private:
  ctl::BodyNode body_;
  std::array<std::unique_ptr<ctl::LegNode>, md::kNumLegs> legs_;
};

// One network for all hosts, as on the real Hannibal: cross-host wires are delivered
// within the tick and never touch the bus.
class CentralisedController {
 public:
  explicit CentralisedController(const ctl::ControllerParams& params)
      : params_(params),
        net_(ctl::build_centralised(params, behavior::CrossHostWires::immediate)),
        ctx_(net_.make_context()),
        wire_faults_(net_, params.wire_faults, params.seed),
        body_io_(net_) {
    for (std::size_t i = 0; i < leg_io_.size(); ++i)
      leg_io_[i] = std::make_unique<ctl::LegIo>(net_, md::kLegNames[i]);
  }
  std::size_t afsm_count() const { return net_.afsm_count(); }

  void step(std::uint32_t k, double t, const scenario::TimelineStep& due,
            ph::PhysicsStage& physics) {
    std::size_t n = 0;
    const ph::BodySensors& b = physics.body_sensors();
    for (const auto& in :
         body_io_.with_commands({b.pitch, b.roll, b.spine}, due.stages, due.direction, due.turn))
      sensors_[n++] = in;
    for (std::size_t i = 0; i < leg_io_.size(); ++i) {
      for (const auto& in : leg_io_[i]->sensors(readings(physics.leg_sensors(static_cast<int>(i)))))
        sensors_[n++] = in;
    }
    wire_faults_.apply_due(net_, ctx_, t);
    const behavior::Duration dt = behavior::seconds(t) - ctx_.time();
    net_.step(ctx_, dt.count() > 0 ? dt : behavior::Duration::zero(),
              {.bus = {}, .sensors = {sensors_.data(), n}});
    const md::RobotModel& m = params_.model;
    physics.accept_report(
        md::kBodyNode,
        {.tick = k, .stages = body_io_.stages(ctx_), .behaviours = body_io_.behaviours(ctx_)});
    physics.accept_body({body_io_.spine_target(ctx_), m.spine.max_velocity, m.spine.max_force}, k);
    for (std::size_t i = 0; i < leg_io_.size(); ++i) {
      const ctl::LegTargets lt = leg_io_[i]->targets(ctx_);
      ph::LegCommand cmd;
      cmd.target = leg_io_[i]->has_targets(ctx_) ? md::LegJoints{lt.lift, lt.swing, lt.extension}
                                                 : physics.leg_sensors(static_cast<int>(i)).angle;
      for (std::size_t j = 0; j < 3; ++j) {
        cmd.max_velocity[j] = m.limits(j).max_velocity;
        cmd.max_force[j] = m.limits(j).max_force;
      }
      const md::NodeId node = md::leg_node(static_cast<int>(i));
      physics.accept_report(
          node,
          {.tick = k, .clock = lt.clock, .recovery = lt.recovery, .behaviours = lt.behaviours});
      physics.accept_leg(node, cmd, k);
    }
  }

 private:
  ctl::ControllerParams params_;
  behavior::Network net_;
  behavior::Context ctx_;
  ctl::WireFaultSchedule wire_faults_;
  ctl::BodyIo body_io_;
  std::array<std::unique_ptr<ctl::LegIo>, md::kNumLegs> leg_io_;
  std::array<behavior::SensorInput, 64> sensors_{};
};

}  // namespace

InProcessResult run_inprocess(const scenario::Scenario& s, const InProcessOptions& o) {
  InProcessResult result;
  const auto wall0 = Clock::now();
  const ctl::ControllerParams params = ctl::controller_params(s);
  if (!o.out_dir.empty()) std::filesystem::create_directories(o.out_dir);

  // The same stages and tick loop as the physics and bus processes, without DDS: each
  // server's begin_tick/end_tick, with the controllers' outputs handed over directly.
  ph::PhysicsStage physics(s, o.out_dir);
  lockstep::LockstepServer physics_server(s, physics);
  physics.open_files();
  const bool distributed = o.hosting == Hosting::distributed;
  std::unique_ptr<bus::BusStage> bus;
  std::unique_ptr<lockstep::LockstepServer> bus_server;
  std::unique_ptr<DistributedControllers> nodes;
  std::unique_ptr<CentralisedController> central;
  if (distributed) {
    bus = std::make_unique<bus::BusStage>(s, o.out_dir);
    bus_server = std::make_unique<lockstep::LockstepServer>(s, *bus);
    bus->open_files();
    nodes = std::make_unique<DistributedControllers>(params);
    result.afsm_count = nodes->afsm_count();
  } else {
    central = std::make_unique<CentralisedController>(params);
    result.afsm_count = central->afsm_count();
  }

  scenario::CommandTimeline timeline(s);
  const lockstep::NodeSet none;
  for (std::uint32_t k = 0; k <= physics_server.total_ticks(); ++k) {
    const double t = physics_server.t_of(k);
    const lockstep::Attendance::Roll roll = physics_server.begin_tick(k);
    if (bus_server) bus_server->begin_tick(k);
    const auto p0 = Clock::now();
    physics_server.overlap_tick(k);  // the step of a pipelined lockstep (actuation delay 1)
    if (bus_server) bus_server->overlap_tick(k);
    result.physics_s += seconds_since(p0);
    const auto c0 = Clock::now();
    const scenario::TimelineStep due = timeline.advance_to(t);
    if (distributed) {
      for (std::size_t n = 0; n < md::kNodeCount; ++n) {
        const auto node = static_cast<md::NodeId>(n);
        if (roll.rejoining[n] && restarted_at(s, node, t, params.tick_s)) nodes->reset(node);
      }
      nodes->step(k, t, roll.expected, due, physics, *bus);
    } else {
      central->step(k, t, due, physics);
    }
    result.controller_s += seconds_since(c0);
    if (bus_server) {
      const auto b0 = Clock::now();
      bus_server->end_tick(k, roll.expected, none);
      result.bus_s += seconds_since(b0);
    }
    const auto p1 = Clock::now();
    physics_server.end_tick(k, roll.expected, none);
    result.physics_s += seconds_since(p1);
  }
  result.ticks = physics.world().ticks();
  result.sim_time_s = physics.world().sim_time();
  result.wall_time_s = seconds_since(wall0);
  if (bus) result.bus_frames = bus->model().stats().frames;
  if (bus) bus->finish(true, {{"deadline_misses", 0}});
  physics.finish(true, result.wall_time_s, 0, distributed ? "distributed" : "centralised");
  return result;
}

}  // namespace hannibal::launcher
