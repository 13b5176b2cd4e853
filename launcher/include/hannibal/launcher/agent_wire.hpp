// The endpoints of the agents' domain, the same on both sides (a launcher and an agent each
// use the half that is theirs), and copying text into the samples' bounded strings.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string_view>

#include "hannibal/cluster/agent_types.hpp"
#include "hannibal/transport/dds.hpp"

namespace hannibal::launcher {

// Copies at most N-1 bytes and terminates: the bounded strings of idl/agent.idl.
template <std::size_t N>
void copy_text(char (&destination)[N], std::string_view text) noexcept {
  const std::size_t n = std::min(text.size(), N - 1);
  std::memcpy(destination, text.data(), n);
  destination[n] = '\0';
}

// The topics and the heartbeats, which both sides write and read. The heartbeat reader keeps
// every sample until it is taken: each is verified, and a forged one under an agent's name
// must not take the place of the real one (keep-last 1 per name would let it).
struct AgentTopics {
  explicit AgentTopics(const transport::Participant& p)
      : heartbeat_topic(p, cluster::agent_topics::heartbeat(), transport::qos::status()),
        request_topic(p, cluster::agent_topics::request(), transport::qos::control()),
        event_topic(p, cluster::agent_topics::event(), transport::qos::control()),
        file_topic(p, cluster::agent_topics::file(), transport::qos::reliable_keep_all()),
        heartbeat_writer(p, heartbeat_topic, transport::qos::status()),
        heartbeat_reader(p, heartbeat_topic, transport::qos::status_every_sample()) {}

  transport::Topic<hannibal_agent_Heartbeat> heartbeat_topic;
  transport::Topic<hannibal_agent_Request> request_topic;
  transport::Topic<hannibal_agent_Event> event_topic;
  transport::Topic<hannibal_agent_FileChunk> file_topic;
  transport::Writer<hannibal_agent_Heartbeat> heartbeat_writer;
  transport::Reader<hannibal_agent_Heartbeat> heartbeat_reader;
};

// An agent's half: requests in, events and files out.
struct AgentEndpoints : AgentTopics {
  explicit AgentEndpoints(const transport::Participant& p)
      : AgentTopics(p),
        request_reader(p, request_topic, transport::qos::control()),
        event_writer(p, event_topic, transport::qos::control()),
        file_writer(p, file_topic, transport::qos::reliable_keep_all()) {}
  transport::Reader<hannibal_agent_Request> request_reader;
  transport::Writer<hannibal_agent_Event> event_writer;
  transport::Writer<hannibal_agent_FileChunk> file_writer;
};

// A launcher's half: requests out, events and files in.
struct LauncherEndpoints : AgentTopics {
  explicit LauncherEndpoints(const transport::Participant& p)
      : AgentTopics(p),
        request_writer(p, request_topic, transport::qos::control()),
        event_reader(p, event_topic, transport::qos::control()),
        file_reader(p, file_topic, transport::qos::reliable_keep_all()) {}
  transport::Writer<hannibal_agent_Request> request_writer;
  transport::Reader<hannibal_agent_Event> event_reader;
  transport::Reader<hannibal_agent_FileChunk> file_reader;
};

}  // namespace hannibal::launcher
