#include "hannibal/launcher/remote.hpp"

#include <signal.h>

#include <array>
#include <fstream>
#include <random>
#include <stdexcept>
#include <utility>

#include <spdlog/spdlog.h>

#include "hannibal/launcher/agent.hpp"
#include "hannibal/launcher/agent_auth.hpp"
#include "hannibal/launcher/agent_wire.hpp"

namespace hannibal::launcher {

namespace {

namespace tp = hannibal::transport;

std::uint64_t new_session_id() {
  std::random_device device;
  const std::uint64_t high = device();
  const std::uint64_t low = device();
  return ((high << 32U) ^ low) | 1U;  // never 0 (an agent's own heartbeat)
}

// A path an agent may write into the run directory: relative, without "..", not empty.
bool safe_relative(const std::filesystem::path& p) {
  if (p.empty() || p.is_absolute()) return false;
  for (const auto& part : p) {
    if (part == ".." || part == ".") return false;
  }
  return true;
}

}  // namespace

RemoteSupervisor::RemoteSupervisor(const tp::Participant& participant, HostsFile hosts,
                                   std::uint32_t run_domain, std::string scenario_text,
                                   std::filesystem::path run_dir)
    : hosts_(std::move(hosts)),
      run_domain_(run_domain),
      scenario_text_(std::move(scenario_text)),
      run_dir_(std::move(run_dir)),
      session_(new_session_id()),
      endpoints_(std::make_unique<LauncherEndpoints>(participant)),
      waitset_(std::make_unique<tp::WaitSet>(participant)) {
  waitset_->attach(endpoints_->event_reader.condition(), 1);
  waitset_->attach(endpoints_->heartbeat_reader.condition(), 2);
  waitset_->attach(endpoints_->file_reader.condition(), 3);
  for (const AgentHost& a : hosts_.agents) agents_[a.name] = {};
  std::filesystem::create_directories(run_dir_ / "logs");
}

RemoteSupervisor::~RemoteSupervisor() {
  try {
    if (any_running()) stop_all(std::chrono::milliseconds(2000));
  } catch (const std::exception& e) {
    spdlog::error("ending the remote session: {}", e.what());
  }
}

void RemoteSupervisor::send(hannibal_agent_RequestKind kind, const std::string& agent,
                            const std::string& process, std::uint32_t start_tick, int signo,
                            std::uint32_t grace_ms) {
  hannibal_agent_Request r{};
  r.session = session_;
  r.request_id = next_request_++;
  if (kind == hannibal_agent_REQUEST_SPAWN) last_spawn_[process] = r.request_id;
  copy_text(r.agent, agent);
  r.incarnation = agents_.at(agent).incarnation;
  r.kind = kind;
  copy_text(r.process, process);
  r.domain = run_domain_;
  r.start_tick = start_tick;
  r.signal_number = signo;
  r.grace_ms = grace_ms;
  copy_text(r.peers, tp::join_peers(hosts_.peers()));
  std::string empty;
  r.scenario = kind == hannibal_agent_REQUEST_SPAWN ? scenario_text_.data() : empty.data();
  sign(r, hosts_.token);
  tp::check(endpoints_->request_writer.write(r), "agent request to " + agent);
}

void RemoteSupervisor::mark_ended(ChildRecord& r, int exit_code, int term_signal,
                                  const std::string& what) {
  r.running = false;
  r.exit_code = exit_code;
  r.term_signal = term_signal;
  r.events.push_back(what);
  ended_.push_back(r.spec.name);
}

void RemoteSupervisor::lose_agent(const std::string& name, const std::string& why) {
  AgentState& a = agents_.at(name);
  if (a.lost) return;
  a.lost = true;
  spdlog::error("{}", why);
  if (failure_.empty()) {
    failure_ = why;
    lost_agent_ = name;
  }
  for (auto& [process, r] : records_) {
    if (r.running && hosts_.placement.at(process) == name)
      mark_ended(r, -1, 0, "lost with host " + name);
  }
}

void RemoteSupervisor::agent_heartbeat(const hannibal_agent_Heartbeat& h) {
  auto it = agents_.find(h.name);
  if (it == agents_.end()) return;
  AgentState& a = it->second;
  if (!verify(h, hosts_.token)) {
    if (!a.unverified)
      spdlog::error(
          "agent {}: heartbeat does not verify with this token (wrong or missing "
          "token); ignored",
          h.name);
    a.unverified = true;
    return;
  }
  // Another run of the agent (restarted, or an old heartbeat replayed) knows nothing of
  // this session: not heard, so a restart ends in the silence timeout of the run we knew.
  if (a.heard && h.incarnation != a.incarnation) return;
  if (a.heard && h.count <= a.last_count) return;  // replayed
  a.heard = true;
  a.incarnation = h.incarnation;
  a.last_count = h.count;
  a.last_heard = Clock::now();
}

void RemoteSupervisor::agent_event(const hannibal_agent_Event& e) {
  if (e.session != session_ || agents_.count(e.agent) == 0) return;
  const std::string agent = e.agent;
  if (!verify(e, hosts_.token)) {
    spdlog::error("agent {}: an event that does not verify with this token; ignored", agent);
    return;
  }
  // Every file sent: an answer to our END, never before it.
  if (e.kind == hannibal_agent_EVENT_FILES_DONE) {
    if (agents_[agent].ended) agents_[agent].files_done = true;
    return;
  }
  auto it = records_.find(e.process);
  if (it == records_.end() || hosts_.placement.at(e.process) != agent) return;
  ChildRecord& r = it->second;
  // A refusal or a start answers the process's latest spawn or a later request of ours,
  // nothing older (a replayed answer) and nothing we did not send.
  if ((e.kind == hannibal_agent_EVENT_REJECTED || e.kind == hannibal_agent_EVENT_STARTED) &&
      (e.request_id < last_spawn_[e.process] || e.request_id >= next_request_))
    return;
  switch (e.kind) {
    case hannibal_agent_EVENT_REJECTED:
      spdlog::error("agent {} refused a request for {}: {}", agent, e.process, e.text);
      if (r.running) mark_ended(r, -1, 0, "refused by agent " + agent + ": " + e.text);
      break;
    case hannibal_agent_EVENT_STARTED:
      r.pid = static_cast<pid_t>(e.pid);
      r.events.push_back(std::string(e.text) + " on " + agent);
      break;
    case hannibal_agent_EVENT_EXITED:
      r.peak_rss_kb = std::max(r.peak_rss_kb, static_cast<long>(e.peak_rss_kb));
      // An agent reports every process again when its session ends.
      if (r.running && e.pid == r.pid)
        mark_ended(r, static_cast<int>(e.exit_code), static_cast<int>(e.term_signal), e.text);
      break;
    default: break;
  }
}

void RemoteSupervisor::file_chunk(const hannibal_agent_FileChunk& c) {
  if (c.session != session_) return;
  auto it = agents_.find(c.agent);
  if (it == agents_.end()) return;
  if (!verify(c, hosts_.token)) {
    spdlog::error("agent {}: a chunk of '{}' does not verify with this token; ignored", c.agent,
                  c.path);
    return;
  }
  const std::filesystem::path rel(c.path);
  if (!safe_relative(rel)) {
    spdlog::error("agent {} sent a file outside the run directory: '{}'; ignored", c.agent, c.path);
    return;
  }
  // In order, once: a chunk that does not continue its file (a replay) is dropped.
  FileProgress& progress = received_[std::string(c.agent) + "/" + rel.string()];
  if (progress.complete || c.offset != progress.bytes) {
    spdlog::warn("agent {}: chunk of '{}' at {} does not continue it (at {}); ignored", c.agent,
                 c.path, c.offset, progress.bytes);
    return;
  }
  const auto target = run_dir_ / rel;
  std::filesystem::create_directories(target.parent_path());
  std::ofstream out(target, std::ios::binary | (c.offset == 0 ? std::ios::trunc : std::ios::app));
  out.write(reinterpret_cast<const char*>(c.data._buffer),
            static_cast<std::streamsize>(c.data._length));
  progress.bytes += c.data._length;
  progress.complete = c.last;
  it->second.bytes += c.data._length;
  if (c.last) ++it->second.files;
}

void RemoteSupervisor::pump() {
  const auto now = Clock::now();
  if (now >= next_heartbeat_) {
    next_heartbeat_ = now + kAgentHeartbeatPeriod;
    hannibal_agent_Heartbeat h{};
    copy_text(h.name, fmt::format("launcher-{:016x}", session_));
    h.role = hannibal_agent_ROLE_LAUNCHER;
    h.session = session_;
    copy_text(h.address, hosts_.launcher_address);
    h.count = ++sequence_;
    sign(h, hosts_.token);
    if (const dds_return_t rc = endpoints_->heartbeat_writer.write(h); rc < 0)
      spdlog::warn("launcher heartbeat not sent: {}", tp::dds_error_text(rc));
  }
  tp::check(endpoints_->heartbeat_reader.take(
                [&](const hannibal_agent_Heartbeat& h, const dds_sample_info_t& info) {
                  if (h.role == hannibal_agent_ROLE_AGENT && info.instance_state == DDS_IST_ALIVE)
                    agent_heartbeat(h);
                }),
            "agent heartbeats");
  tp::check(endpoints_->event_reader.take(
                [&](const hannibal_agent_Event& e, const dds_sample_info_t&) { agent_event(e); }),
            "agent events");
  tp::check(endpoints_->file_reader.take([&](const hannibal_agent_FileChunk& c,
                                             const dds_sample_info_t&) { file_chunk(c); }),
            "agent file chunks");
  for (auto& [name, a] : agents_) {
    if (!a.heard || a.lost || a.files_done) continue;
    const auto silent = Clock::now() - a.last_heard;
    if (silent <= (a.ended ? kAgentEndingTimeout : kAgentPeerTimeout)) continue;
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(silent).count();
    lose_agent(name, fmt::format("host {} ({}) lost: its agent silent for {} ms", name,
                                 hosts_.agent(name).address, ms));
  }
}

void RemoteSupervisor::connect(std::chrono::milliseconds timeout) {
  const auto started = Clock::now();
  const auto deadline = started + timeout;
  for (;;) {
    pump();
    std::string missing;
    std::string unverified;
    for (const auto& [name, a] : agents_) {
      if (a.heard) continue;
      (a.unverified ? unverified : missing) += " " + name + " (" + hosts_.agent(name).address + ")";
    }
    if (missing.empty() && unverified.empty()) break;
    // Only agents with another token answered: no later heartbeat will verify either.
    const bool hopeless = missing.empty() && Clock::now() - started > std::chrono::seconds(1);
    if ((hopeless || Clock::now() >= deadline) && !unverified.empty())
      throw std::runtime_error("agent(s)" + unverified +
                               " answer, but their heartbeats do not verify: wrong or missing "
                               "token (" +
                               hosts_.token_file.string() + ")");
    if (Clock::now() >= deadline)
      throw std::runtime_error("no heartbeat from agent(s):" + missing + " on agent domain " +
                               std::to_string(hosts_.agent_domain));
    std::array<dds_attach_t, 4> fired{};
    tp::check(waitset_->wait(fired, DDS_MSECS(50)), "agents' waitset");
  }
  // The agents read requests reliably and transient-local: nothing is lost if a reader
  // matches a little later than the heartbeat.
  spdlog::info("session {:016x}: {} agents heard", session_, agents_.size());
}

pid_t RemoteSupervisor::start(const ChildSpec& spec) {
  const std::string& agent = hosts_.placement.at(spec.name);
  auto [it, inserted] = records_.try_emplace(spec.name);
  ChildRecord& rec = it->second;
  if (inserted) order_.push_back(spec.name);
  rec.spec = spec;
  rec.pid = -1;
  rec.running = true;
  rec.killed_by_fault = false;
  ++rec.starts;
  rec.events.push_back("requested from agent " + agent);
  send(hannibal_agent_REQUEST_SPAWN, agent, spec.name, 0, 0, 0);
  return 0;  // the remote pid comes with the agent's STARTED event
}

pid_t RemoteSupervisor::restart(const std::string& name,
                                const std::vector<std::string>& extra_args) {
  auto it = records_.find(name);
  if (it == records_.end()) throw std::runtime_error("restart: unknown process '" + name + "'");
  if (it->second.running) throw std::runtime_error("restart: '" + name + "' is still running");
  std::uint32_t start_tick = 0;
  // The only argument a restart adds (cluster_run.cpp), sent as its field.
  if (extra_args.size() == 2 && extra_args[0] == "--start-tick")
    start_tick = static_cast<std::uint32_t>(std::stoul(extra_args[1]));
  else if (!extra_args.empty())
    throw std::runtime_error("restart of " + name + " on an agent: only --start-tick is sent");
  ChildRecord& rec = it->second;
  const std::string& agent = hosts_.placement.at(name);
  if (agents_.at(agent).lost) throw std::runtime_error("restart of " + name + ": host lost");
  rec.pid = -1;
  rec.running = true;
  rec.killed_by_fault = false;
  ++rec.starts;
  ++rec.restarts;
  rec.events.push_back("restart requested from agent " + agent);
  send(hannibal_agent_REQUEST_SPAWN, agent, name, start_tick, 0, 0);
  return 0;
}

bool RemoteSupervisor::signal(const std::string& name, int signo, const std::string& why) {
  auto it = records_.find(name);
  if (it == records_.end() || !it->second.running) return false;
  send(hannibal_agent_REQUEST_SIGNAL, hosts_.placement.at(name), name, 0, signo, 0);
  it->second.events.push_back("sent signal " + std::to_string(signo) +
                              (why.empty() ? "" : " (" + why + ")"));
  if (signo == SIGKILL && !why.empty()) it->second.killed_by_fault = true;
  return true;
}

std::vector<std::string> RemoteSupervisor::reap() {
  pump();
  return std::exchange(ended_, {});
}

bool RemoteSupervisor::wait_for_exit(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    pump();
    if (!ended_.empty()) return true;
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0 || !any_running()) return false;
    std::array<dds_attach_t, 4> fired{};
    // Bounded by the heartbeat period: a silent agent is noticed by time, not by a sample.
    tp::check(waitset_->wait(fired, DDS_MSECS(std::min<std::int64_t>(
                                        left.count(), kAgentHeartbeatPeriod.count()))),
              "agents' waitset");
  }
}

void RemoteSupervisor::stop_all(std::chrono::milliseconds grace) {
  pump();
  for (auto& [name, a] : agents_) {
    if (a.lost || a.ended || !a.heard) continue;
    a.ended = true;
    send(hannibal_agent_REQUEST_END, name, "", 0, 0, static_cast<std::uint32_t>(grace.count()));
  }
  // The agents stop their processes, then send the files: bounded by the grace and a
  // transfer allowance; a silent agent is declared lost on the way.
  const auto deadline = Clock::now() + grace + std::chrono::seconds(20);
  for (;;) {
    pump();
    bool waiting = false;
    for (const auto& [name, a] : agents_)
      waiting = waiting || (a.ended && !a.lost && !a.files_done);
    if (!waiting || Clock::now() >= deadline) break;
    std::array<dds_attach_t, 4> fired{};
    tp::check(waitset_->wait(fired, DDS_MSECS(kAgentHeartbeatPeriod.count())), "agents' waitset");
  }
  for (auto& [name, r] : records_) {
    if (r.running) mark_ended(r, -1, 0, "no end reported by agent " + hosts_.placement.at(name));
  }
  ended_.clear();
  for (const auto& [name, a] : agents_) {
    if (a.ended)
      spdlog::info("agent {}: {} files, {} bytes{}", name, a.files, a.bytes,
                   a.files_done ? "" : " (incomplete)");
  }
}

bool RemoteSupervisor::any_running() const {
  for (const auto& [name, r] : records_) {
    if (r.running) return true;
  }
  return false;
}

bool RemoteSupervisor::running(const std::string& name) const {
  auto it = records_.find(name);
  return it != records_.end() && it->second.running;
}

nlohmann::json RemoteSupervisor::hosts_json() const {
  // Realtime: physics counts, per controller, the ticks whose command came after the
  // deadline (physics_stats.json); summed here over each host's controllers.
  nlohmann::json late_by_process;
  nlohmann::json response_by_process;
  try {
    std::ifstream in(run_dir_ / "physics_stats.json");
    if (in) {
      const nlohmann::json stats = nlohmann::json::parse(in);
      late_by_process = stats.value("late_ticks_by_process", nlohmann::json());
      response_by_process = stats.value("response_us_by_process", nlohmann::json());
    }
  } catch (const nlohmann::json::exception&) {
    late_by_process = nullptr;  // a truncated file: no lateness per host
    response_by_process = nullptr;
  }
  nlohmann::json agents = nlohmann::json::object();
  for (const AgentHost& host : hosts_.agents) {
    const AgentState& a = agents_.at(host.name);
    nlohmann::json processes = nlohmann::json::array();
    for (const auto& [process, agent] : hosts_.placement) {
      if (agent == host.name) processes.push_back(process);
    }
    agents[host.name] = {
        {"address", host.address},   {"processes", processes},    {"lost", a.lost},
        {"files_returned", a.files}, {"bytes_returned", a.bytes}, {"files_complete", a.files_done}};
    if (late_by_process.is_object()) {
      std::uint64_t late = 0;
      for (const auto& p : processes) late += late_by_process.value(p.get<std::string>(), 0ULL);
      agents[host.name]["late_ticks"] = late;
    }
    // The slowest of the host's controllers: its round trip from physics' send of a tick to
    // the command's arrival, against the tick's deadline.
    if (response_by_process.is_object()) {
      std::uint64_t p50 = 0;
      std::uint64_t p99 = 0;
      std::uint64_t max = 0;
      bool any = false;
      for (const auto& p : processes) {
        const nlohmann::json r = response_by_process.value(p.get<std::string>(), nlohmann::json());
        if (!r.is_object() || r.value("ticks", 0ULL) == 0) continue;
        any = true;
        p50 = std::max<std::uint64_t>(p50, r.value("p50", 0ULL));
        p99 = std::max<std::uint64_t>(p99, r.value("p99", 0ULL));
        max = std::max<std::uint64_t>(max, r.value("max", 0ULL));
      }
      if (any) agents[host.name]["response_us"] = {{"p50", p50}, {"p99", p99}, {"max", max}};
    }
  }
  return {{"session", fmt::format("{:016x}", session_)},
          {"launcher", hosts_.launcher_address},
          {"agent_domain", hosts_.agent_domain},
          {"agents", agents},
          {"lost", lost_agent_.empty() ? nlohmann::json(nullptr) : nlohmann::json(lost_agent_)},
          {"failure", failure_}};
}

}  // namespace hannibal::launcher
