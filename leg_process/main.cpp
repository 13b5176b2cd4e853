// leg_process --leg L1 .. R3: one leg's satellite processor. Hosts only that leg's part of
// Hannibal's behaviour network; every wire to another leg or the body crosses the bus.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <array>

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/lockstep_node.hpp"
#include "hannibal/transport/signals.hpp"

namespace {
namespace tp = hannibal::transport;
namespace sc = hannibal::scenario;
namespace ctl = hannibal::controller;
namespace bl = hannibal::behavior;
}  // namespace

int main(int argc, char** argv) {
  tp::ShutdownSignal shutdown;
  tp::die_with_parent();
  CLI::App app{"leg_process: one leg's behaviour network"};
  std::uint32_t domain = 0;
  std::string scenario_file;
  std::string run_dir;
  std::string leg;
  std::uint32_t start_tick = 0;
  app.add_option("--domain", domain, "DDS domain id")->required();
  app.add_option("--scenario", scenario_file, "resolved scenario file")->required();
  app.add_option("--run-dir", run_dir, "run directory")->required();
  app.add_option("--leg", leg, "L1 L2 L3 R1 R2 R3")->required()->check(CLI::IsMember({"L1", "L2", "L3", "R1", "R2", "R3"}));
  app.add_option("--start-tick", start_tick, "ignore ticks before this one (a restart rejoins here)");
  CLI11_PARSE(app, argc, argv);
  try {
    tp::make_process_logger("leg_" + leg, run_dir);
    const sc::Scenario s = sc::load_scenario(scenario_file);
    ctl::ControllerParams params;
    params.stage_s = s.controller.stage_s;
    params.tick_s = s.controller.tick_ms / 1000.0;
    params.stride_m = s.controller.stride_m;
    ctl::LegNode controller(params, leg);
    const std::uint8_t node = controller.node();
    const std::size_t afsms = controller.network().afsm_count();
    spdlog::info("leg {}: {} AFSMs, {} bus ports, start tick {}", leg, afsms, controller.network().bus_port_count(),
                 start_tick);

    tp::Participant participant(domain);
    tp::LockstepNode<hannibal_msg_LegSensorFrame, hannibal_msg_LegCommand> lockstep(
        participant, shutdown,
        {.node = node,
         .sensor_topic = tp::topics::leg_sensors(node),
         .command_topic = tp::topics::leg_command(node),
         .tick_s = params.tick_s,
         .start_tick = start_tick,
         .discovery_timeout = std::chrono::seconds(30)});
    lockstep.status_sample().afsm_count = static_cast<std::uint16_t>(afsms);

    std::array<ctl::WireMessage, ctl::kMaxMessagesPerTick> inbox{};
    const int rc = lockstep.run([&](const hannibal_msg_LegSensorFrame& f, const tp::TickContext& tick,
                                    hannibal_msg_LegCommand& cmd, tp::TransmitList& tx) {
      const ctl::LegReadings r{f.joint_angle[0], f.joint_angle[1], f.joint_angle[2],
                               f.load_vertical,  f.force_horizontal, f.ankle};
      std::size_t n = 0;
      for (std::size_t i = 0; i < tick.message_count && n < inbox.size(); ++i) {
        const tp::BusMessage& m = tick.messages[i];
        inbox[n++] = ctl::WireMessage{m.src, m.dst, m.wire, m.value};
      }
      const ctl::LegCommandOut out = controller.step(f.sim_time, r, {inbox.data(), n});
      cmd.node = node;
      for (std::size_t j = 0; j < 3; ++j) {
        cmd.target[j] = out.target[j];
        cmd.max_velocity[j] = out.max_velocity[j];
        cmd.max_force[j] = out.max_force[j];
      }
      cmd.clock = static_cast<std::int16_t>(out.clock);
      cmd.recovery = out.recovery;
      cmd.afsm_count = static_cast<std::uint16_t>(afsms);
      for (const ctl::WireMessage& m : controller.transmit()) tx.push({m.src, m.dst, m.wire, m.value, false});
    });
    spdlog::info("leg {}: {} steps, {} rule faults", leg, lockstep.steps(), controller.faults());
    spdlog::default_logger()->flush();
    return rc;
  } catch (const sc::ScenarioError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("fatal: {}", e.what());
    spdlog::default_logger()->flush();
    return 1;
  }
}
