// body_process: the body's processor. Hosts the body's part of the behaviour network
// (speed, activate-phasing, direction, turn, spine levelling) and plays the scenario's
// command timeline into it at exact sim times.
#include <array>
#include <cmath>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/lockstep_client.hpp"
#include "hannibal/cluster/process_main.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/params.hpp"
#include "hannibal/scenario/parse.hpp"

namespace {
namespace tp = hannibal::transport;
namespace cl = hannibal::cluster;
namespace sc = hannibal::scenario;
namespace ctl = hannibal::controller;
}  // namespace

int main(int argc, char** argv) {
  return cl::run_process_main(
      argc, argv,
      {.description = "body_process: the body's behaviour network",
       .name = "body",
       .controller = true},
      [](const cl::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        const ctl::ControllerParams params = ctl::controller_params(s);
        ctl::BodyNode controller(params);
        const std::size_t afsms = controller.network().afsm_count();
        spdlog::info("body: {} AFSMs, {} bus ports", afsms, controller.network().bus_port_count());

        tp::Participant participant(a.domain);
        cl::LockstepNode<hannibal_msg_BodySensorFrame, hannibal_msg_BodyCommand> lockstep(
            participant, shutdown,
            {.node = hannibal::model::kBodyNode,
             .sensor_topic = cl::topics::body_sensors(),
             .command_topic = cl::topics::body_command(),
             .tick_s = params.tick_s,
             .last_tick = sc::last_tick(s),
             .start_tick = a.start_tick,
             .discovery_timeout = std::chrono::seconds(30)});
        lockstep.status_sample().afsm_count = static_cast<std::uint16_t>(afsms);
        // Wire faults sent at run time (hannibal inject) for the wires this host runs.
        lockstep.on_control([&](const hannibal_msg_RunControl& c) {
          const auto f = cl::wire_fault(c);
          if (!f || c.target != controller.node()) return;
          if (controller.add_wire_fault(*f))
            spdlog::info("run-time wire fault {} on {} at t={:.3f} received",
                         sc::to_string(f->wire_kind), f->target, f->t);
          else
            spdlog::warn("run-time wire fault on {}: this host runs no such wire", f->target);
        });

        // A restarted body replays the timeline up to now, so it knows the gait in force.
        sc::CommandTimeline timeline(s);
        const int rc =
            lockstep.run([&](const hannibal_msg_BodySensorFrame& f, const cl::TickContext& tick,
                             hannibal_msg_BodyCommand& cmd, hannibal_msg_ControllerReport& report,
                             cl::TransmitList& tx) {
              const sc::TimelineStep due = timeline.advance_to(f.sim_time);
              const ctl::BodyCommandOut out = controller.step(
                  f.sim_time, {f.pitch, f.roll, f.spine}, {due.stages, due.direction, due.turn},
                  {tick.messages, tick.message_count});
              cmd.spine_target = out.spine_target;
              cmd.spine_max_velocity = out.spine_max_velocity;
              cmd.spine_max_force = out.spine_max_force;
              report.stages_per_period = static_cast<std::int16_t>(out.stages);
              report.behaviours = out.behaviours;
              for (const ctl::BusFrame& m : controller.transmit()) tx.push(m);
            });
        spdlog::info("body: {} steps, {} rule faults", lockstep.steps(), controller.faults());
        for (const ctl::AppliedWireFault& w : controller.wire_faults().applied())
          spdlog::info("{}", ctl::describe(w));
        if (controller.wire_faults().refused() > 0)
          spdlog::warn("{} wire faults not applied (at most {} at once)",
                       controller.wire_faults().refused(), hannibal::behavior::kMaxWireFaults);
        return rc;
      });
}
