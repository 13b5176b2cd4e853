#include "hannibal/launcher/cli.hpp"

#include <arpa/inet.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <net/if.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/spawn.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/agent.hpp"
#include "hannibal/launcher/drive.hpp"
#include "hannibal/launcher/launch.hpp"
#include "hannibal/launcher/sweep.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/viewer/server.hpp"

namespace hannibal::launcher {

namespace {
int afsm_command(const std::string& dot_file, bool wires) {
  if (wires) {
    // the names a wire fault may give, one a line (a script reads them as they are)
    for (const std::string& w : controller::wire_names()) std::cout << w << "\n";
    return kExitOk;
  }
  const controller::ControllerParams params;
  const behavior::Network net = controller::build_centralised(params);
  std::cout << "AFSMs of Hannibal's network (centralised build: every host)\n\nper layer:\n";
  for (const auto& [layer, n] : net.afsm_count_by_layer())
    std::cout << "  " << (layer.empty() ? "(none)" : layer) << ": " << n << "\n";
  std::cout << "per host:\n";
  std::size_t total = 0;
  for (const std::string& host : net.hosts()) {
    const behavior::Network part = controller::build_for_host(params, host);
    std::cout << "  " << host << ": " << part.afsm_count() << " (" << part.bus_port_count()
              << " bus ports)\n";
    total += part.afsm_count();
  }
  std::cout << "total: " << total << " AFSMs, " << net.wire_count() << " wires, "
            << net.bus_port_count() << " wires cross the bus\n";
  if (!dot_file.empty()) {
    std::ofstream(dot_file) << net.to_dot();
    std::cout << "wrote " << dot_file << "\n";
  }
  return kExitOk;
}

int inject_command(std::uint32_t domain, const std::string& fault_text) {
  scenario::Fault fault;
  try {
    fault = scenario::parse_fault_text(fault_text, "<fault>", controller::has_wire);
  } catch (const scenario::ScenarioError& e) {
    std::cerr << "hannibal inject: " << e.what() << "\n";
    return kExitBadInput;
  }
  std::vector<hannibal_msg_RunControl> samples;
  try {
    samples = cluster::to_control(fault);
  } catch (const std::invalid_argument& e) {
    std::cerr << "hannibal inject: " << e.what() << "\n";
    return kExitBadInput;
  }
  transport::Participant participant(domain);
  transport::Topic<hannibal_msg_RunControl> topic(participant, cluster::topics::control(),
                                                  transport::qos::control());
  transport::Writer<hannibal_msg_RunControl> writer(participant, topic, transport::qos::control());
  // Physics and the bus must both hear it: wait for at least two matched readers.
  const std::array peers{transport::match_target(writer, 2)};
  if (transport::wait_for_matches(participant, peers, std::chrono::seconds(10)) !=
      transport::MatchWait::matched) {
    std::cerr << "hannibal inject: no running cluster on domain " << domain << "\n";
    return kExitExpectationsFailed;
  }
  for (auto& c : samples) {
    transport::check(writer.write(c), "dds_write control");
  }
  // Reliable delivery must finish before the participant goes.
  const dds_return_t acked = writer.wait_for_acks(DDS_SECS(5));
  if (acked < 0) {
    std::cerr << "hannibal inject: control samples not acknowledged on domain " << domain << ": "
              << transport::dds_error_text(acked) << "\n";
    return kExitExpectationsFailed;
  }
  // The two matched readers need not be physics and the bus (every controller reads the
  // control topic too): one that matches later still gets the samples from this writer's
  // transient-local history, as long as the writer exists. Keep it a while (as before).
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::cout << "injected " << samples.size() << " control sample(s) on domain " << domain << "\n";
  return kExitOk;
}

// --open: the desktop's browser (xdg-open), else Debian's chromium; not waited for.
void open_browser(const std::string& url) {
  for (const char* program : {"/usr/bin/xdg-open", "/usr/bin/chromium"}) {
    if (access(program, X_OK) != 0) continue;
    try {
      cluster::spawn(program, {url});
      return;
    } catch (const std::runtime_error& e) {
      std::cerr << "hannibal view: " << e.what() << "\n";
    }
  }
  std::cerr << "hannibal view: no xdg-open or chromium to open " << url << "\n";
}

// --interface/--peers of a command that joins a run's domain from outside (inject, drive):
// a multi-host run's domain is not on loopback.
struct JoinNetwork {
  std::string interface_name;
  std::string peers;
  void add_to(CLI::App* command) {
    command->add_option("--interface", interface_name,
                        "network interface of a multi-host run, a name or an IPv4 address "
                        "(default lo)");
    command->add_option("--peers", peers,
                        "discovery peers of a multi-host run: the hosts' IPv4 addresses, "
                        "comma-separated (default 127.0.0.1)");
  }
  // False, with the reason on stderr, if the options are not a usable network.
  bool apply(std::string_view command) const {
    if (interface_name.empty() && peers.empty()) return true;
    transport::NetworkOptions network = transport::process_network();
    if (!interface_name.empty()) network.interface_name = interface_name;
    if (!peers.empty()) network.peers = transport::split_peers(peers);
    in_addr ignored{};
    if (!interface_name.empty() && inet_pton(AF_INET, interface_name.c_str(), &ignored) != 1 &&
        if_nametoindex(interface_name.c_str()) == 0) {
      std::cerr << "hannibal " << command << ": --interface '" << interface_name
                << "': no such network interface here (expected a name from `ip link` or an "
                   "IPv4 address of this host)\n";
      return false;
    }
    try {
      transport::set_process_network(network);
    } catch (const std::invalid_argument& e) {
      std::cerr << "hannibal " << command << ": " << e.what() << "\n";
      return false;
    }
    return true;
  }
};

int check_command(const std::string& file) {
  try {
    const scenario::Scenario s = scenario::load_scenario(file, controller::has_wire);
    std::cout << scenario::to_yaml(s);
    return kExitOk;
  } catch (const scenario::ScenarioError& e) {
    std::cerr << "hannibal check: " << e.what() << "\n";
    return kExitBadInput;
  }
}
}  // namespace

std::filesystem::path own_bin_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::current_path() : exe.parent_path();
}

int run_cli(int argc, char** argv) {
  CLI::App app{"hannibal: a distributed simulation of MIT's hexapod Hannibal"};
  app.require_subcommand(1);

  std::string check_file;
  CLI::App* check =
      app.add_subcommand("check", "Validate a scenario file and print it resolved (exit 2 if bad)");
  check->add_option("SCENARIO", check_file, "scenario YAML file")->required();

  LaunchOptions launch_options;
  std::string out_dir;
  std::uint64_t seed = 0;
  std::string mode;
  double duration = 0;
  int actuation_delay = 1;
  std::uint32_t domain = 0;
  bool no_progress = false;
  bool no_plots = false;
  CLI::App* launch_cmd =
      app.add_subcommand("launch", "Start the cluster, run a scenario, write the run directory");
  launch_cmd->add_option("SCENARIO", launch_options.scenario_file, "scenario YAML file")
      ->required();
  auto* out_opt = launch_cmd->add_option("--out", out_dir,
                                         "run directory (default runs/<scenario>-<timestamp>)");
  auto* seed_opt = launch_cmd->add_option("--seed", seed, "override the scenario's seed");
  auto* mode_opt = launch_cmd->add_option("--mode", mode, "lockstep or realtime")
                       ->check(CLI::IsMember({"lockstep", "realtime"}));
  auto* duration_opt =
      launch_cmd->add_option("--duration", duration, "sim seconds, overrides duration_s")
          ->check(CLI::Range(0.001, 3600.0));
  auto* delay_opt =
      launch_cmd
          ->add_option("--actuation-delay-ticks", actuation_delay,
                       "0: command k drives the step from t(k); 1: from t(k+1) (pipelined); "
                       "overrides lockstep.actuation_delay_ticks")
          ->check(CLI::Range(0, 1));
  auto* domain_opt =
      launch_cmd->add_option("--domain", domain, "DDS domain id (default: a free one)")
          ->check(CLI::Range(0u, 230u));
  int realtime_priority = 0;
  auto* priority_opt =
      launch_cmd
          ->add_option("--realtime-priority", realtime_priority,
                       "realtime mode: SCHED_FIFO priority of every process, 0 = off "
                       "(overrides lockstep.realtime_priority)")
          ->check(CLI::Range(0, scenario::kMaxRealtimePriority));
  launch_cmd->add_flag("--no-progress", no_progress, "no progress line");
  launch_cmd->add_flag("--no-plots", no_plots, "do not draw plots at the end");
  bool in_process = false;
  std::string hosting;
  launch_cmd->add_flag("--in-process", in_process,
                       "run physics, bus and controllers in this process (no DDS)");
  auto* hosting_opt =
      launch_cmd
          ->add_option("--hosting", hosting,
                       "distributed (7 networks over the bus) or centralised (the network on "
                       "the body, the legs satellites over the bus; overrides hosting)")
          ->check(CLI::IsMember({"distributed", "centralised"}));
  launch_cmd->add_option("--bin-dir", launch_options.bin_dir,
                         "where the process executables are (default: beside hannibal)");
  bool launch_view = false;
  LaunchOptions::View launch_view_options;
  auto* view_flag = launch_cmd->add_flag(
      "--view", launch_view, "serve the web viewer of the run while it goes (URL printed first)");
  launch_cmd
      ->add_option("--port", launch_view_options.port,
                   "--view: TCP port of the viewer (default 0: a free one)")
      ->check(CLI::Range(0, 65535))
      ->needs(view_flag);
  launch_cmd
      ->add_option("--bind", launch_view_options.bind,
                   "--view: address to listen on (default 127.0.0.1)")
      ->needs(view_flag);
  std::string hosts_file;
  auto* hosts_opt = launch_cmd->add_option(
      "--hosts", hosts_file,
      "placement file: the processes on the agents of several hosts (README, Multi-host)");

  AgentOptions agent_options;
  std::string agent_interface = "lo";
  std::string agent_peers = "127.0.0.1";
  std::string agent_work_dir;
  CLI::App* agent_cmd = app.add_subcommand(
      "agent", "Run the processes of multi-host runs on this host for launchers with the token");
  agent_cmd->add_option("--name", agent_options.name, "the agent's name in placement files")
      ->check([](const std::string& n) {
        const bool ok = !n.empty() && n.size() <= 32 &&
                        n.find_first_not_of(
                            "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                            "0123456789_-") == std::string::npos;
        return ok ? std::string() : "1..32 letters, digits, '_' or '-'";
      });
  agent_cmd->add_option("--interface", agent_interface,
                        "network interface, a name or an IPv4 address (default lo)");
  agent_cmd->add_option("--peers", agent_peers,
                        "discovery peers: the launchers' and other agents' IPv4 addresses, "
                        "comma-separated (default 127.0.0.1)");
  agent_cmd->add_option("--token-file", agent_options.token_file,
                        "the shared token (mode 0600; default ~/.config/hannibal/token)");
  agent_cmd->add_option("--domain", agent_options.domain, "the agents' DDS domain (default 0)")
      ->check(CLI::Range(0U, transport::kMaxDomainId - 1));
  agent_cmd->add_option("--work-dir", agent_work_dir,
                        "sessions' run files until returned (default /tmp/hannibal-agent-NAME)");

  CLI::App* afsms = app.add_subcommand(
      "afsms", "AFSM counts of the behaviour network per host and layer (cf. figure 18)");
  std::string dot_file;
  afsms->add_option("--dot", dot_file, "also write the wiring as Graphviz DOT to this file");
  bool list_wires = false;
  afsms->add_flag("--wires", list_wires,
                  "list the wires a wire fault may name, <host>.<afsm>.<port>, one a line");

  CLI::App* inject =
      app.add_subcommand("inject", "Inject a physics or bus fault into a running cluster");
  std::uint32_t inject_domain = 0;
  std::string inject_fault;
  inject
      ->add_option("--domain", inject_domain,
                   "the run's DDS domain (printed by launch, in summary.json)")
      ->required();
  inject
      ->add_option("FAULT", inject_fault,
                   "one scenario fault entry, e.g. \"{t: 5, bus: {loss: 0.2}}\" or "
                   "\"{t: 0, sensor: {leg: L1, kind: stuck, channel: ankle}}\" (t = 0: at once)")
      ->required();
  JoinNetwork inject_network;
  inject_network.add_to(inject);

  CLI::App* drive = app.add_subcommand(
      "drive", "Drive the robot of a running cluster: gait, turn, direction (keys, or --send)");
  std::uint32_t drive_domain = 0;
  std::vector<std::string> drive_sends;
  double drive_wait_s = 10.0;
  drive
      ->add_option("--domain", drive_domain,
                   "the run's DDS domain (printed by launch, in summary.json)")
      ->required()
      ->check(CLI::Range(0u, 230u));
  drive->add_option("--send", drive_sends,
                    "send key=value and exit (repeatable: one command): gait=stand|slow_wave|"
                    "ripple|tripod, turn=-1..1 (positive left), direction=forward|backward");
  drive->add_option("--wait", drive_wait_s, "seconds to wait for the run's body (default 10)")
      ->check(CLI::Range(0.1, 600.0));
  JoinNetwork drive_network;
  drive_network.add_to(drive);

  SweepOptions sweep_options;
  std::string sweep_out;
  int sweep_jobs = 0;
  bool sweep_no_progress = false;
  CLI::App* sweep = app.add_subcommand(
      "sweep", "Run an experiment: the grid of a scenario's axes x seeds, tabulated and plotted");
  sweep->add_option("EXPERIMENT", sweep_options.experiment_file, "experiment YAML file")
      ->required();
  auto* sweep_out_opt = sweep->add_option(
      "--out", sweep_out, "output directory (default runs/<experiment>-<timestamp>)");
  auto* sweep_jobs_opt =
      sweep
          ->add_option("--jobs", sweep_jobs,
                       "runs at a time (default: one per core in-process, one per two cores "
                       "on the cluster)")
          ->check(CLI::Range(1, 64));
  sweep->add_flag("--in-process", sweep_options.in_process,
                  "run each point with hannibal launch --in-process (no DDS)");
  sweep->add_flag("--resume", sweep_options.resume,
                  "keep the runs already complete with the same resolved scenario");
  sweep->add_flag("--no-progress", sweep_no_progress, "a line per finished run, no progress bar");
  double sweep_run_timeout = 0.0;
  auto* sweep_run_timeout_opt =
      sweep
          ->add_option("--run-timeout", sweep_run_timeout,
                       "wall seconds one run may take before it is stopped and counted "
                       "incomplete (default: 60 + 2 x its realtime duration)")
          ->check(CLI::PositiveNumber);

  std::string report_dir;
  CLI::App* report =
      app.add_subcommand("report", "Draw the gait diagram and bus utilisation of a run (PNG)");
  report->add_option("RUN_DIR", report_dir, "run directory")->required();

  viewer::ViewCommand view_options;
  bool view_open = false;
  CLI::App* view = app.add_subcommand(
      "view", "Replay a run directory in the browser: serve the web viewer on 127.0.0.1");
  view->add_option("RUN_DIR", view_options.server.run_dir, "run directory")->required();
  view->add_option("--port", view_options.server.port, "TCP port (default 0: a free one)")
      ->check(CLI::Range(0, 65535));
  view->add_option("--bind", view_options.server.bind,
                   "address to listen on (default 127.0.0.1; anything else exposes the run)");
  view->add_flag("--open", view_open, "open the page with xdg-open (or chromium)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitBadInput;
  }
  if (check->parsed()) return check_command(check_file);
  if (launch_cmd->parsed()) {
    if (*out_opt) launch_options.out = out_dir;
    if (*seed_opt) launch_options.seed = seed;
    if (*mode_opt) launch_options.mode = scenario::mode_from_string(mode);
    if (*duration_opt) launch_options.duration_s = duration;
    if (*delay_opt) launch_options.actuation_delay_ticks = actuation_delay;
    if (*domain_opt) launch_options.domain = domain;
    if (*priority_opt) launch_options.realtime_priority = realtime_priority;
    launch_options.progress = !no_progress;
    launch_options.plots = !no_plots;
    launch_options.in_process = in_process;
    if (*hosting_opt) launch_options.hosting = scenario::hosting_from_string(hosting);
    if (launch_options.bin_dir.empty()) launch_options.bin_dir = own_bin_dir();
    if (launch_view) {
      launch_view_options.web_root = viewer::default_web_root(own_bin_dir());
      launch_options.view = launch_view_options;
    }
    if (*hosts_opt) launch_options.hosts_file = hosts_file;
    return launch(launch_options);
  }
  if (agent_cmd->parsed()) {
    if (agent_options.name.empty()) {
      char host[256] = {};
      ::gethostname(host, sizeof host - 1);
      agent_options.name = host;
    }
    agent_options.network.interface_name = agent_interface;
    agent_options.network.peers = transport::split_peers(agent_peers);
    if (agent_options.token_file.empty()) {
      const char* home = std::getenv("HOME");
      agent_options.token_file =
          std::filesystem::path(home != nullptr ? home : "/") / ".config/hannibal/token";
    }
    agent_options.work_dir =
        agent_work_dir.empty() ? std::filesystem::path("/tmp/hannibal-agent-" + agent_options.name)
                               : std::filesystem::path(agent_work_dir);
    agent_options.bin_dir = own_bin_dir();  // never another: the agent runs its own binaries
    return run_agent(agent_options);
  }
  if (sweep->parsed()) {
    if (*sweep_out_opt) sweep_options.out = sweep_out;
    if (*sweep_jobs_opt) sweep_options.jobs = sweep_jobs;
    if (*sweep_run_timeout_opt) sweep_options.run_timeout_s = sweep_run_timeout;
    sweep_options.progress = !sweep_no_progress && isatty(STDOUT_FILENO) != 0;
    sweep_options.hannibal = own_bin_dir() / "hannibal";
    return run_sweep(sweep_options);
  }
  if (view->parsed()) {
    view_options.server.web_root = viewer::default_web_root(own_bin_dir());
    if (view_open) view_options.on_listening = open_browser;
    return viewer::run_view_command(view_options) ? kExitOk : kExitBadInput;
  }
  if (afsms->parsed()) return afsm_command(dot_file, list_wires);
  // Joining a run's domain from outside: a domain DDS cannot create (an interface without
  // that address, say) is an error message, not an abort.
  try {
    if (inject->parsed()) {
      if (!inject_network.apply("inject")) return kExitBadInput;
      return inject_command(inject_domain, inject_fault);
    }
    if (drive->parsed()) {
      if (!drive_network.apply("drive")) return kExitBadInput;
      return drive_command(drive_domain, drive_sends,
                           std::chrono::milliseconds(std::llround(drive_wait_s * 1000.0)));
    }
  } catch (const transport::DdsError& e) {
    std::cerr << "hannibal " << (inject->parsed() ? "inject" : "drive") << ": " << e.what() << "\n";
    return kExitExpectationsFailed;
  }
  if (report->parsed()) {
    try {
      for (const auto& p : draw_report(report_dir)) std::cout << p.string() << "\n";
      return kExitOk;
    } catch (const std::exception& e) {
      std::cerr << "hannibal report: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  return kExitBadInput;
}

}  // namespace hannibal::launcher
