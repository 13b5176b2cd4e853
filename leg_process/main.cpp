// leg_process --leg L1 .. R3: one leg's processor. Distributed hosting: hosts only that leg's
// part of Hannibal's behaviour network; every wire to another leg or the body crosses the
// bus. Centralised: a satellite (controller/satellite.hpp) that sends its readings to the
// master and servos to the targets the master sends back, both over the bus.
#include <array>
#include <optional>
#include <span>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/lockstep_client.hpp"
#include "hannibal/cluster/process_main.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/params.hpp"
#include "hannibal/controller/satellite.hpp"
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
        const bool satellite = s.hosting == sc::Hosting::centralised;
        // Distributed: the leg's part of the network. Centralised: only the satellite (its
        // readings to the master, the master's targets to the servos).
        std::optional<ctl::LegNode> controller;
        std::optional<ctl::LegSatellite> sat;
        if (satellite) {
          sat.emplace(params, a.leg, ctl::satellite_schedule(params, s));
        } else {
          controller.emplace(params, a.leg);
        }
        const std::uint8_t node = satellite ? sat->node() : controller->node();
        const std::size_t afsms = satellite ? 0 : controller->network().afsm_count();
        spdlog::info("leg {} ({}): {} AFSMs, {} bus ports, start tick {}", a.leg,
                     satellite ? "satellite" : "distributed", afsms,
                     satellite ? 0 : controller->network().bus_port_count(), a.start_tick);

        tp::Participant participant(a.domain);
        cl::LockstepNode<hannibal_msg_LegSensorFrame, hannibal_msg_LegCommand> lockstep(
            participant, shutdown,
            {.node = node,
             .sensor_topic = cl::topics::leg_sensors(node),
             .command_topic = cl::topics::leg_command(node),
             .tick_s = params.tick_s,
             .last_tick = sc::last_tick(s),
             .start_tick = a.start_tick,
             .discovery_timeout = std::chrono::seconds(30),
             .own_report = !satellite,
             .hosted_reports = {}});
        lockstep.status_sample().afsm_count = static_cast<std::uint16_t>(afsms);
        // Wire faults sent at run time (hannibal inject) for the wires this host runs.
        lockstep.on_control([&](const hannibal_msg_RunControl& c) {
          const auto f = cl::wire_fault(c);
          // A satellite runs no network: the master applies its wires' faults.
          if (!f || satellite || c.target != controller->node()) return;
          if (controller->add_wire_fault(*f))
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
              const std::span<const ctl::BusFrame> inbox{tick.messages, tick.message_count};
              const ctl::LegCommandOut out = satellite ? sat->step(tick.tick, r, inbox)
                                                       : controller->step(f.sim_time, r, inbox);
              cmd.node = node;
              for (std::size_t j = 0; j < 3; ++j) {
                cmd.target[j] = out.target[j];
                cmd.max_velocity[j] = out.max_velocity[j];
                cmd.max_force[j] = out.max_force[j];
              }
              report.clock = static_cast<std::int16_t>(out.clock);
              report.recovery = out.recovery;
              report.behaviours = out.behaviours;
              for (const ctl::BusFrame& m : satellite ? sat->transmit() : controller->transmit())
                tx.push(m);
            });
        spdlog::info("leg {}: {} steps, {} rule faults, {} NACKs, {} resent", a.leg,
                     lockstep.steps(), satellite ? 0 : controller->faults(),
                     satellite ? sat->nacks() : controller->nacks(),
                     satellite ? 0 : controller->resent());
        if (!satellite) {
          for (const ctl::AppliedWireFault& w : controller->wire_faults().applied())
            spdlog::info("{}", ctl::describe(w));
          cl::write_controller_stats(a.run_dir, hannibal::model::process_name(node),
                                     controller->wire_faults().injected(params.tick_s));
          if (controller->wire_faults().refused() > 0)
            spdlog::warn("{} wire faults not applied (at most {} at once)",
                         controller->wire_faults().refused(), hannibal::behavior::kMaxWireFaults);
        }
        return rc;
      });
}
