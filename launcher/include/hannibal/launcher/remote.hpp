// The launcher's side of a multi-host run: the nine processes run by the agents of a
// placement file (hosts.hpp), supervised through the agents' DDS domain with the interface
// the cluster run uses for local children (ProcessSupervisor). A host whose agent falls
// silent is lost: its processes are ended in the records and failure() names it.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent.h"
#include "hannibal/launcher/hosts.hpp"
#include "hannibal/launcher/supervisor.hpp"
#include "hannibal/transport/dds.hpp"

namespace hannibal::launcher {

struct LauncherEndpoints;

class RemoteSupervisor final : public ProcessSupervisor {
 public:
  // `participant` is on the agents' domain; the scenario text goes to each agent with its
  // first spawn; files come back into `run_dir`.
  RemoteSupervisor(const transport::Participant& participant, HostsFile hosts,
                   std::uint32_t run_domain, std::string scenario_text,
                   std::filesystem::path run_dir);
  ~RemoteSupervisor() override;

  // Waits until every agent of the file has announced itself; throws std::runtime_error
  // naming those that did not within `timeout`.
  void connect(std::chrono::milliseconds timeout);

  pid_t start(const ChildSpec& spec) override;
  pid_t restart(const std::string& name, const std::vector<std::string>& extra_args) override;
  bool signal(const std::string& name, int signo, const std::string& why) override;
  std::vector<std::string> reap() override;
  bool wait_for_exit(std::chrono::milliseconds timeout) override;
  // Ends the session on every agent still heard (its processes stopped within `grace`),
  // and receives their files; a lost agent is not waited for.
  void stop_all(std::chrono::milliseconds grace) override;
  bool any_running() const override;
  bool running(const std::string& name) const override;
  const std::map<std::string, ChildRecord>& records() const noexcept override { return records_; }
  std::vector<std::string> order() const override { return order_; }
  std::string failure() const override { return failure_; }

  // For summary.json: each agent's address, processes, state; the host lost, if any.
  nlohmann::json hosts_json() const;

 private:
  struct AgentState {
    std::chrono::steady_clock::time_point last_heard{};
    bool heard = false;
    bool lost = false;
    bool ended = false;             // END sent
    bool files_done = false;        // every file received
    bool unverified = false;        // heard, but its samples do not verify with our token
    std::uint64_t incarnation = 0;  // its run, from its first heartbeat: requests name it
    std::uint32_t last_count = 0;   // heartbeat counts only grow: an older one is a replay
    std::size_t files = 0;
    std::size_t bytes = 0;
  };
  using Clock = std::chrono::steady_clock;

  void pump();  // heartbeats in and out, events, file chunks, silent agents
  void send(hannibal_agent_RequestKind kind, const std::string& agent, const std::string& process,
            std::uint32_t start_tick, int signo, std::uint32_t grace_ms);
  void mark_ended(ChildRecord& r, int exit_code, int term_signal, const std::string& what);
  void lose_agent(const std::string& name, const std::string& why);
  void agent_heartbeat(const hannibal_agent_Heartbeat& h);
  void agent_event(const hannibal_agent_Event& e);
  void file_chunk(const hannibal_agent_FileChunk& c);

  HostsFile hosts_;
  std::uint32_t run_domain_;
  std::string scenario_text_;
  std::filesystem::path run_dir_;
  std::uint64_t session_;
  std::unique_ptr<LauncherEndpoints> endpoints_;
  std::unique_ptr<transport::WaitSet> waitset_;
  std::map<std::string, AgentState> agents_;
  std::map<std::string, ChildRecord> records_;
  std::vector<std::string> order_;
  std::vector<std::string> ended_;  // reported by pump(), returned by the next reap()
  std::string failure_;
  std::string lost_agent_;
  std::uint32_t next_request_ = 1;
  std::map<std::string, std::uint32_t> last_spawn_;  // per process: the id of its latest SPAWN
  struct FileProgress {
    std::uint64_t bytes = 0;
    bool complete = false;
  };
  std::map<std::string, FileProgress> received_;  // per agent and path
  std::uint32_t sequence_ = 0;
  Clock::time_point next_heartbeat_{};
};

}  // namespace hannibal::launcher
