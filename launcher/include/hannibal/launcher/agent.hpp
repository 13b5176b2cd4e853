// `hannibal agent`: the daemon of one host of a multi-host run. It announces itself on the
// agents' DDS domain, starts only the four process binaries of its own install directory
// for launchers that hold the token, supervises them as the launcher does on one host
// (Supervisor: process groups, parent death, exit statuses), reports their ends, stops them
// when the launcher goes silent or on SIGINT/SIGTERM, and returns each run's files to the
// launcher by DDS bulk transfer (docs/contracts.md §7.2).
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>

#include "hannibal/transport/config.hpp"

namespace hannibal::launcher {

// Heartbeats every kHeartbeatPeriod both ways; a peer silent for kPeerTimeout is gone.
inline constexpr std::chrono::milliseconds kAgentHeartbeatPeriod{200};
inline constexpr std::chrono::milliseconds kAgentPeerTimeout{2000};
// Once asked to end, an agent stops its processes (up to their grace, at most 10 s) and
// sends the files back before it may fall silent: it is lost only after this long.
inline constexpr std::chrono::milliseconds kAgentEndingTimeout{20000};
inline constexpr std::size_t kFileChunkBytes = 65536;

struct AgentOptions {
  std::string name;
  transport::NetworkOptions network;  // its interface and discovery peers
  std::filesystem::path token_file;
  std::uint32_t domain = 0;        // the agents' domain
  std::filesystem::path bin_dir;   // its own install directory: the only programs it runs
  std::filesystem::path work_dir;  // one directory per session below it
};

// Runs until SIGINT/SIGTERM; returns 0, or 2 for bad options (a bad token file among them).
int run_agent(const AgentOptions& options);

}  // namespace hannibal::launcher
