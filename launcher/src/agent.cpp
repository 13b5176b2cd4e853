#include "hannibal/launcher/agent.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/agent_types.hpp"
#include "hannibal/launcher/agent_auth.hpp"
#include "hannibal/launcher/agent_wire.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/launcher/hosts.hpp"
#include "hannibal/launcher/supervisor.hpp"
#include "hannibal/scenario/scenario.hpp"
#include "hannibal/transport/signals.hpp"

namespace hannibal::launcher {

namespace {

using Clock = std::chrono::steady_clock;
namespace tp = hannibal::transport;

constexpr std::size_t kMaxScenarioBytes = std::size_t{1} << 20;

// The only signals a launcher may ask for: the process faults of a scenario and a stop.
bool allowed_signal(long signo) {
  return signo == SIGKILL || signo == SIGSTOP || signo == SIGCONT || signo == SIGTERM;
}

// This run of the agent: requests name it, so a restarted agent is not replayed what the
// launcher's durable writer still holds for its earlier run.
std::uint64_t new_incarnation() {
  std::random_device device;
  const std::uint64_t high = device();
  const std::uint64_t low = device();
  return ((high << 32U) ^ low) | 1U;  // never 0 (a launcher's heartbeat)
}

// The sessions that ended, remembered so that a late or replayed request cannot reopen one.
constexpr std::size_t kEndedSessionsKept = 4096;
// Launcher names whose unverifiable heartbeats were logged (once each, up to this many).
constexpr std::size_t kWarnedLaunchersKept = 64;

class Agent {
 public:
  Agent(const AgentOptions& o, std::string token)
      : options_(o), token_(std::move(token)), incarnation_(new_incarnation()) {}
  int run();

 private:
  struct Session {
    std::filesystem::path dir;
    std::unique_ptr<Supervisor> supervisor;
    Clock::time_point last_heard;
    std::uint32_t last_request = 0;         // request ids only grow: an older one is a replay
    std::uint32_t last_launcher_count = 0;  // likewise the launcher's heartbeat count
  };

  void handle_request(const hannibal_agent_Request& r);
  bool authentic(const hannibal_agent_Request& r);
  void launcher_heartbeat(const hannibal_agent_Heartbeat& h);
  void remember_ended(std::uint64_t id);
  void spawn(const hannibal_agent_Request& r);
  void end_session(std::uint64_t id, std::chrono::milliseconds grace);
  void send_files(std::uint64_t id, const Session& s);
  void report_exits(std::uint64_t id, Session& s);
  void event(std::uint64_t session, std::uint32_t request, hannibal_agent_EventKind kind,
             const std::string& process, const std::string& text, const ChildRecord* r = nullptr);
  void heartbeat();

  const AgentOptions& options_;
  std::string token_;
  std::unique_ptr<tp::Participant> participant_;
  std::unique_ptr<AgentEndpoints> endpoints_;
  std::uint64_t incarnation_;
  std::map<std::uint64_t, Session> sessions_;
  std::set<std::uint64_t> ended_;
  std::deque<std::uint64_t> ended_order_;
  std::set<std::string> warned_;  // launchers whose heartbeats did not verify, logged once
  std::uint32_t sequence_ = 0;
  Clock::time_point next_heartbeat_;
};

void Agent::event(std::uint64_t session, std::uint32_t request, hannibal_agent_EventKind kind,
                  const std::string& process, const std::string& text, const ChildRecord* r) {
  hannibal_agent_Event e{};
  e.session = session;
  e.request_id = request;
  copy_text(e.agent, options_.name);
  e.kind = kind;
  copy_text(e.process, process);
  copy_text(e.text, text);
  if (r != nullptr) {
    e.pid = r->pid;
    e.exit_code = r->exit_code;
    e.term_signal = r->term_signal;
    e.peak_rss_kb = r->peak_rss_kb;
  }
  sign(e, token_);
  if (const dds_return_t rc = endpoints_->event_writer.write(e); rc < 0)
    spdlog::error("event for {} not sent: {}", process, tp::dds_error_text(rc));
}

void Agent::heartbeat() {
  const auto now = Clock::now();
  if (now < next_heartbeat_) return;
  next_heartbeat_ = now + kAgentHeartbeatPeriod;
  hannibal_agent_Heartbeat h{};
  copy_text(h.name, options_.name);
  h.role = hannibal_agent_ROLE_AGENT;
  copy_text(h.address, options_.network.interface_name);
  h.count = ++sequence_;
  h.incarnation = incarnation_;
  sign(h, token_);
  if (const dds_return_t rc = endpoints_->heartbeat_writer.write(h); rc < 0)
    spdlog::warn("heartbeat not sent: {}", tp::dds_error_text(rc));
}

void Agent::spawn(const hannibal_agent_Request& r) {
  const std::string process = r.process;
  const std::string_view program = program_of(process);
  // Everything of the command line is built here; the request only picks among the nine.
  std::string problem;
  if (program.empty()) problem = "unknown process '" + process + "'";
  if (problem.empty() && r.domain > tp::kMaxDomainId)
    problem = "domain " + std::to_string(r.domain) + " out of range";
  tp::NetworkOptions network = options_.network;
  network.peers = tp::split_peers(r.peers);
  if (problem.empty()) {
    try {
      tp::validate(network);
    } catch (const std::invalid_argument& e) {
      problem = e.what();
    }
  }
  const std::size_t scenario_bytes = r.scenario != nullptr ? std::strlen(r.scenario) : 0;
  if (problem.empty() && (scenario_bytes == 0 || scenario_bytes > kMaxScenarioBytes))
    problem = "scenario missing or larger than 1 MiB";
  auto it = sessions_.find(r.session);
  if (problem.empty() && it != sessions_.end() && it->second.supervisor->running(process))
    problem = process + " is already running";
  if (!problem.empty()) {
    spdlog::warn("session {:016x}: spawn {} rejected: {}", r.session, process, problem);
    event(r.session, r.request_id, hannibal_agent_EVENT_REJECTED, process, problem);
    return;
  }
  if (it == sessions_.end()) {
    Session s;
    s.dir = options_.work_dir / fmt::format("session-{:016x}", r.session);
    std::filesystem::remove_all(s.dir);
    std::filesystem::create_directories(s.dir / "logs");
    s.supervisor = std::make_unique<Supervisor>(s.dir / "logs");
    s.last_heard = Clock::now();
    s.last_request = r.request_id;
    // Once per session, before its first process: the others read it while later ones start.
    std::ofstream(s.dir / "scenario.yaml", std::ios::binary)
        .write(r.scenario, static_cast<std::streamsize>(scenario_bytes));
    it = sessions_.emplace(r.session, std::move(s)).first;
    spdlog::info("session {:016x}: opened in {}", r.session, it->second.dir.string());
  }
  Session& s = it->second;
  const auto scenario_file = s.dir / "scenario.yaml";
  ChildSpec spec;
  spec.name = process;
  spec.program = options_.bin_dir / std::string(program);
  spec.args = {"--domain",    std::to_string(r.domain),
               "--scenario",  scenario_file.string(),
               "--run-dir",   s.dir.string(),
               "--interface", network.interface_name,
               "--peers",     tp::join_peers(network.peers)};
  if (process.rfind("leg_", 0) == 0) {
    spec.args.emplace_back("--leg");
    spec.args.push_back(process.substr(4));
  }
  if (r.start_tick > 0) {
    spec.args.emplace_back("--start-tick");
    spec.args.push_back(std::to_string(r.start_tick));
  }
  spec.required = process == "physics" || process == "bus";
  try {
    const pid_t pid = s.supervisor->start(spec);
    spdlog::info("session {:016x}: started {} pid {}", r.session, process, pid);
    event(r.session, r.request_id, hannibal_agent_EVENT_STARTED, process,
          "started pid " + std::to_string(pid), &s.supervisor->records().at(process));
  } catch (const std::exception& e) {
    spdlog::error("session {:016x}: {}", r.session, e.what());
    event(r.session, r.request_id, hannibal_agent_EVENT_REJECTED, process, e.what());
  }
}

void Agent::report_exits(std::uint64_t id, Session& s) {
  for (const std::string& name : s.supervisor->reap()) {
    const ChildRecord& rec = s.supervisor->records().at(name);
    spdlog::info("session {:016x}: {} {}", id, name, rec.events.back());
    event(id, 0, hannibal_agent_EVENT_EXITED, name, rec.events.back(), &rec);
  }
}

void Agent::send_files(std::uint64_t id, const Session& s) {
  std::vector<char> buffer(kFileChunkBytes);
  std::size_t files = 0;
  std::size_t bytes = 0;
  std::error_code walk_error;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(s.dir, walk_error)) {
    // Only the session's own regular files: a symlink planted there is never followed.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(entry.symlink_status(ec)) || ec) continue;
    const std::string rel = entry.path().lexically_relative(s.dir).string();
    if (rel == "scenario.yaml") continue;  // the launcher's own copy is the original
    std::ifstream in(entry.path(), std::ios::binary);
    std::uint64_t offset = 0;
    for (;;) {
      in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      const auto n = static_cast<std::size_t>(in.gcount());
      hannibal_agent_FileChunk c{};
      c.session = id;
      copy_text(c.agent, options_.name);
      copy_text(c.path, rel);
      c.offset = offset;
      c.last = !in;
      c.data._buffer = reinterpret_cast<std::uint8_t*>(buffer.data());
      c.data._length = static_cast<std::uint32_t>(n);
      c.data._maximum = static_cast<std::uint32_t>(buffer.size());
      c.data._release = false;
      sign(c, token_);
      // Reliable keep-all: blocks while the launcher's reader is behind.
      if (const dds_return_t rc = endpoints_->file_writer.write(c); rc < 0) {
        spdlog::error("session {:016x}: {} not sent: {}", id, rel, tp::dds_error_text(rc));
        break;
      }
      offset += n;
      bytes += n;
      heartbeat();  // a long transfer must not look like a dead host
      if (c.last) break;
    }
    ++files;
  }
  spdlog::info("session {:016x}: sent {} files, {} bytes", id, files, bytes);
}

void Agent::end_session(std::uint64_t id, std::chrono::milliseconds grace) {
  auto it = sessions_.find(id);
  if (it == sessions_.end()) {  // nothing started (all refused) or already ended
    remember_ended(id);
    event(id, 0, hannibal_agent_EVENT_FILES_DONE, "", "");
    return;
  }
  Session& s = it->second;
  s.supervisor->stop_all(grace);
  for (const auto& [name, rec] : s.supervisor->records()) {
    event(id, 0, hannibal_agent_EVENT_EXITED, name, rec.events.empty() ? "" : rec.events.back(),
          &rec);
  }
  send_files(id, s);
  // FILES_DONE travels on another writer, and DDS does not order samples across writers:
  // the chunks are acknowledged first, or the launcher could stop before the last ones.
  if (const dds_return_t rc = endpoints_->file_writer.wait_for_acks(DDS_SECS(10)); rc < 0)
    spdlog::warn("session {:016x}: file chunks not all acknowledged: {}", id,
                 tp::dds_error_text(rc));
  event(id, 0, hannibal_agent_EVENT_FILES_DONE, "", "");
  std::error_code ec;
  std::filesystem::remove_all(s.dir, ec);
  sessions_.erase(it);
  remember_ended(id);
  spdlog::info("session {:016x}: ended", id);
}

// Written by a launcher holding the token, for this run of the agent, and not seen before.
// What fails here is logged and not answered: a signed answer would echo fields that
// whoever sent the request chose, for the launcher to believe.
bool Agent::authentic(const hannibal_agent_Request& r) {
  if (!verify(r, token_)) {
    spdlog::warn(
        "session {:016x}: request {} ({}) rejected: wrong or missing token (its MAC "
        "does not verify); not answered",
        r.session, r.request_id, r.process);
    return false;
  }
  if (r.incarnation != incarnation_) {
    // The durable request history of a launcher that spoke to an earlier run of this agent.
    spdlog::info("session {:016x}: request {} for an earlier run of this agent; ignored", r.session,
                 r.request_id);
    return false;
  }
  auto it = sessions_.find(r.session);
  if (it != sessions_.end() && r.request_id <= it->second.last_request) {
    spdlog::warn("session {:016x}: request {} ({}) rejected: replayed request; not answered",
                 r.session, r.request_id, r.process);
    return false;
  }
  if (ended_.count(r.session) != 0) {
    if (r.kind == hannibal_agent_REQUEST_END) return true;  // ends it again: FILES_DONE
    // The launcher's own late request (its MAC verified): the answer names that request.
    spdlog::warn("session {:016x}: request {} ({}) rejected: session already ended", r.session,
                 r.request_id, r.process);
    event(r.session, r.request_id, hannibal_agent_EVENT_REJECTED, r.process,
          "session already ended");
    return false;
  }
  if (it != sessions_.end()) it->second.last_request = r.request_id;
  return true;
}

void Agent::remember_ended(std::uint64_t id) {
  if (!ended_.insert(id).second) return;
  ended_order_.push_back(id);
  if (ended_order_.size() > kEndedSessionsKept) {
    ended_.erase(ended_order_.front());
    ended_order_.pop_front();
  }
}

void Agent::launcher_heartbeat(const hannibal_agent_Heartbeat& h) {
  if (!verify(h, token_)) {
    if (warned_.size() < kWarnedLaunchersKept && warned_.insert(h.name).second)
      spdlog::warn("heartbeat of {} rejected: wrong or missing token (its MAC does not verify)",
                   h.name);
    return;
  }
  auto it = sessions_.find(h.session);
  if (it == sessions_.end() || h.count <= it->second.last_launcher_count) return;
  it->second.last_launcher_count = h.count;
  it->second.last_heard = Clock::now();
}

void Agent::handle_request(const hannibal_agent_Request& r) {
  if (options_.name != r.agent) return;  // for another agent
  if (!authentic(r)) return;
  switch (r.kind) {
    case hannibal_agent_REQUEST_SPAWN: spawn(r); break;
    case hannibal_agent_REQUEST_SIGNAL: {
      auto it = sessions_.find(r.session);
      if (!allowed_signal(r.signal_number) || it == sessions_.end()) {
        event(r.session, r.request_id, hannibal_agent_EVENT_REJECTED, r.process,
              "signal " + std::to_string(r.signal_number) + " refused");
        break;
      }
      spdlog::info("session {:016x}: signal {} to {}", r.session, r.signal_number, r.process);
      it->second.supervisor->signal(r.process, static_cast<int>(r.signal_number), "by launcher");
      break;
    }
    case hannibal_agent_REQUEST_END:
      end_session(r.session, std::chrono::milliseconds(std::min<std::uint32_t>(r.grace_ms, 10000)));
      break;
    default:
      event(r.session, r.request_id, hannibal_agent_EVENT_REJECTED, r.process, "unknown request");
  }
}

int Agent::run() {
  tp::ShutdownSignal shutdown;  // before any thread: every thread inherits the mask
  participant_ = std::make_unique<tp::Participant>(options_.domain, options_.network);
  endpoints_ = std::make_unique<AgentEndpoints>(*participant_);
  tp::GuardCondition stop(*participant_);
  shutdown.attach(stop.handle());
  tp::WaitSet waitset(*participant_);
  waitset.attach(endpoints_->request_reader.condition(), 1);
  waitset.attach(endpoints_->heartbeat_reader.condition(), 2);
  waitset.attach(stop.handle(), 3);
  spdlog::info("agent {}: domain {}, interface {}, peers {}, programs from {}", options_.name,
               options_.domain, options_.network.interface_name,
               tp::join_peers(options_.network.peers), options_.bin_dir.string());
  std::cout << "[hannibal agent] " << options_.name << " ready on "
            << options_.network.interface_name << ", domain " << options_.domain << std::endl;
  while (!shutdown.requested()) {
    std::array<dds_attach_t, 4> fired{};
    tp::check(waitset.wait(fired, DDS_MSECS(20)), "agent waitset");
    heartbeat();
    tp::check(endpoints_->heartbeat_reader.take(
                  [&](const hannibal_agent_Heartbeat& h, const dds_sample_info_t&) {
                    if (h.role == hannibal_agent_ROLE_LAUNCHER) launcher_heartbeat(h);
                  }),
              "agent heartbeats");
    std::vector<hannibal_agent_Request> requests;
    std::vector<std::string> scenarios;  // the loaned strings go back before we act
    tp::check(endpoints_->request_reader.take(
                  [&](const hannibal_agent_Request& r, const dds_sample_info_t&) {
                    requests.push_back(r);
                    scenarios.emplace_back(r.scenario != nullptr ? r.scenario : "");
                  }),
              "agent requests");
    for (std::size_t i = 0; i < requests.size(); ++i) {
      requests[i].scenario = scenarios[i].data();
      handle_request(requests[i]);
    }
    std::vector<std::uint64_t> silent;
    for (auto& [id, s] : sessions_) {
      report_exits(id, s);
      if (Clock::now() - s.last_heard > kAgentPeerTimeout) silent.push_back(id);
    }
    for (const std::uint64_t id : silent) {
      spdlog::warn("session {:016x}: launcher silent for {} ms; stopping its processes", id,
                   kAgentPeerTimeout.count());
      end_session(id, std::chrono::milliseconds(1000));
    }
  }
  spdlog::info("agent {}: signal {}; stopping", options_.name, shutdown.signal_number());
  for (auto& [id, s] : sessions_) s.supervisor->stop_all(std::chrono::milliseconds(2000));
  return 0;
}

// The sessions' directory holds scenarios the agent's processes run and the files it sends
// back: it must be this user's own, and nobody else's to write in. A path another user
// created first (a fixed name under /tmp) or a symlink is refused, never followed.
void make_private_work_dir(const std::filesystem::path& dir) {
  if (dir.has_parent_path()) std::filesystem::create_directories(dir.parent_path());
  if (mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST)
    throw std::runtime_error("work directory " + dir.string() + ": " + std::strerror(errno));
  struct stat st {};
  if (lstat(dir.c_str(), &st) != 0)
    throw std::runtime_error("work directory " + dir.string() + ": " + std::strerror(errno));
  if (!S_ISDIR(st.st_mode))
    throw std::runtime_error("work directory " + dir.string() +
                             ": not a directory (a symlink is not followed)");
  if (st.st_uid != geteuid())
    throw std::runtime_error("work directory " + dir.string() + ": owned by uid " +
                             std::to_string(st.st_uid) + ", not this user (" +
                             std::to_string(geteuid()) + ")");
  if ((st.st_mode & 0077U) != 0 && chmod(dir.c_str(), 0700) != 0)
    throw std::runtime_error("work directory " + dir.string() +
                             ": cannot make it mode 0700: " + std::strerror(errno));
}

}  // namespace

int run_agent(const AgentOptions& options) {
  std::string token;
  try {
    tp::validate(options.network);
    token = read_token_file(options.token_file);
    make_private_work_dir(options.work_dir);
  } catch (const std::exception& e) {
    std::cerr << "hannibal agent: " << e.what() << "\n";
    return kExitBadInput;
  }
  for (const char* program : {"physics_server", "bus_emulator", "body_process", "leg_process"}) {
    if (access((options.bin_dir / program).c_str(), X_OK) != 0) {
      std::cerr << "hannibal agent: missing executable " << (options.bin_dir / program).string()
                << "\n";
      return kExitBadInput;
    }
  }
  try {
    Agent agent(options, std::move(token));
    return agent.run();
  } catch (const std::exception& e) {  // e.g. no such interface: DDS cannot bind it
    spdlog::error("agent {}: {}", options.name, e.what());
    std::cerr << "hannibal agent: " << e.what() << "\n";
    return kExitExpectationsFailed;
  }
}

}  // namespace hannibal::launcher
