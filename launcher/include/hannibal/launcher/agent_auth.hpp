// Authentication on the agents' domain (docs/contracts.md §7.5): every sample a launcher or an
// agent writes carries an HMAC-SHA256 of its fields, keyed by the shared token. The token
// itself never crosses the network, so whoever can read the domain cannot forge a request,
// an event or a file; replays are refused by the receivers (request ids, counts, sessions).
#pragma once

#include <string_view>

#include "hannibal/cluster/agent_types.hpp"

namespace hannibal::launcher {

// Sets the sample's `mac` from its other fields.
void sign(hannibal_agent_Heartbeat& h, std::string_view token);
void sign(hannibal_agent_Request& r, std::string_view token);
void sign(hannibal_agent_Event& e, std::string_view token);
void sign(hannibal_agent_FileChunk& c, std::string_view token);

// True if the sample's `mac` is the one `token` gives (compared in constant time).
bool verify(const hannibal_agent_Heartbeat& h, std::string_view token);
bool verify(const hannibal_agent_Request& r, std::string_view token);
bool verify(const hannibal_agent_Event& e, std::string_view token);
bool verify(const hannibal_agent_FileChunk& c, std::string_view token);

}  // namespace hannibal::launcher
