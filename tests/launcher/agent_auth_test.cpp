// The agents' domain authentication (launcher/agent_auth.hpp): a signed sample verifies with
// its token only, and a change to any field, or the token, makes it fail.
#include "hannibal/launcher/agent_auth.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/launcher/agent_wire.hpp"

namespace hannibal::launcher {
namespace {

constexpr std::string_view kToken = "0123456789abcdef-the-shared-token";

hannibal_agent_Request request(std::string& scenario) {
  hannibal_agent_Request r{};
  r.session = 0x1234567890abcdefULL;
  r.request_id = 7;
  copy_text(r.agent, "a");
  r.incarnation = 42;
  r.kind = hannibal_agent_REQUEST_SPAWN;
  copy_text(r.process, "leg_L1");
  r.domain = 17;
  r.start_tick = 300;
  r.signal_number = 0;
  r.grace_ms = 0;
  copy_text(r.peers, "10.0.0.1,10.0.0.2");
  r.scenario = scenario.data();
  return r;
}

TEST(AgentAuth, SignedRequestVerifiesWithItsTokenOnly) {
  std::string scenario = "name: x\n";
  hannibal_agent_Request r = request(scenario);
  EXPECT_FALSE(verify(r, kToken));  // unsigned: an all-zero MAC
  sign(r, kToken);
  EXPECT_TRUE(verify(r, kToken));
  EXPECT_FALSE(verify(r, "0123456789abcdef-the-shared-tokeN"));
  EXPECT_FALSE(verify(r, ""));
}

TEST(AgentAuth, EveryRequestFieldIsCovered) {
  std::string scenario = "name: x\n";
  std::string other_scenario = "name: y\n";
  const std::vector<std::function<void(hannibal_agent_Request&)>> changes = {
      [](auto& r) { r.session ^= 1; },
      [](auto& r) { ++r.request_id; },
      [](auto& r) { copy_text(r.agent, "b"); },
      [](auto& r) { ++r.incarnation; },
      [](auto& r) { r.kind = hannibal_agent_REQUEST_SIGNAL; },
      [](auto& r) { copy_text(r.process, "leg_L2"); },
      [](auto& r) { ++r.domain; },
      [](auto& r) { ++r.start_tick; },
      [](auto& r) { r.signal_number = 9; },
      [](auto& r) { r.grace_ms = 1; },
      [](auto& r) { copy_text(r.peers, "10.0.0.1"); },
      [&](auto& r) { r.scenario = other_scenario.data(); },
      [](auto& r) { r.mac[31] ^= 1; },
  };
  for (std::size_t i = 0; i < changes.size(); ++i) {
    hannibal_agent_Request r = request(scenario);
    sign(r, kToken);
    changes[i](r);
    EXPECT_FALSE(verify(r, kToken)) << "change " << i << " went unnoticed";
  }
}

// Text fields carry their lengths: moving a byte from one field to the next changes the MAC.
TEST(AgentAuth, FieldBoundariesCount) {
  hannibal_agent_Event a{};
  copy_text(a.agent, "ab");
  copy_text(a.process, "c");
  hannibal_agent_Event b{};
  copy_text(b.agent, "a");
  copy_text(b.process, "bc");
  sign(a, kToken);
  std::memcpy(b.mac, a.mac, sizeof a.mac);
  EXPECT_TRUE(verify(a, kToken));
  EXPECT_FALSE(verify(b, kToken));
}

TEST(AgentAuth, HeartbeatsEventsAndFileChunksAreCovered) {
  hannibal_agent_Heartbeat h{};
  copy_text(h.name, "a");
  h.role = hannibal_agent_ROLE_AGENT;
  h.count = 3;
  h.incarnation = 99;
  sign(h, kToken);
  EXPECT_TRUE(verify(h, kToken));
  h.count = 4;
  EXPECT_FALSE(verify(h, kToken));
  h.count = 3;
  h.incarnation = 98;
  EXPECT_FALSE(verify(h, kToken));

  hannibal_agent_Event e{};
  e.session = 5;
  e.kind = hannibal_agent_EVENT_EXITED;
  e.exit_code = 0;
  sign(e, kToken);
  EXPECT_TRUE(verify(e, kToken));
  e.exit_code = 1;
  EXPECT_FALSE(verify(e, kToken));

  std::array<std::uint8_t, 4> data{1, 2, 3, 4};
  hannibal_agent_FileChunk c{};
  c.session = 5;
  copy_text(c.path, "logs/body.log");
  c.data._buffer = data.data();
  c.data._length = static_cast<std::uint32_t>(data.size());
  c.data._maximum = c.data._length;
  sign(c, kToken);
  EXPECT_TRUE(verify(c, kToken));
  data[2] = 9;
  EXPECT_FALSE(verify(c, kToken));
  data[2] = 3;
  c.last = true;
  EXPECT_FALSE(verify(c, kToken));
  c.last = false;
  copy_text(c.path, "logs/bus.log");
  EXPECT_FALSE(verify(c, kToken));
}

}  // namespace
}  // namespace hannibal::launcher
