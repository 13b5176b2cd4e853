#include "hannibal/launcher/cluster_run.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/launcher/remote.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/signals.hpp"

namespace hannibal::launcher {

namespace {

using Clock = std::chrono::steady_clock;
namespace tp = hannibal::transport;
// How far ahead of START the realtime origin (the wall time of tick 0) lies. A server whose
// control reader has just matched the launcher's writer can get START up to about 200 ms
// late (measured under SCHED_FIFO, one start in 30 even once the writer has matched all
// nine readers: the reader's side of the reliable handshake), and every tick it is late for
// is a deadline missed by all seven controllers.
constexpr std::chrono::milliseconds kRealtimeStartAhead{500};

// The status topic's key of a process: its node id (model/node.hpp), or physics' and the bus's.
int status_key(std::string_view process) {
  if (process == "physics") return hannibal_msg_NODE_PHYSICS;
  if (process == "bus") return hannibal_msg_NODE_BUS;
  const auto n = model::node_from_name(process);
  return n && model::is_node(*n) ? *n : -1;
}

struct ProcessFault {
  double t;
  scenario::FaultAction action;
  std::string target;
  bool done = false;
};

class Run {
 public:
  Run(const LaunchOptions& o, scenario::Scenario s, const HostsFile* hosts)
      : options_(o), scenario_(std::move(s)), hosts_(hosts) {}

  int execute();

 private:
  void start_children();
  bool wait_ready();
  bool control_matched(Clock::time_point deadline);
  void loop();
  void handle_status();
  void apply_faults(double sim_time);
  void print_progress(bool force);
  void finish_children();
  void announce_exit(const std::string& name, const ChildRecord& r);
  int write_results();

  std::vector<std::string> common_args(const std::string& process) const;

  bool start_supervisor();

  const LaunchOptions& options_;
  scenario::Scenario scenario_;
  const HostsFile* hosts_;  // a multi-host run's placement, or nullptr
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
  std::unique_ptr<tp::Participant> agent_participant_;  // multi-host: the agents' domain
  RemoteSupervisor* remote_ = nullptr;                  // supervisor_, in a multi-host run
  std::unique_ptr<ProcessSupervisor> supervisor_;
  std::map<int, hannibal_msg_Status> status_;  // by status_key()
  std::vector<ProcessFault> faults_;
  Clock::time_point started_;
  double startup_s_ = 0.0;
  double shutdown_s_ = 0.0;
  Clock::time_point last_progress_;
  bool physics_done_ = false;
  Clock::time_point physics_done_at_{};
  // The bus traces the last tick after physics has stepped it: STOP waits for its DONE too
  // (bounded), or its bus.csv could miss the last tick under load.
  bool bus_done_ = false;
  bool complete_ = false;
  std::string incomplete_reason_;
  std::string unannounced_exit_;  // the first controller that ended outside the scenario
  nlohmann::json afsm_count_ = nlohmann::json::object();
};

std::vector<std::string> Run::common_args(const std::string& process) const {
  std::vector<std::string> a = {"--domain",   std::to_string(domain_),
                                "--scenario", (run_dir_ / "scenario.yaml").string(),
                                "--run-dir",  run_dir_.string()};
  if (process.rfind("leg_", 0) == 0) {
    a.emplace_back("--leg");
    a.push_back(process.substr(4));
  }
  return a;
}

void Run::start_children() {
  for (std::string_view name : scenario::kProcessNames) {
    const std::string n(name);
    ChildSpec spec;
    spec.name = n;
    spec.program = options_.bin_dir / std::string(program_of(n));
    spec.args = common_args(n);
    spec.required = n == "physics" || n == "bus";
    supervisor_->start(spec);
  }
}

void Run::handle_status() {
  status_reader_->take([&](const hannibal_msg_Status& st, const dds_sample_info_t&) {
    if (!hannibal::cluster::health_of(st)) return;  // not a process of ours, or no health
    status_[st.node] = st;
    if (st.afsm_count > 0) {
      const std::string name(model::process_name(st.node));
      if (!name.empty()) afsm_count_[name] = st.afsm_count;
    }
    if (st.node == hannibal_msg_NODE_PHYSICS && st.health == hannibal_msg_HEALTH_DONE &&
        !physics_done_) {
      physics_done_ = true;
      physics_done_at_ = Clock::now();
    }
    if (st.node == hannibal_msg_NODE_BUS && st.health == hannibal_msg_HEALTH_DONE) bus_done_ = true;
  });
}

// A process is ready once its control reader has matched the launcher's control writer,
// but discovery is two-sided: the writer may not have matched that reader yet. A START
// written then reached the bus 200 ms late in one start of four under SCHED_FIFO (126
// deadline misses at the start of a realtime run). Waiting for all nine cut that to one
// start in 30; the realtime origin's lead (kRealtimeStartAhead) covers the rest.
bool Run::control_matched(Clock::time_point deadline) {
  const auto remaining =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
  const std::array<tp::MatchTarget, 1> readers{tp::match_target(
      *control_writer_, static_cast<std::uint32_t>(scenario::kProcessNames.size()))};
  try {
    const tp::MatchWait result = tp::wait_for_matches(
        *participant_, readers, std::max(remaining, std::chrono::milliseconds(0)),
        stop_guard_->handle());
    if (result == tp::MatchWait::matched) return true;
    incomplete_reason_ = result == tp::MatchWait::aborted
                             ? "interrupted during start-up"
                             : "start-up timed out: the control writer matched " +
                                   std::to_string(control_writer_->matched_readers()) + " of " +
                                   std::to_string(scenario::kProcessNames.size()) + " processes";
  } catch (const std::exception& e) {
    incomplete_reason_ = std::string("start-up: ") + e.what();
  }
  return false;
}

bool Run::wait_ready() {
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(options_.startup_timeout_s));
  while (Clock::now() < deadline) {
    std::array<dds_attach_t, 4> fired{};
    waitset_->wait(fired, DDS_MSECS(100));
    if (shutdown_->requested()) {
      incomplete_reason_ = "interrupted during start-up";
      return false;
    }
    handle_status();
    for (const std::string& name : supervisor_->reap()) {
      incomplete_reason_ =
          name + " exited during start-up (" + supervisor_->records().at(name).events.back() + ")";
      if (!supervisor_->failure().empty()) incomplete_reason_ = supervisor_->failure();
      return false;
    }
    int ready = 0;
    for (std::string_view name : scenario::kProcessNames) {
      auto it = status_.find(status_key(name));
      if (it != status_.end() && it->second.health >= hannibal_msg_HEALTH_READY) ++ready;
    }
    if (ready == static_cast<int>(scenario::kProcessNames.size())) return control_matched(deadline);
  }
  std::string missing;
  for (std::string_view name : scenario::kProcessNames) {
    auto it = status_.find(status_key(name));
    if (it == status_.end() || it->second.health < hannibal_msg_HEALTH_READY)
      missing += " " + std::string(name);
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
        if (!supervisor_->signal(f.target, SIGCONT, "fault resume at t=" + std::to_string(f.t))) {
          // It died while paused: physics and the bus, back to waiting for it at this tick
          // (for as long as a rejoining node), hear again that nothing will answer.
          if (auto it = supervisor_->records().find(f.target); it != supervisor_->records().end())
            announce_exit(f.target, it->second);
        }
        break;
      case scenario::FaultAction::restart: {
        std::cout << "[hannibal] t=" << sim_time << " s: restart " << f.target << std::endl;
        if (supervisor_->running(f.target)) {
          supervisor_->signal(f.target, SIGKILL, "restart at t=" + std::to_string(f.t));
          while (supervisor_->running(f.target)) {
            supervisor_->wait_for_exit(std::chrono::milliseconds(100));
            supervisor_->reap();
          }
        }
        const auto tick =
            static_cast<long>(std::llround(f.t * 1000.0 / scenario_.controller.tick_ms));
        supervisor_->restart(f.target, {"--start-tick", std::to_string(tick)});
        break;
      }
      default: break;  // physics and bus apply their own faults from the scenario, at exact ticks
    }
  }
}

// A controller ended without the scenario ending it: physics and the bus stop waiting for
// it at once (they would otherwise wait lockstep.deadline_ms), and the run is not the one
// the scenario describes, so it is incomplete.
void Run::announce_exit(const std::string& name, const ChildRecord& r) {
  const auto node = model::node_from_name(name);
  if (!node || !model::is_node(*node)) return;
  double sim = 0;
  if (auto it = status_.find(hannibal_msg_NODE_PHYSICS); it != status_.end())
    sim = it->second.sim_time;
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const std::string how = r.term_signal != 0 ? "killed by signal " + std::to_string(r.term_signal)
                                             : "exited with code " + std::to_string(r.exit_code);
  const hannibal_msg_RunControl c = hannibal::cluster::node_exited_control(*node, how, now);
  if (const dds_return_t rc = control_writer_->write(c); rc < 0)
    spdlog::warn("{}'s exit not announced: {}", name, tp::dds_error_text(rc));
  spdlog::warn("{} {} unannounced near t={:.2f}; announced to physics and the bus", name, how, sim);
  if (unannounced_exit_.empty())
    unannounced_exit_ = fmt::format("{} {} near t={:.2f} s (not a scenario fault)", name, how, sim);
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
  if (auto it = status_.find(hannibal_msg_NODE_BUS); it != status_.end())
    util = it->second.bus_utilization;
  // The figures first, so the line reads the same with a note after them (the viewer's URL).
  const std::string note = options_.progress_note ? options_.progress_note() : std::string();
  std::printf("[hannibal] t=%6.1f/%.1f s  rtf %5.2fx  distance %6.3f m  bus %5.2f %%%s%s\n", sim,
              scenario_.duration_s, wall > 0 ? sim / wall : 0.0, distance, 100.0 * util,
              note.empty() ? "" : "  ", note.c_str());
  std::fflush(stdout);
}

void Run::loop() {
  for (;;) {
    std::array<dds_attach_t, 4> fired{};
    // A child's end is seen by its pidfd on the next wake-up: at most this late.
    waitset_->wait(fired, DDS_MSECS(20));
    if (shutdown_->requested()) {
      incomplete_reason_ = "interrupted by signal " + std::to_string(shutdown_->signal_number());
      std::cout << "[hannibal] interrupted: stopping the cluster" << std::endl;
      return;
    }
    handle_status();
    double sim = 0;
    if (auto it = status_.find(hannibal_msg_NODE_PHYSICS); it != status_.end())
      sim = it->second.sim_time;
    apply_faults(sim);
    const std::vector<std::string> exited = supervisor_->reap();
    // A host lost (multi-host): the run is not the scenario's any more and cannot wait for
    // the processes it took along.
    if (const std::string failure = supervisor_->failure(); !failure.empty()) {
      std::cout << "[hannibal] " << failure << ": stopping the cluster" << std::endl;
      incomplete_reason_ = failure;
      return;
    }
    for (const std::string& name : exited) {
      const ChildRecord& r = supervisor_->records().at(name);
      spdlog::info("{} {}", name, r.events.back());
      if (name == "physics" && r.exit_code == 0 && physics_done_) continue;
      if (!r.killed_by_fault) {
        std::cout << "[hannibal] " << name << " " << r.events.back() << std::endl;
        if (!r.spec.required) announce_exit(name, r);
      }
      if (r.spec.required) {
        if (!(physics_done_ && r.exit_code == 0)) {
          incomplete_reason_ = name + " " + r.events.back();
          return;
        }
      }
    }
    print_progress(false);
    if (physics_done_ && !bus_done_) {
      if (Clock::now() - physics_done_at_ < std::chrono::seconds(2)) continue;
      spdlog::warn("the bus did not report DONE within 2 s of physics; stopping anyway");
    }
    if (physics_done_) {
      complete_ = unannounced_exit_.empty();
      if (!complete_) incomplete_reason_ = unannounced_exit_;
      return;
    }
  }
}

void Run::finish_children() {
  // Ask everyone to stop, then make sure they did.
  hannibal_msg_RunControl stop{};
  stop.kind = hannibal_msg_CONTROL_STOP;
  if (const dds_return_t rc = control_writer_->write(stop); rc < 0)
    spdlog::warn("STOP not sent: {}", tp::dds_error_text(rc));
  // Woken by each child's end (its pidfd), not by a timer.
  const auto deadline = Clock::now() + std::chrono::seconds(complete_ ? 5 : 0);
  for (supervisor_->reap(); supervisor_->any_running() && Clock::now() < deadline;
       supervisor_->reap()) {
    supervisor_->wait_for_exit(
        std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()));
  }
  supervisor_->stop_all(std::chrono::milliseconds(3000));
}

int Run::write_results() {
  RunFacts facts;
  facts.scenario = &scenario_;
  facts.run_dir = run_dir_;
  facts.domain_id = domain_;
  facts.wall_time_s = std::chrono::duration<double>(Clock::now() - started_).count();
  facts.startup_s = startup_s_;
  facts.shutdown_s = shutdown_s_;
  facts.complete = complete_;
  facts.incomplete_reason = incomplete_reason_;
  facts.supervisor = supervisor_.get();
  if (remote_ != nullptr) facts.hosts = remote_->hosts_json();
  facts.afsm_count = afsm_count_;
  for (std::string_view name : scenario::kProcessNames) {
    const auto log = run_dir_ / "logs" / (std::string(name) + ".log");
    if (!std::filesystem::exists(log)) std::ofstream(log).flush();
  }
  return close_run_dir(options_, facts);
}

bool Run::start_supervisor() {
  if (hosts_ == nullptr) {
    supervisor_ = std::make_unique<Supervisor>(run_dir_ / "logs");
    return true;
  }
  std::ifstream in(run_dir_ / "scenario.yaml", std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  agent_participant_ = std::make_unique<tp::Participant>(hosts_->agent_domain);
  auto remote = std::make_unique<RemoteSupervisor>(*agent_participant_, *hosts_, domain_,
                                                   text.str(), run_dir_);
  remote_ = remote.get();
  supervisor_ = std::move(remote);
  try {
    remote_->connect(std::chrono::seconds(15));
  } catch (const std::exception& e) {
    incomplete_reason_ = e.what();
    return false;
  }
  std::cout << "[hannibal] " << hosts_->agents.size() << " agents answered on agent domain "
            << hosts_->agent_domain << std::endl;
  return true;
}

int Run::execute() {
  // Signals first, before any thread exists, so that every thread inherits the mask.
  shutdown_ = std::make_unique<tp::ShutdownSignal>();
  run_dir_ = open_run_dir(options_, scenario_);
  if (options_.domain) {
    domain_ = *options_.domain;
  } else {
    lease_ = std::make_unique<tp::DomainLease>(static_cast<std::uint64_t>(getpid()));
    domain_ = lease_->id();
  }
  std::cout << "[hannibal] " << scenario_.name << ": run directory " << run_dir_.string()
            << ", DDS domain " << domain_ << std::endl;

  for (const scenario::Fault& f : scenario_.faults) {
    using A = scenario::FaultAction;
    if (f.action == A::kill || f.action == A::restart || f.action == A::pause ||
        f.action == A::resume) {
      faults_.push_back({f.t, f.action, f.target});
    }
  }

  // A multi-host run's participants bind to the launcher's address on the hosts' network.
  if (hosts_ != nullptr) tp::set_process_network(hosts_->launcher_network());
  participant_ = std::make_unique<tp::Participant>(domain_);
  // After the run's own participant: the first one configures the domain in this process
  // (interface and peers), and a hook's participant must not bind it to loopback first.
  if (options_.on_domain) options_.on_domain(domain_);
  status_topic_ = std::make_unique<tp::Topic<hannibal_msg_Status>>(
      *participant_, hannibal::cluster::topics::status(), tp::qos::status());
  status_reader_ = std::make_unique<tp::Reader<hannibal_msg_Status>>(*participant_, *status_topic_,
                                                                     tp::qos::status());
  control_topic_ = std::make_unique<tp::Topic<hannibal_msg_RunControl>>(
      *participant_, hannibal::cluster::topics::control(), tp::qos::control());
  control_writer_ = std::make_unique<tp::Writer<hannibal_msg_RunControl>>(
      *participant_, *control_topic_, tp::qos::control());
  stop_guard_ = std::make_unique<tp::GuardCondition>(*participant_);
  shutdown_->attach(stop_guard_->handle());
  waitset_ = std::make_unique<tp::WaitSet>(*participant_);
  waitset_->attach(status_reader_->condition(), 1);
  waitset_->attach(stop_guard_->handle(), 2);

  started_ = Clock::now();
  last_progress_ = started_;
  if (!start_supervisor()) {
    std::cerr << "hannibal launch: " << incomplete_reason_ << "\n";
    write_results();
    return kExitExpectationsFailed;
  }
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
    std::cout << "[hannibal] all " << scenario::kProcessNames.size() << " processes ready; starting"
              << std::endl;
    hannibal_msg_RunControl start{};
    start.kind = hannibal_msg_CONTROL_START;
    // Realtime: physics and the bus tick from this one wall time, ahead so that both have
    // START before it comes (lockstep ignores it).
    start.fvalue = std::chrono::duration<double>(
                       (std::chrono::system_clock::now() + kRealtimeStartAhead).time_since_epoch())
                       .count();
    control_writer_->write(start);
    const auto now = Clock::now();
    startup_s_ = std::chrono::duration<double>(now - started_).count();
    started_ = now;
    loop();
  } else {
    std::cout << "[hannibal] " << incomplete_reason_ << std::endl;
  }
  print_progress(true);
  const auto stopping = Clock::now();
  finish_children();
  shutdown_s_ = std::chrono::duration<double>(Clock::now() - stopping).count();
  return write_results();
}

}  // namespace

int run_cluster(const LaunchOptions& options, scenario::Scenario s, const HostsFile* hosts) {
  Run run(options, std::move(s), hosts);
  return run.execute();
}

}  // namespace hannibal::launcher
