// A host agent (`hannibal agent`, docs/contracts.md §7.5) against a hand-made launcher on
// loopback: a request that does not verify with the token, a replayed one, one for a session
// that has ended, and the durable requests of an agent's earlier run are all refused, and
// the refusals are logged; the agent's own samples verify with the shared token.
#include <signal.h>
#include <sys/stat.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "../integration/integration_util.hpp"
#include "hannibal/launcher/agent_auth.hpp"
#include "hannibal/launcher/agent_wire.hpp"
#include "hannibal/transport/config.hpp"

namespace hannibal::integration {
namespace {

namespace tp = hannibal::transport;
using launcher::copy_text;

constexpr std::string_view kToken = "agent-test-token-0123456789abcdef";

struct SeenEvent {
  std::uint64_t session = 0;
  std::uint32_t request = 0;
  hannibal_agent_EventKind kind{};
  std::string process;
  std::string text;
  long pid = 0;
};

class AgentProtocol : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_dir();
    lease_ = std::make_unique<tp::DomainLease>(static_cast<std::uint64_t>(getpid()) + 11);
    token_file_ = dir_ / "token";
    write_file(token_file_, std::string(kToken) + "\n");
    ::chmod(token_file_.c_str(), 0600);
    scenario_ = read_file(scenario("default.yaml"));
    participant_ = std::make_unique<tp::Participant>(lease_->id());
    endpoints_ = std::make_unique<launcher::LauncherEndpoints>(*participant_);
    start_agent();
  }
  void TearDown() override {
    if (agent_.pid > 0) {
      ::kill(agent_.pid, SIGTERM);
      wait_child(agent_, std::chrono::seconds(60));
    }
  }

  void start_agent() {
    agent_ =
        spawn_hannibal({"agent", "--name", "a", "--token-file", token_file_.string(), "--domain",
                        std::to_string(lease_->id()), "--work-dir", (dir_ / "work").string()},
                       dir_ / ("agent" + std::to_string(++agent_runs_)));
  }
  Result stop_agent() {
    ::kill(agent_.pid, SIGTERM);
    return wait_child(agent_, std::chrono::seconds(20));
  }

  // The incarnation in the agent's next heartbeat that verifies and differs from `not_this`.
  std::uint64_t heartbeat_incarnation(std::uint64_t not_this = 0) {
    std::uint64_t found = 0;
    const bool heard = eventually(
        [&] {
          endpoints_->heartbeat_reader.take(
              [&](const hannibal_agent_Heartbeat& h, const dds_sample_info_t& info) {
                if (info.instance_state != DDS_IST_ALIVE || h.role != hannibal_agent_ROLE_AGENT)
                  return;
                if (launcher::verify(h, kToken) && h.incarnation != not_this) found = h.incarnation;
              });
          return found != 0;
        },
        std::chrono::seconds(20));
    EXPECT_TRUE(heard) << "no verified heartbeat from the agent";
    return found;
  }

  hannibal_agent_Request request(std::uint64_t session, std::uint32_t id,
                                 hannibal_agent_RequestKind kind, std::uint64_t incarnation) {
    hannibal_agent_Request r{};
    r.session = session;
    r.request_id = id;
    copy_text(r.agent, "a");
    r.incarnation = incarnation;
    r.kind = kind;
    copy_text(r.process, "bus");
    r.domain = lease_->id();  // the bus only waits for its peers until END stops it
    r.grace_ms = 500;
    copy_text(r.peers, "127.0.0.1");
    r.scenario = scenario_.data();
    return r;
  }
  void send(const hannibal_agent_Request& r) { ASSERT_GE(endpoints_->request_writer.write(r), 0); }

  // Takes events until one matches (every event must verify with the token).
  std::optional<SeenEvent> wait_event(const std::function<bool(const SeenEvent&)>& match,
                                      std::chrono::duration<double> limit) {
    std::optional<SeenEvent> hit;
    eventually(
        [&] {
          endpoints_->event_reader.take(
              [&](const hannibal_agent_Event& e, const dds_sample_info_t& info) {
                if (!info.valid_data) return;
                EXPECT_TRUE(launcher::verify(e, kToken)) << "an agent event that does not verify";
                SeenEvent s{e.session, e.request_id, e.kind, e.process, e.text, e.pid};
                seen_.push_back(s);
                if (!hit && match(s)) hit = s;
              });
          return hit.has_value();
        },
        limit);
    return hit;
  }

  fs::path dir_;
  std::unique_ptr<tp::DomainLease> lease_;
  fs::path token_file_;
  std::string scenario_;
  std::unique_ptr<tp::Participant> participant_;
  std::unique_ptr<launcher::LauncherEndpoints> endpoints_;
  Child agent_;
  int agent_runs_ = 0;
  std::vector<SeenEvent> seen_;
};

TEST_F(AgentProtocol, ForgedReplayedAndLateRequestsAreRefused) {
  const std::uint64_t incarnation = heartbeat_incarnation();
  ASSERT_NE(incarnation, 0U);

  // Signed with another token: refused and logged, not answered (a signed answer would
  // echo what the forger chose), nothing started.
  hannibal_agent_Request forged = request(0x100, 1, hannibal_agent_REQUEST_SPAWN, incarnation);
  launcher::sign(forged, "not-the-agents-token-0123456789");
  send(forged);

  // A genuine spawn starts the bus ...
  hannibal_agent_Request spawn = request(0x200, 1, hannibal_agent_REQUEST_SPAWN, incarnation);
  launcher::sign(spawn, kToken);
  send(spawn);
  auto started = wait_event([](const SeenEvent& e) { return e.session == 0x200 && e.request == 1; },
                            std::chrono::seconds(10));
  ASSERT_TRUE(started.has_value());
  EXPECT_EQ(started->kind, hannibal_agent_EVENT_STARTED) << started->text;
  EXPECT_GT(started->pid, 0);

  // ... and the same sample written again (a replay) is refused, not answered.
  send(spawn);

  hannibal_agent_Request end = request(0x200, 2, hannibal_agent_REQUEST_END, incarnation);
  launcher::sign(end, kToken);
  send(end);
  ASSERT_TRUE(wait_event(
                  [](const SeenEvent& e) {
                    return e.session == 0x200 && e.kind == hannibal_agent_EVENT_FILES_DONE;
                  },
                  std::chrono::seconds(30))
                  .has_value());

  // A later request of the ended session cannot reopen it.
  hannibal_agent_Request late = request(0x200, 3, hannibal_agent_REQUEST_SPAWN, incarnation);
  launcher::sign(late, kToken);
  send(late);
  auto reopened =
      wait_event([](const SeenEvent& e) { return e.session == 0x200 && e.request == 3; },
                 std::chrono::seconds(10));
  ASSERT_TRUE(reopened.has_value());
  EXPECT_EQ(reopened->kind, hannibal_agent_EVENT_REJECTED);
  EXPECT_EQ(reopened->text, "session already ended");

  // Nothing answered the forged request or the replay (answers to them would have come
  // before the ended session's, from the same writer).
  for (const SeenEvent& e : seen_) {
    EXPECT_NE(e.session, 0x100U) << "answered a forged request: " << e.text;
    EXPECT_FALSE(e.session == 0x200 && e.request == 1 && e.kind == hannibal_agent_EVENT_REJECTED)
        << "answered a replay: " << e.text;
  }
  const Result r = stop_agent();
  EXPECT_EQ(r.exit_code, 0) << r.transcript();
  EXPECT_NE(r.out.find("rejected: wrong or missing token"), std::string::npos) << r.transcript();
  EXPECT_NE(r.out.find("rejected: replayed request"), std::string::npos) << r.transcript();
  EXPECT_NE(r.out.find("rejected: session already ended"), std::string::npos) << r.transcript();
  EXPECT_TRUE(processes_using(dir_ / "work").empty()) << describe(processes_using(dir_ / "work"));
}

// The launcher's request writer is durable (transient-local): an agent that restarts is
// offered what its earlier run was asked, and must not run it again.
TEST_F(AgentProtocol, ARestartedAgentIgnoresWhatItsEarlierRunWasAsked) {
  const std::uint64_t first = heartbeat_incarnation();
  ASSERT_NE(first, 0U);
  hannibal_agent_Request spawn = request(0x300, 1, hannibal_agent_REQUEST_SPAWN, first);
  launcher::sign(spawn, kToken);
  send(spawn);
  auto started = wait_event(
      [](const SeenEvent& e) {
        return e.session == 0x300 && e.kind == hannibal_agent_EVENT_STARTED;
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(started.has_value());

  const Result old_run = stop_agent();  // stops the bus it started
  EXPECT_EQ(old_run.exit_code, 0) << old_run.transcript();
  start_agent();
  const std::uint64_t second = heartbeat_incarnation(first);
  ASSERT_NE(second, 0U);
  EXPECT_NE(second, first);
  // Long enough for the durable SPAWN to reach the new run, which says so in its log.
  std::optional<SeenEvent> rerun = wait_event(
      [](const SeenEvent& e) {
        return e.session == 0x300 && e.kind == hannibal_agent_EVENT_STARTED;
      },
      std::chrono::seconds(2));
  EXPECT_FALSE(rerun.has_value()) << "the restarted agent ran its earlier run's request";
  const Result r = stop_agent();
  EXPECT_NE(r.out.find("for an earlier run of this agent; ignored"), std::string::npos)
      << r.transcript();
  EXPECT_TRUE(processes_using(dir_ / "work").empty()) << describe(processes_using(dir_ / "work"));
  agent_.pid = -1;
}

// The heartbeat reader keeps every sample until it is taken (contracts §7.5): heartbeats
// forged under an agent's name, written after its real one and before the launcher takes,
// do not push the real one out (a keep-last-1 reader kept only the last forged sample).
TEST(AgentHeartbeats, ForgedOnesUnderAnAgentsNameDoNotHideTheRealOne) {
  const tp::DomainLease lease(static_cast<std::uint64_t>(getpid()) + 13);
  const tp::Participant agent_side(lease.id());
  const tp::Participant forger_side(lease.id());
  const tp::Participant launcher_side(lease.id());
  launcher::AgentTopics agent(agent_side);
  launcher::AgentTopics forger(forger_side);
  launcher::AgentTopics launcher(launcher_side);
  ASSERT_TRUE(eventually([&] { return launcher.heartbeat_reader.matched_writers() >= 3; },
                         std::chrono::seconds(10)));
  ASSERT_TRUE(eventually(
      [&] {
        return agent.heartbeat_writer.matched_readers() >= 3 &&
               forger.heartbeat_writer.matched_readers() >= 3;
      },
      std::chrono::seconds(10)));
  hannibal_agent_Heartbeat real{};
  copy_text(real.name, "a");
  real.role = hannibal_agent_ROLE_AGENT;
  real.incarnation = 7;
  real.count = 1;
  launcher::sign(real, kToken);
  ASSERT_EQ(agent.heartbeat_writer.write(real), DDS_RETCODE_OK);
  ASSERT_EQ(agent.heartbeat_writer.wait_for_acks(DDS_SECS(5)), DDS_RETCODE_OK);
  constexpr int kForged = 8;
  for (int i = 0; i < kForged; ++i) {
    hannibal_agent_Heartbeat forged = real;
    forged.count = static_cast<std::uint32_t>(2 + i);
    launcher::sign(forged, "not-the-token");
    ASSERT_EQ(forger.heartbeat_writer.write(forged), DDS_RETCODE_OK);
  }
  ASSERT_EQ(forger.heartbeat_writer.wait_for_acks(DDS_SECS(5)), DDS_RETCODE_OK);
  int verified = 0;
  int rejected = 0;
  ASSERT_GE(launcher.heartbeat_reader.take(
                [&](const hannibal_agent_Heartbeat& h, const dds_sample_info_t&) {
                  (launcher::verify(h, kToken) ? verified : rejected) += 1;
                }),
            0);
  EXPECT_EQ(verified, 1) << "the real heartbeat was pushed out by " << rejected << " forged ones";
  EXPECT_EQ(rejected, kForged);
}

}  // namespace
}  // namespace hannibal::integration
