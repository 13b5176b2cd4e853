#include "hannibal/launcher/launch.hpp"

#include <unistd.h>

#include <chrono>
#include <iostream>

#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/launcher/cluster_run.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {

namespace {

using Clock = std::chrono::steady_clock;

int launch_in_process(const LaunchOptions& options, const scenario::Scenario& s) {
  RunFacts facts;
  facts.scenario = &s;
  facts.run_dir = open_run_dir(options, s);
  const std::string hosting(scenario::to_string(s.hosting));
  std::cout << "[hannibal] " << s.name << ": in-process (" << hosting << "), run directory "
            << facts.run_dir.string() << std::endl;
  const auto t0 = Clock::now();
  InProcessResult r;
  try {
    r = run_inprocess(s, {.out_dir = facts.run_dir});
    facts.complete = true;
  } catch (const std::exception& e) {
    facts.incomplete_reason = e.what();
    std::cerr << "hannibal launch: " << e.what() << "\n";
  }
  facts.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  facts.afsm_count = {{"total", r.afsm_count}};
  return close_run_dir(options, facts, [&](nlohmann::json& summary) {
    summary["in_process"] = {{"hosting", hosting},
                             {"physics_s", r.physics_s},
                             {"controller_s", r.controller_s},
                             {"bus_s", r.bus_s}};
  });
}

}  // namespace

int launch(const LaunchOptions& options) {
  scenario::Scenario s;
  try {
    s = scenario::load_scenario(options.scenario_file, controller::has_wire);
  } catch (const scenario::ScenarioError& e) {
    std::cerr << "hannibal launch: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (options.seed) s.seed = *options.seed;
  if (options.mode) s.mode = *options.mode;
  if (options.actuation_delay_ticks)
    s.lockstep.actuation_delay_ticks = *options.actuation_delay_ticks;
  if (options.realtime_priority) s.lockstep.realtime_priority = *options.realtime_priority;
  if (options.hosting) s.hosting = *options.hosting;
  if (options.duration_s) {
    s.duration_s = *options.duration_s;
    for (const auto& c : s.commands) {
      if (c.t > s.duration_s) {
        std::cerr << "hannibal launch: " << options.scenario_file.string() << ":" << c.line
                  << ": key 'commands': t=" << c.t << " is after --duration " << s.duration_s
                  << "\n";
        return kExitBadInput;
      }
    }
  }
  std::optional<HostsFile> hosts;
  if (options.hosts_file) {
    if (options.in_process) {
      std::cerr << "hannibal launch: --hosts and --in-process exclude each other\n";
      return kExitBadInput;
    }
    try {
      hosts = load_hosts(*options.hosts_file);
    } catch (const scenario::ScenarioError& e) {
      std::cerr << "hannibal launch: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  if (options.in_process) return launch_in_process(options, s);
  for (const char* program : {"physics_server", "bus_emulator", "body_process", "leg_process"}) {
    if (access((options.bin_dir / program).c_str(), X_OK) != 0) {
      std::cerr << "hannibal launch: missing executable " << (options.bin_dir / program).string()
                << "\n";
      return kExitBadInput;
    }
  }
  return run_cluster(options, std::move(s), hosts ? &*hosts : nullptr);
}

}  // namespace hannibal::launcher
