// The agents' DDS types (idl/agent.idl) registered with transport's TopicTraits, and their
// topic names (docs/contracts.md §7.2): between launchers and `hannibal agent` daemons, on
// the agents' own domain.
#pragma once

#include <string>

#include "agent.h"
#include "hannibal/transport/dds.hpp"

namespace hannibal::transport {

#define HANNIBAL_AGENT_TOPIC_TYPE(T)                                                 \
  template <>                                                                        \
  struct TopicTraits<T> {                                                            \
    static const dds_topic_descriptor_t* descriptor() noexcept { return &T##_desc; } \
  };

HANNIBAL_AGENT_TOPIC_TYPE(hannibal_agent_Heartbeat)
HANNIBAL_AGENT_TOPIC_TYPE(hannibal_agent_Request)
HANNIBAL_AGENT_TOPIC_TYPE(hannibal_agent_Event)
HANNIBAL_AGENT_TOPIC_TYPE(hannibal_agent_FileChunk)
#undef HANNIBAL_AGENT_TOPIC_TYPE

}  // namespace hannibal::transport

namespace hannibal::cluster::agent_topics {
inline std::string heartbeat() {
  return "hannibal_agent_heartbeat";
}
inline std::string request() {
  return "hannibal_agent_request";
}
inline std::string event() {
  return "hannibal_agent_event";
}
inline std::string file() {
  return "hannibal_agent_file";
}
}  // namespace hannibal::cluster::agent_topics
