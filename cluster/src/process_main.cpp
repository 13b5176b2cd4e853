#include "hannibal/cluster/process_main.hpp"

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "hannibal/cluster/process.hpp"
#include "hannibal/cluster/realtime.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/config.hpp"

namespace hannibal::cluster {

int run_process_main(int argc, char** argv, const ProcessSpec& spec, const ProcessBody& body) {
  ShutdownSignal shutdown;  // first: block the signals before any thread starts
  transport::die_with_parent();
  CLI::App app{spec.description};
  ProcessArgs args;
  app.add_option("--domain", args.domain, "DDS domain id")->required();
  app.add_option("--scenario", args.scenario_file, "resolved scenario file")->required();
  app.add_option("--run-dir", args.run_dir, "run directory")->required();
  // Placed on a remote host by an agent (launcher/agent.hpp): the interface and peers of
  // the run's network; loopback when absent.
  std::string interface_name;
  std::string peers;
  app.add_option("--interface", interface_name, "network interface: a name or an IPv4 address");
  app.add_option("--peers", peers, "unicast discovery peers, comma-separated IPv4 addresses");
  if (spec.controller) {
    app.add_option("--start-tick", args.start_tick,
                   "ignore ticks before this one (a restart rejoins here)");
  }
  if (spec.leg) {
    app.add_option("--leg", args.leg, "L1 L2 L3 R1 R2 R3")
        ->required()
        ->check(CLI::IsMember({"L1", "L2", "L3", "R1", "R2", "R3"}));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  const std::string name = spec.leg ? "leg_" + args.leg : spec.name;
  try {
    make_process_logger(name, args.run_dir);
    if (!interface_name.empty() || !peers.empty()) {
      transport::NetworkOptions network;
      if (!interface_name.empty()) network.interface_name = interface_name;
      if (!peers.empty()) network.peers = transport::split_peers(peers);
      transport::set_process_network(network);
      spdlog::info("network: interface {}, peers {}", network.interface_name, peers);
    }
    const scenario::Scenario s = scenario::load_scenario(args.scenario_file);
    // Before the body creates the participant, so that Cyclone's threads inherit it.
    if (s.mode == scenario::Mode::realtime && s.lockstep.realtime_priority > 0)
      enter_realtime(s.lockstep.realtime_priority);
    const int rc = body(args, s, shutdown);
    spdlog::default_logger()->flush();
    return rc;
  } catch (const scenario::ScenarioError& e) {
    spdlog::error("{}", e.what());
    spdlog::default_logger()->flush();
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("fatal: {}", e.what());
    spdlog::default_logger()->flush();
    return 1;
  }
}

}  // namespace hannibal::cluster
