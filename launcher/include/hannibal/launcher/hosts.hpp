// Multi-host runs: the placement file of `hannibal launch --hosts` (which agent runs which of
// the nine processes, on which network) and the shared token that agents check.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/transport/config.hpp"

namespace hannibal::launcher {

struct AgentHost {
  std::string name;
  std::string address;  // its IPv4 address on the run's network (a discovery peer)
};

struct HostsFile {
  std::vector<AgentHost> agents;                 // in file order
  std::map<std::string, std::string> placement;  // process name -> agent name, all nine
  std::string launcher_address;                  // the launching host on that network
  std::uint32_t agent_domain = 0;                // the agents' DDS domain
  std::filesystem::path token_file;
  std::string token;  // read from token_file (mode checked)

  const AgentHost& agent(const std::string& name) const;
  // Every discovery peer of the run and of the agents' domain: the launcher and each agent.
  std::vector<std::string> peers() const;
  transport::NetworkOptions launcher_network() const;
};

// Parses and checks a placement file. Throws scenario::ScenarioError with file:line:column
// for: unknown keys, an unknown process, an unknown agent, a process placed twice or not
// at all, an address that is not IPv4, and a token file that cannot be read or is open to
// anyone but its owner.
HostsFile load_hosts(const std::filesystem::path& hosts_file);

// The token in `file` (surrounding whitespace dropped): throws std::runtime_error naming the
// file when it is missing, not a regular file, readable or writable by group or others
// (mode 0600 or 0400 only), or its token is not 16..128 printable characters.
std::string read_token_file(const std::filesystem::path& file);

// The executable of each process of the contract: physics_server, bus_emulator,
// body_process, leg_process; empty for any other name.
std::string_view program_of(std::string_view process);

}  // namespace hannibal::launcher
