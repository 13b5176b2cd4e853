#include "hannibal/launcher/inprocess.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <memory>

#include "hannibal/bus_emulator/bus_stage.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/params.hpp"
#include "hannibal/controller/satellite.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/physics_server/physics_stage.hpp"

namespace hannibal::launcher {

namespace {

namespace ctl = hannibal::controller;
namespace ph = hannibal::physics;
namespace md = hannibal::model;
static_assert(ctl::kSatelliteFrameBits == bus::kFrameBits,
              "the satellites' schedule counts the bus model's frame");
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

// The centralised hosting, as on the real Hannibal (§2.4): the master (the body's node)
// runs the whole network and the six legs are satellites; readings and targets cross the
// bus, each node fed what its cluster process would receive.
class CentralisedControllers {
 public:
  CentralisedControllers(const ctl::ControllerParams& params, const scenario::Scenario& s)
      : master_(params, schedule(params, s)) {
    for (int i = 0; i < md::kNumLegs; ++i) {
      legs_[static_cast<std::size_t>(i)] = std::make_unique<ctl::LegSatellite>(
          params, md::kLegNames[static_cast<std::size_t>(i)], schedule(params, s));
    }
  }
  std::size_t afsm_count() const { return master_.network().afsm_count(); }
  void reset(md::NodeId node) {
    if (node == md::kBodyNode)
      master_.reset();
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
        const ctl::BodyCommandOut out = master_.step(k, t, {b.pitch, b.roll, b.spine},
                                                     {due.stages, due.direction, due.turn}, inbox);
        // The master reports every host's state, every tick (the cluster's body process
        // writes the legs' report topics; their commands name tick k).
        physics.accept_report(node,
                              {.tick = k, .stages = out.stages, .behaviours = out.behaviours});
        for (int leg = 0; leg < md::kNumLegs; ++leg) {
          const ctl::LegTargets st = master_.leg_state(leg);
          physics.accept_report(
              md::leg_node(leg),
              {.tick = k, .clock = st.clock, .recovery = st.recovery, .behaviours = st.behaviours});
        }
        physics.accept_body({out.spine_target, out.spine_max_velocity, out.spine_max_force}, k);
      } else {
        const int leg = static_cast<int>(n) - 1;
        const ctl::LegCommandOut out = legs_[static_cast<std::size_t>(leg)]->step(
            k, readings(physics.leg_sensors(leg)), inbox);
        physics.accept_leg(node, leg_command(out), k);
      }
    }
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      if (!expected[n]) continue;
      const auto node = static_cast<md::NodeId>(n);
      bus.accept(node, t, node == md::kBodyNode ? master_.transmit() : legs_[n - 1]->transmit());
    }
  }

 private:
  static ctl::SatelliteSchedule schedule(const ctl::ControllerParams& params,
                                         const scenario::Scenario& s) {
    return ctl::satellite_schedule(params, s);
  }
  ctl::CentralMaster master_;
  std::array<std::unique_ptr<ctl::LegSatellite>, md::kNumLegs> legs_;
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
  const bool distributed = s.hosting == scenario::Hosting::distributed;
  bus::BusStage bus(s, o.out_dir);
  lockstep::LockstepServer bus_server(s, bus);
  bus.open_files();
  std::unique_ptr<DistributedControllers> nodes;
  std::unique_ptr<CentralisedControllers> central;
  if (distributed) {
    nodes = std::make_unique<DistributedControllers>(params);
    result.afsm_count = nodes->afsm_count();
  } else {
    central = std::make_unique<CentralisedControllers>(params, s);
    result.afsm_count = central->afsm_count();
  }

  scenario::CommandTimeline timeline(s);
  const lockstep::NodeSet none;
  for (std::uint32_t k = 0; k <= physics_server.total_ticks(); ++k) {
    const double t = physics_server.t_of(k);
    const lockstep::Attendance::Roll roll = physics_server.begin_tick(k);
    bus_server.begin_tick(k);
    const auto p0 = Clock::now();
    physics_server.overlap_tick(k);  // the step of a pipelined lockstep (actuation delay 1)
    bus_server.overlap_tick(k);
    result.physics_s += seconds_since(p0);
    const auto c0 = Clock::now();
    const scenario::TimelineStep due = timeline.advance_to(t);
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      const auto node = static_cast<md::NodeId>(n);
      if (!roll.rejoining[n] || !restarted_at(s, node, t, params.tick_s)) continue;
      if (distributed)
        nodes->reset(node);
      else
        central->reset(node);
    }
    if (distributed)
      nodes->step(k, t, roll.expected, due, physics, bus);
    else
      central->step(k, t, roll.expected, due, physics, bus);
    result.controller_s += seconds_since(c0);
    const auto b0 = Clock::now();
    bus_server.end_tick(k, roll.expected, none);
    result.bus_s += seconds_since(b0);
    const auto p1 = Clock::now();
    physics_server.end_tick(k, roll.expected, none);
    result.physics_s += seconds_since(p1);
  }
  result.ticks = physics.world().ticks();
  result.sim_time_s = physics.world().sim_time();
  result.wall_time_s = seconds_since(wall0);
  result.bus_frames = bus.model().stats().frames;
  bus.finish(true, {{"deadline_misses", 0}});
  physics.finish(true, result.wall_time_s, 0, scenario::to_string(s.hosting));
  return result;
}

}  // namespace hannibal::launcher
