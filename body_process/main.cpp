// body_process: the body's processor. Distributed hosting: hosts the body's part of the
// behaviour network (speed, activate-phasing, direction, turn, spine levelling); centralised:
// the master, the whole network (controller/satellite.hpp). Either way it plays the
// scenario's command timeline into it at exact sim times.
#include <array>
#include <cmath>
#include <filesystem>
#include <optional>
#include <span>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/drive.hpp"
#include "hannibal/cluster/lockstep_client.hpp"
#include "hannibal/cluster/process_main.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/params.hpp"
#include "hannibal/controller/satellite.hpp"
#include "hannibal/scenario/commands_csv.hpp"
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
        const bool master = s.hosting == sc::Hosting::centralised;
        // Distributed: the body's part of the network. Centralised: the master, the whole
        // network, reporting every leg's state too.
        std::optional<ctl::BodyNode> controller;
        std::optional<ctl::CentralMaster> central;
        std::vector<hannibal::model::NodeId> hosted;
        if (master) {
          central.emplace(params, ctl::satellite_schedule(params, s));
          for (int leg = 0; leg < hannibal::model::kNumLegs; ++leg)
            hosted.push_back(hannibal::model::leg_node(leg));
        } else {
          controller.emplace(params);
        }
        const hannibal::behavior::Network& net =
            master ? central->network() : controller->network();
        const std::size_t afsms = net.afsm_count();
        spdlog::info("body ({}): {} AFSMs, {} bus ports", master ? "master" : "distributed", afsms,
                     net.bus_port_count());

        tp::Participant participant(a.domain);
        cl::LockstepNode<hannibal_msg_BodySensorFrame, hannibal_msg_BodyCommand> lockstep(
            participant, shutdown,
            {.node = hannibal::model::kBodyNode,
             .sensor_topic = cl::topics::body_sensors(),
             .command_topic = cl::topics::body_command(),
             .tick_s = params.tick_s,
             .last_tick = sc::last_tick(s),
             .start_tick = a.start_tick,
             .discovery_timeout = std::chrono::seconds(30),
             .hosted_reports = hosted});
        lockstep.status_sample().afsm_count = static_cast<std::uint16_t>(afsms);
        // Wire faults sent at run time (hannibal inject) for the wires this host runs.
        lockstep.on_control([&](const hannibal_msg_RunControl& c) {
          const auto f = cl::wire_fault(c);
          // The master runs every host's wires.
          if (!f || (!master && c.target != controller->node())) return;
          if (master ? central->add_wire_fault(*f) : controller->add_wire_fault(*f))
            spdlog::info("run-time wire fault {} on {} at t={:.3f} received",
                         sc::to_string(f->wire_kind), f->target, f->t);
          else
            spdlog::warn("run-time wire fault on {}: this host runs no such wire", f->target);
        });

        // Drive commands (hannibal drive, the viewer): applied at the next tick, after the
        // timeline, and recorded in commands.csv. A restarted body replays the timeline up to
        // now, with the drive commands its predecessor applied, so it knows the gait in force.
        const std::filesystem::path record =
            std::filesystem::path(a.run_dir) / std::string(sc::kCommandsCsvFile);
        const sc::Scenario played =
            a.start_tick > 0 ? sc::with_recorded_commands(s, sc::read_commands_csv(record)) : s;
        cl::DriveInbox drive(record);
        tp::Topic<hannibal_msg_RunControl> drive_topic(participant, cl::topics::drive(),
                                                       tp::qos::reliable_keep_all());
        tp::Reader<hannibal_msg_RunControl> drive_reader(participant, drive_topic,
                                                         tp::qos::reliable_keep_all());
        sc::CommandTimeline timeline(played);
        const int rc =
            lockstep.run([&](const hannibal_msg_BodySensorFrame& f, const cl::TickContext& tick,
                             hannibal_msg_BodyCommand& cmd, hannibal_msg_ControllerReport& report,
                             cl::TransmitList& tx) {
              drive_reader.take([&](const hannibal_msg_RunControl& c, const dds_sample_info_t&) {
                drive.receive(c);
              });
              sc::TimelineStep due = timeline.advance_to(f.sim_time);
              drive.apply(tick.tick, f.sim_time, due);
              const ctl::BodyReadings readings{f.pitch, f.roll, f.spine};
              const ctl::BodyCommands commands{due.stages, due.direction, due.turn};
              const std::span<const ctl::BusFrame> inbox{tick.messages, tick.message_count};
              const ctl::BodyCommandOut out =
                  master ? central->step(tick.tick, f.sim_time, readings, commands, inbox)
                         : controller->step(f.sim_time, readings, commands, inbox);
              cmd.spine_target = out.spine_target;
              cmd.spine_max_velocity = out.spine_max_velocity;
              cmd.spine_max_force = out.spine_max_force;
              report.stages_per_period = static_cast<std::int16_t>(out.stages);
              report.behaviours = out.behaviours;
              if (master) {
                for (int leg = 0; leg < hannibal::model::kNumLegs; ++leg) {
                  const ctl::LegTargets st = central->leg_state(leg);
                  hannibal_msg_ControllerReport& r =
                      lockstep.hosted_report(static_cast<std::size_t>(leg));
                  r.clock = static_cast<std::int16_t>(st.clock);
                  r.recovery = st.recovery;
                  r.behaviours = st.behaviours;
                }
              }
              for (const ctl::BusFrame& m : master ? central->transmit() : controller->transmit())
                tx.push(m);
            });
        spdlog::info("body: {} drive settings applied, {} refused{}", drive.applied(),
                     drive.refused(),
                     drive.record_failures() > 0 ? " (commands.csv: rows not written)" : "");
        spdlog::info("body: {} steps, {} rule faults", lockstep.steps(),
                     master ? central->faults() : controller->faults());
        const ctl::WireFaultSchedule& wire_faults =
            master ? central->wire_faults() : controller->wire_faults();
        for (const ctl::AppliedWireFault& w : wire_faults.applied())
          spdlog::info("{}", ctl::describe(w));
        cl::write_controller_stats(a.run_dir,
                                   hannibal::model::process_name(hannibal::model::kBodyNode),
                                   wire_faults.injected(params.tick_s));
        if (wire_faults.refused() > 0)
          spdlog::warn("{} wire faults not applied (at most {} at once)", wire_faults.refused(),
                       hannibal::behavior::kMaxWireFaults);
        return rc;
      });
}
