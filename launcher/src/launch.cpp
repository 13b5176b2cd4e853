#include "hannibal/launcher/launch.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/drive.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/launcher/cluster_run.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/viewer/run_data.hpp"
#include "hannibal/viewer/server.hpp"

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

// --view: the page of the run directory, served while the run goes. Started by
// open_run_dir's hook, once scenario.yaml is there; the URL is the run's first output.
class LiveView {
 public:
  explicit LiveView(const LaunchOptions::View& v) : view_(v) {}
  void start(const std::filesystem::path& run_dir) {
    viewer::ViewServerOptions o;
    o.run_dir = run_dir;
    o.live = true;
    o.port = view_.port;
    o.bind = view_.bind;
    o.web_root = view_.web_root;
    o.control = view_.control;
    try {
      server_ = std::make_unique<viewer::ViewServer>(std::move(o));
      std::cout << "[hannibal] viewer: " << server_->url() << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "hannibal launch: no viewer: " << e.what() << "\n";
    }
  }
  // "view <URL>" for the progress line; empty without a server.
  std::string progress_note() const { return server_ ? "view " + server_->url() : std::string(); }
  // After the run: on a terminal the page stays until Ctrl-C; otherwise a moment, so that
  // open pages hear that the run ended.
  void linger() {
    if (!server_) return;
    if (isatty(STDOUT_FILENO) == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(600));
      return;
    }
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop, nullptr);
    std::cout << "[hannibal] the run is over; the viewer stays at " << server_->url()
              << " (Ctrl-C stops it)" << std::endl;
    int signal_number = 0;
    sigwait(&stop, &signal_number);
  }

 private:
  LaunchOptions::View view_;
  std::unique_ptr<viewer::ViewServer> server_;
};

int launch_checked(const LaunchOptions& options);

}  // namespace

namespace {
// The page's drive controls: requests go to the body over DDS (cluster/drive.hpp) once the
// run has its domain. An in-process run has no body process to drive.
class ViewerDrive {
 public:
  explicit ViewerDrive(bool in_process) : in_process_(in_process) {}
  void connect(std::uint32_t domain) {
    const std::lock_guard<std::mutex> lock(mutex_);
    try {
      publisher_ = std::make_unique<cluster::DrivePublisher>(domain, "viewer");
    } catch (const std::exception& e) {
      spdlog::warn("the viewer cannot drive: {}", e.what());
    }
  }
  std::string send(std::string_view request) {
    cluster::DrivePublisher* publisher = nullptr;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (over_) return "the run is over: nothing to drive";
      publisher = publisher_.get();  // set once, kept until the end
    }
    if (publisher == nullptr) {
      return in_process_ ? "driving needs a cluster run: this one runs in-process"
                         : "the run has no DDS domain yet";
    }
    return cluster::drive_request(*publisher, request);
  }
  // The run is over and its domain lease gone: a later run may take the domain, and a page
  // left open must not drive that one.
  void disconnect() {
    const std::lock_guard<std::mutex> lock(mutex_);
    over_ = true;
  }

 private:
  const bool in_process_;
  bool over_ = false;
  std::mutex mutex_;
  std::unique_ptr<cluster::DrivePublisher> publisher_;
};
}  // namespace

int launch(const LaunchOptions& options) {
  if (!options.view) return launch_checked(options);
  LaunchOptions::View view_options = *options.view;
  const auto drive = std::make_shared<ViewerDrive>(options.in_process);
  if (!view_options.control) {
    view_options.control = [drive](std::string_view request) { return drive->send(request); };
  }
  LiveView view(view_options);
  LaunchOptions with_view = options;
  with_view.on_run_dir = [&view](const std::filesystem::path& dir) { view.start(dir); };
  with_view.progress_note = [&view] { return view.progress_note(); };
  with_view.on_domain = [drive](std::uint32_t domain) { drive->connect(domain); };
  const int rc = launch_checked(with_view);
  drive->disconnect();
  view.linger();
  return rc;
}

namespace {
// Everything but the viewer: the scenario with the options applied, then the run.
int launch_checked(const LaunchOptions& options) {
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
}  // namespace

}  // namespace hannibal::launcher
