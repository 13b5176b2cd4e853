#include "hannibal/launcher/launch.hpp"

#include <signal.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include <spdlog/spdlog.h>

#include "hannibal/launcher/cli.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/signals.hpp"
#include "hannibal/transport/types.hpp"

namespace hannibal::launcher {

namespace {

using Clock = std::chrono::steady_clock;
namespace tp = hannibal::transport;

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

std::filesystem::path make_run_dir(const LaunchOptions& o, const scenario::Scenario& s) {
  std::filesystem::path dir;
  if (o.out) {
    dir = *o.out;
  } else {
    const std::filesystem::path base = std::filesystem::path("runs") / (s.name + "-" + timestamp());
    dir = base;
    for (int i = 2; std::filesystem::exists(dir); ++i) dir = base.string() + "-" + std::to_string(i);
  }
  std::filesystem::create_directories(dir / "logs");
  return std::filesystem::absolute(dir);
}

// runs/latest points at the newest run made under runs/ (relative link, so the tree can move).
void update_latest(const std::filesystem::path& run_dir) {
  const std::filesystem::path parent = run_dir.parent_path();
  const std::filesystem::path link = parent / "latest";
  std::error_code ec;
  std::filesystem::remove(link, ec);
  std::filesystem::create_directory_symlink(run_dir.filename(), link, ec);
}

// Node id (as in the IDL) of a process name.
int node_of(const std::string& process) {
  if (process == "body") return 0;
  if (process == "physics") return hannibal_msg_NODE_PHYSICS;
  if (process == "bus") return hannibal_msg_NODE_BUS;
  for (int i = 0; i < 6; ++i) {
    if (process == "leg_" + std::string(scenario::kLegNames[static_cast<std::size_t>(i)])) return i + 1;
  }
  return -1;
}

struct ProcessFault {
  double t;
  scenario::FaultAction action;
  std::string target;
  bool done = false;
};

class Run {
 public:
  Run(const LaunchOptions& o, scenario::Scenario s) : options_(o), scenario_(std::move(s)) {}

  int execute();

 private:
  void start_children();
  bool wait_ready();
  void loop();
  void handle_status();
  void apply_faults(double sim_time);
  void print_progress(bool force);
  void finish_children();
  int write_results();

  std::vector<std::string> common_args(const std::string& process) const;

  const LaunchOptions& options_;
  scenario::Scenario scenario_;
  std::filesystem::path run_dir_;
  std::uint32_t domain_ = 0;
  std::unique_ptr<tp::DomainLease> lease_;
  std::unique_ptr<tp::ShutdownSignal> shutdown_;
  std::unique_ptr<tp::Participant> participant_;
  std::unique_ptr<tp::Topic<hannibal_msg_Status>> status_topic_;
  std::unique_ptr<tp::Reader<hannibal_msg_Status>> status_reader_;
  std::unique_ptr<tp::Topic<hannibal_msg_RunControl>> control_topic_;
  std::unique_ptr<tp::Writer<hannibal_msg_RunControl>> control_writer_;
  std::unique_ptr<tp::GuardCondition> stop_guard_;
  std::unique_ptr<tp::WaitSet> waitset_;
  std::unique_ptr<Supervisor> supervisor_;
  std::map<int, hannibal_msg_Status> status_;
  std::vector<ProcessFault> faults_;
  Clock::time_point started_;
  Clock::time_point last_progress_;
  bool physics_done_ = false;
  bool complete_ = false;
  std::string incomplete_reason_;
  std::uint32_t control_seq_ = 0;
  nlohmann::json afsm_count_ = nlohmann::json::object();
};

std::vector<std::string> Run::common_args(const std::string& process) const {
  std::vector<std::string> a = {"--domain", std::to_string(domain_), "--scenario", (run_dir_ / "scenario.yaml").string(),
                                "--run-dir", run_dir_.string()};
  if (process.rfind("leg_", 0) == 0) {
    a.emplace_back("--leg");
    a.push_back(process.substr(4));
  }
  return a;
}

void Run::start_children() {
  const std::map<std::string, std::string> programs = {{"physics", "physics_server"}, {"bus", "bus_emulator"},
                                                       {"body", "body_process"}};
  for (std::string_view name : scenario::kProcessNames) {
    const std::string n(name);
    ChildSpec spec;
    spec.name = n;
    spec.program = options_.bin_dir / (programs.count(n) ? programs.at(n) : "leg_process");
    spec.args = common_args(n);
    spec.required = n == "physics" || n == "bus";
    supervisor_->start(spec);
  }
}

void Run::handle_status() {
  status_reader_->take([&](const hannibal_msg_Status& st, const dds_sample_info_t&) {
    status_[st.node] = st;
    if (st.afsm_count > 0) {
      const std::string name = st.node == 0 ? "body" : st.node <= 6 ? "leg_" + std::string(tp::node_name(st.node)) : "";
      if (!name.empty()) afsm_count_[name] = st.afsm_count;
    }
    if (st.node == hannibal_msg_NODE_PHYSICS && st.health == hannibal_msg_HEALTH_DONE) physics_done_ = true;
  });
}

bool Run::wait_ready() {
  const auto deadline = Clock::now() + std::chrono::duration<double>(options_.startup_timeout_s);
  while (Clock::now() < deadline) {
    std::array<dds_attach_t, 4> fired{};
    waitset_->wait(fired, DDS_MSECS(100));
    if (shutdown_->requested()) {
      incomplete_reason_ = "interrupted during start-up";
      return false;
    }
    handle_status();
    for (const std::string& name : supervisor_->reap()) {
      incomplete_reason_ = name + " exited during start-up (" + supervisor_->records().at(name).events.back() + ")";
      return false;
    }
    int ready = 0;
    for (std::string_view name : scenario::kProcessNames) {
      auto it = status_.find(node_of(std::string(name)));
      if (it != status_.end() && it->second.health >= hannibal_msg_HEALTH_READY) ++ready;
    }
    if (ready == static_cast<int>(scenario::kProcessNames.size())) return true;
  }
  std::string missing;
  for (std::string_view name : scenario::kProcessNames) {
    auto it = status_.find(node_of(std::string(name)));
    if (it == status_.end() || it->second.health < hannibal_msg_HEALTH_READY) missing += " " + std::string(name);
  }
  incomplete_reason_ = "start-up timed out waiting for:" + missing;
  return false;
}

void Run::apply_faults(double sim_time) {
  for (ProcessFault& f : faults_) {
    if (f.done || sim_time + 1e-9 < f.t) continue;
    f.done = true;
    switch (f.action) {
      case scenario::FaultAction::kill:
        spdlog::info("t={:.3f}: fault kill {}", sim_time, f.target);
        std::cout << "[hannibal] t=" << sim_time << " s: kill " << f.target << std::endl;
        supervisor_->signal(f.target, SIGKILL, "fault at t=" + std::to_string(f.t));
        break;
      case scenario::FaultAction::pause:
        std::cout << "[hannibal] t=" << sim_time << " s: pause " << f.target << std::endl;
        supervisor_->signal(f.target, SIGSTOP, "fault pause at t=" + std::to_string(f.t));
        break;
      case scenario::FaultAction::resume:
        std::cout << "[hannibal] t=" << sim_time << " s: resume " << f.target << std::endl;
        supervisor_->signal(f.target, SIGCONT, "fault resume at t=" + std::to_string(f.t));
        break;
      case scenario::FaultAction::restart: {
        std::cout << "[hannibal] t=" << sim_time << " s: restart " << f.target << std::endl;
        if (supervisor_->running(f.target)) {
          supervisor_->signal(f.target, SIGKILL, "restart at t=" + std::to_string(f.t));
          while (supervisor_->running(f.target)) {
            supervisor_->reap();
            usleep(1000);
          }
        }
        const auto tick = static_cast<long>(std::llround(f.t * 1000.0 / scenario_.controller.tick_ms));
        supervisor_->restart(f.target, {"--start-tick", std::to_string(tick)});
        break;
      }
      default:
        break;  // physics and bus apply their own faults from the scenario, at exact ticks
    }
  }
}

void Run::print_progress(bool force) {
  const auto now = Clock::now();
  if (!force && now - last_progress_ < std::chrono::seconds(1)) return;
  last_progress_ = now;
  if (!options_.progress) return;
  const double wall = std::chrono::duration<double>(now - started_).count();
  double sim = 0;
  double distance = 0;
  double util = 0;
  if (auto it = status_.find(hannibal_msg_NODE_PHYSICS); it != status_.end()) {
    sim = it->second.sim_time;
    distance = it->second.distance_m;
  }
  if (auto it = status_.find(hannibal_msg_NODE_BUS); it != status_.end()) util = it->second.bus_utilization;
  std::printf("[hannibal] t=%6.1f/%.1f s  rtf %5.2fx  distance %6.3f m  bus %5.2f %%\n", sim, scenario_.duration_s,
              wall > 0 ? sim / wall : 0.0, distance, 100.0 * util);
  std::fflush(stdout);
}

void Run::loop() {
  for (;;) {
    std::array<dds_attach_t, 4> fired{};
    waitset_->wait(fired, DDS_MSECS(50));
    if (shutdown_->requested()) {
      incomplete_reason_ = "interrupted by signal " + std::to_string(shutdown_->signal_number());
      std::cout << "[hannibal] interrupted: stopping the cluster" << std::endl;
      return;
    }
    handle_status();
    double sim = 0;
    if (auto it = status_.find(hannibal_msg_NODE_PHYSICS); it != status_.end()) sim = it->second.sim_time;
    apply_faults(sim);
    for (const std::string& name : supervisor_->reap()) {
      const ChildRecord& r = supervisor_->records().at(name);
      spdlog::info("{} {}", name, r.events.back());
      if (name == "physics" && r.exit_code == 0 && physics_done_) continue;
      if (!r.killed_by_fault) std::cout << "[hannibal] " << name << " " << r.events.back() << std::endl;
      if (r.spec.required) {
        if (!(physics_done_ && r.exit_code == 0)) {
          incomplete_reason_ = name + " " + r.events.back();
          return;
        }
      }
    }
    print_progress(false);
    if (physics_done_) {
      complete_ = true;
      return;
    }
  }
}

void Run::finish_children() {
  // Ask everyone to stop, then make sure they did.
  hannibal_msg_RunControl stop{};
  stop.seq = ++control_seq_;
  stop.kind = hannibal_msg_CONTROL_STOP;
  control_writer_->write(stop);
  const auto deadline = Clock::now() + std::chrono::seconds(complete_ ? 5 : 0);
  while (supervisor_->any_running() && Clock::now() < deadline) {
    supervisor_->reap();
    usleep(10000);
  }
  supervisor_->stop_all(std::chrono::milliseconds(3000));
}

int Run::write_results() {
  RunFacts facts;
  facts.scenario = &scenario_;
  facts.run_dir = run_dir_;
  facts.domain_id = domain_;
  facts.wall_time_s = std::chrono::duration<double>(Clock::now() - started_).count();
  facts.complete = complete_;
  facts.incomplete_reason = incomplete_reason_;
  facts.supervisor = supervisor_.get();
  facts.afsm_count = afsm_count_;
  nlohmann::json summary = build_summary(facts);
  {
    std::ofstream out(run_dir_ / "summary.json");
    out << summary.dump(2) << "\n";
  }
  // Contract files exist even when a process died before writing them.
  for (const char* file : {"telemetry.csv", "bus.csv"}) {
    if (!std::filesystem::exists(run_dir_ / file)) std::ofstream(run_dir_ / file).flush();
  }
  for (std::string_view name : scenario::kProcessNames) {
    const auto log = run_dir_ / "logs" / (std::string(name) + ".log");
    if (!std::filesystem::exists(log)) std::ofstream(log).flush();
  }

  std::vector<std::filesystem::path> plots;
  if (options_.plots) {
    try {
      plots = draw_report(run_dir_);
    } catch (const std::exception& e) {
      std::cout << "[hannibal] no plots: " << e.what() << "\n";
    }
  }

  // The short table.
  std::printf("\n%-22s %s\n", "scenario", summary["scenario"].get<std::string>().c_str());
  std::printf("%-22s %.2f s sim, %.2f s wall, %.2fx real time%s\n", "time", summary["sim_time_s"].get<double>(),
              summary["wall_time_s"].get<double>(), summary["real_time_factor"].get<double>(),
              complete_ ? "" : "  (INCOMPLETE)");
  std::printf("%-22s %.3f m, heading %+.1f deg, %s\n", "distance", summary["distance_m"].get<double>(),
              summary["heading_change_deg"].get<double>(), summary["fell"].get<bool>() ? "FELL" : "no fall");
  std::printf("%-22s roll %.2f deg, pitch %.2f deg\n", "max tilt", summary["max_abs_roll_deg"].get<double>(),
              summary["max_abs_pitch_deg"].get<double>());
  std::string duty;
  for (const char* leg : kLegs) {
    const auto& d = summary["duty_factor"][leg];
    char buf[32];
    std::snprintf(buf, sizeof buf, " %s %.2f", leg, d.is_number() ? d.get<double>() : std::nan(""));
    duty += buf;
  }
  std::printf("%-22s%s\n", "duty factor", duty.c_str());
  const auto& bus = summary["bus"];
  std::printf("%-22s %.2f %% used, %s frames, %s dropped, %s NACKed\n", "bus",
              100.0 * bus.value("utilization", 0.0), bus.value("frames", nlohmann::json(0)).dump().c_str(),
              bus.value("dropped", nlohmann::json(0)).dump().c_str(), bus.value("nacked", nlohmann::json(0)).dump().c_str());
  std::printf("%-22s %s\n", "deadline misses", summary["deadline_misses"].dump().c_str());
  for (const auto& c : summary["checks"]) {
    std::printf("  [%s] %-20s %s\n", c["passed"].get<bool>() ? "pass" : "FAIL", c["name"].get<std::string>().c_str(),
                c["detail"].get<std::string>().c_str());
  }
  std::printf("%-22s %s\n", "verdict", summary["passed"].get<bool>() ? "PASSED" : "FAILED");
  std::printf("%-22s %s\n", "run directory", run_dir_.string().c_str());
  for (const auto& p : plots) std::printf("%-22s %s\n", "plot", p.string().c_str());
  std::fflush(stdout);
  return summary["passed"].get<bool>() ? kExitOk : kExitExpectationsFailed;
}

int Run::execute() {
  // Signals first, before any thread exists, so that every thread inherits the mask.
  shutdown_ = std::make_unique<tp::ShutdownSignal>();
  run_dir_ = make_run_dir(options_, scenario_);
  {
    std::ofstream out(run_dir_ / "scenario.yaml");
    out << scenario::to_yaml(scenario_);
  }
  if (!options_.out) update_latest(run_dir_);
  if (options_.domain) {
    domain_ = *options_.domain;
  } else {
    lease_ = std::make_unique<tp::DomainLease>(static_cast<std::uint64_t>(getpid()));
    domain_ = lease_->id();
  }
  std::cout << "[hannibal] " << scenario_.name << ": run directory " << run_dir_.string() << ", DDS domain " << domain_
            << std::endl;

  for (const scenario::Fault& f : scenario_.faults) {
    using A = scenario::FaultAction;
    if (f.action == A::kill || f.action == A::restart || f.action == A::pause || f.action == A::resume) {
      faults_.push_back({f.t, f.action, f.target});
    }
  }

  participant_ = std::make_unique<tp::Participant>(domain_);
  status_topic_ = std::make_unique<tp::Topic<hannibal_msg_Status>>(*participant_, tp::topics::status(), tp::qos::status());
  status_reader_ = std::make_unique<tp::Reader<hannibal_msg_Status>>(*participant_, *status_topic_, tp::qos::status());
  control_topic_ =
      std::make_unique<tp::Topic<hannibal_msg_RunControl>>(*participant_, tp::topics::control(), tp::qos::control());
  control_writer_ =
      std::make_unique<tp::Writer<hannibal_msg_RunControl>>(*participant_, *control_topic_, tp::qos::control());
  stop_guard_ = std::make_unique<tp::GuardCondition>(*participant_);
  shutdown_->attach(stop_guard_->handle());
  waitset_ = std::make_unique<tp::WaitSet>(*participant_);
  waitset_->attach(status_reader_->condition(), 1);
  waitset_->attach(stop_guard_->handle(), 2);

  supervisor_ = std::make_unique<Supervisor>(run_dir_ / "logs");
  started_ = Clock::now();
  last_progress_ = started_;
  try {
    start_children();
  } catch (const std::exception& e) {
    incomplete_reason_ = e.what();
    std::cerr << "hannibal launch: " << e.what() << "\n";
    supervisor_->stop_all(std::chrono::milliseconds(2000));
    write_results();
    return kExitExpectationsFailed;
  }
  if (wait_ready()) {
    std::cout << "[hannibal] all " << scenario::kProcessNames.size() << " processes ready; starting" << std::endl;
    hannibal_msg_RunControl start{};
    start.seq = ++control_seq_;
    start.kind = hannibal_msg_CONTROL_START;
    control_writer_->write(start);
    started_ = Clock::now();
    loop();
  } else {
    std::cout << "[hannibal] " << incomplete_reason_ << std::endl;
  }
  print_progress(true);
  finish_children();
  return write_results();
}

int launch_in_process(const LaunchOptions& options, const scenario::Scenario& s) {
  const std::filesystem::path run_dir = make_run_dir(options, s);
  std::ofstream(run_dir / "scenario.yaml") << scenario::to_yaml(s);
  if (!options.out) update_latest(run_dir);
  const char* hosting = options.hosting == Hosting::distributed ? "distributed" : "centralised";
  std::cout << "[hannibal] " << s.name << ": in-process (" << hosting << "), run directory " << run_dir.string()
            << std::endl;
  RunFacts facts;
  facts.scenario = &s;
  facts.run_dir = run_dir;
  const auto t0 = Clock::now();
  InProcessResult r;
  try {
    r = run_inprocess(s, {.hosting = options.hosting, .out_dir = run_dir});
    facts.complete = true;
  } catch (const std::exception& e) {
    facts.incomplete_reason = e.what();
    std::cerr << "hannibal launch: " << e.what() << "\n";
  }
  facts.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  facts.afsm_count = {{"total", r.afsm_count}};
  nlohmann::json summary = build_summary(facts);
  summary["in_process"] = {{"hosting", hosting},
                           {"physics_s", r.physics_s},
                           {"controller_s", r.controller_s},
                           {"bus_s", r.bus_s}};
  std::ofstream(run_dir / "summary.json") << summary.dump(2) << "\n";
  std::vector<std::filesystem::path> plots;
  if (options.plots) {
    try {
      plots = draw_report(run_dir);
    } catch (const std::exception& e) {
      std::cout << "[hannibal] no plots: " << e.what() << "\n";
    }
  }
  std::printf("%-22s %.2f s sim, %.2f s wall (physics %.2f s, controllers %.2f s, bus %.2f s)\n", "time",
              summary["sim_time_s"].get<double>(), facts.wall_time_s, r.physics_s, r.controller_s, r.bus_s);
  std::printf("%-22s %.3f m, heading %+.1f deg, %s\n", "distance", summary["distance_m"].get<double>(),
              summary["heading_change_deg"].get<double>(), summary["fell"].get<bool>() ? "FELL" : "no fall");
  for (const auto& c : summary["checks"]) {
    std::printf("  [%s] %-20s %s\n", c["passed"].get<bool>() ? "pass" : "FAIL", c["name"].get<std::string>().c_str(),
                c["detail"].get<std::string>().c_str());
  }
  std::printf("%-22s %s\n%-22s %s\n", "verdict", summary["passed"].get<bool>() ? "PASSED" : "FAILED", "run directory",
              run_dir.string().c_str());
  for (const auto& p : plots) std::printf("%-22s %s\n", "plot", p.string().c_str());
  return summary["passed"].get<bool>() ? kExitOk : kExitExpectationsFailed;
}

}  // namespace

int launch(const LaunchOptions& options) {
  scenario::Scenario s;
  try {
    s = scenario::load_scenario(options.scenario_file);
  } catch (const scenario::ScenarioError& e) {
    std::cerr << "hannibal launch: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (options.seed) s.seed = *options.seed;
  if (options.mode) s.mode = *options.mode;
  if (options.duration_s) {
    s.duration_s = *options.duration_s;
    for (const auto& c : s.commands) {
      if (c.t > s.duration_s) {
        std::cerr << "hannibal launch: " << options.scenario_file.string() << ":" << c.line
                  << ": key 'commands': t=" << c.t << " is after --duration " << s.duration_s << "\n";
        return kExitBadInput;
      }
    }
  }
  if (options.in_process) return launch_in_process(options, s);
  for (const char* program : {"physics_server", "bus_emulator", "body_process", "leg_process"}) {
    if (access((options.bin_dir / program).c_str(), X_OK) != 0) {
      std::cerr << "hannibal launch: missing executable " << (options.bin_dir / program).string() << "\n";
      return kExitBadInput;
    }
  }
  Run run(options, std::move(s));
  return run.execute();
}

}  // namespace hannibal::launcher
