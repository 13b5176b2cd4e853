// leg_process --leg L1 .. R3: one leg's satellite processor. Hosts only that leg's part of
// Hannibal's behaviour network; every wire to another leg or the body crosses the bus.
#include <array>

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
      {.description = "leg_process: one leg's behaviour network",
       .name = "leg",
       .controller = true,
       .leg = true},
      [](const cl::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        const ctl::ControllerParams params = ctl::controller_params(s);
        ctl::LegNode controller(params, a.leg);
        const std::uint8_t node = controller.node();
        const std::size_t afsms = controller.network().afsm_count();
        spdlog::info("leg {}: {} AFSMs, {} bus ports, start tick {}", a.leg, afsms,
                     controller.network().bus_port_count(), a.start_tick);

        tp::Participant participant(a.domain);
        cl::LockstepNode<hannibal_msg_LegSensorFrame, hannibal_msg_LegCommand> lockstep(
            participant, shutdown,
            {.node = node,
             .sensor_topic = cl::topics::leg_sensors(node),
             .command_topic = cl::topics::leg_command(node),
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

        const int rc =
            lockstep.run([&](const hannibal_msg_LegSensorFrame& f, const cl::TickContext& tick,
                             hannibal_msg_LegCommand& cmd, hannibal_msg_ControllerReport& report,
                             cl::TransmitList& tx) {
              const ctl::LegReadings r{f.joint_angle[0], f.joint_angle[1],   f.joint_angle[2],
                                       f.load_vertical,  f.force_horizontal, f.ankle};
              const ctl::LegCommandOut out =
                  controller.step(f.sim_time, r, {tick.messages, tick.message_count});
              cmd.node = node;
              for (std::size_t j = 0; j < 3; ++j) {
                cmd.target[j] = out.target[j];
                cmd.max_velocity[j] = out.max_velocity[j];
                cmd.max_force[j] = out.max_force[j];
              }
              report.clock = static_cast<std::int16_t>(out.clock);
              report.recovery = out.recovery;
              report.behaviours = out.behaviours;
              for (const ctl::BusFrame& m : controller.transmit()) tx.push(m);
            });
        spdlog::info("leg {}: {} steps, {} rule faults", a.leg, lockstep.steps(),
                     controller.faults());
        for (const ctl::AppliedWireFault& w : controller.wire_faults().applied())
          spdlog::info("{}", ctl::describe(w));
        if (controller.wire_faults().refused() > 0)
          spdlog::warn("{} wire faults not applied (at most {} at once)",
                       controller.wire_faults().refused(), hannibal::behavior::kMaxWireFaults);
        return rc;
      });
}
