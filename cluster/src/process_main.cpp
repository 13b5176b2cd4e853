#include "hannibal/cluster/process_main.hpp"

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "hannibal/cluster/process.hpp"
#include "hannibal/cluster/realtime.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::cluster {

int run_process_main(int argc, char** argv, const ProcessSpec& spec, const ProcessBody& body) {
  ShutdownSignal shutdown;  // first: block the signals before any thread starts
  transport::die_with_parent();
  CLI::App app{spec.description};
  ProcessArgs args;
  app.add_option("--domain", args.domain, "DDS domain id")->required();
  app.add_option("--scenario", args.scenario_file, "resolved scenario file")->required();
  app.add_option("--run-dir", args.run_dir, "run directory")->required();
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
