#include <unistd.h>

#include <chrono>
#include <cstring>
#include <future>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/transport/config.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/error.hpp"
#include "hannibal/transport/process.hpp"

using namespace hannibal::transport;

namespace {

// A leased domain, unique per test process and test, so parallel ctest runs and clusters
// never hear each other; held until the test ends.
DomainLease test_domain(int offset) {
  return DomainLease(static_cast<std::uint64_t>(getpid()) * 7u +
                     static_cast<std::uint64_t>(offset));
}

// The echo peer (transport_peer); it dies with this test (its own parent-death signal).
pid_t spawn_peer(std::uint32_t domain, long count) {
  return hannibal::cluster::spawn(
      TRANSPORT_PEER_PATH,
      {"--domain", std::to_string(domain), "--count", std::to_string(count), "--timeout", "30"});
}

int wait_exit(pid_t pid) {
  return hannibal::cluster::wait_exit(pid).code();
}

// Sends `count` pings tagged with `tag` and collects pongs; returns the set of sequence
// numbers received back and counts samples carrying a foreign tag.
struct ExchangeResult {
  std::set<std::uint32_t> received;
  int foreign = 0;
};

ExchangeResult exchange(std::uint32_t domain, std::int32_t tag, std::uint32_t count) {
  ExchangeResult result;
  Participant participant(domain);
  Topic<hannibal_msg_RunControl> ping(participant, "ping", qos::reliable_keep_all());
  Topic<hannibal_msg_RunControl> pong(participant, "pong", qos::reliable_keep_all());
  Writer<hannibal_msg_RunControl> writer(participant, ping, qos::reliable_keep_all());
  Reader<hannibal_msg_RunControl> reader(participant, pong, qos::reliable_keep_all());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const std::array peers{match_target(writer), match_target(reader)};
  if (wait_for_matches(participant, peers, std::chrono::seconds(20)) != MatchWait::matched)
    return result;
  for (std::uint32_t i = 0; i < count; ++i) {
    hannibal_msg_RunControl s{};
    s.ivalue2 = static_cast<std::int32_t>(i);  // the sample's number
    s.ivalue = tag;
    s.kind = hannibal_msg_CONTROL_START;
    EXPECT_GE(writer.write(s), 0);
  }
  WaitSet waitset(participant);
  waitset.attach(reader.condition(), 1);
  while (result.received.size() < count && std::chrono::steady_clock::now() < deadline) {
    std::array<dds_attach_t, 2> fired{};
    waitset.wait(fired, DDS_MSECS(100));
    reader.take([&](const hannibal_msg_RunControl& s, const dds_sample_info_t&) {
      if (s.ivalue != tag) ++result.foreign;
      result.received.insert(static_cast<std::uint32_t>(s.ivalue2));
    });
  }
  return result;
}

}  // namespace

TEST(Transport, CheckTurnsCodesIntoText) {
  EXPECT_EQ(check(5, "x"), 5);
  try {
    check(DDS_RETCODE_TIMEOUT, "dds_waitset_wait");
    FAIL() << "check did not throw";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_TIMEOUT);
    EXPECT_NE(std::string(e.what()).find("dds_waitset_wait"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Timeout"), std::string::npos) << e.what();
  }
}

TEST(Transport, ConfigIsLoopbackUnicastOnly) {
  const std::string xml = cyclone_config_xml(42);
  EXPECT_NE(xml.find("<Domain id=\"42\">"), std::string::npos);
  EXPECT_NE(xml.find("name=\"lo\""), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  // Shutdown does not wait Cyclone's default second for acks that come late.
  EXPECT_NE(xml.find("<WriterLingerDuration>20ms</WriterLingerDuration>"), std::string::npos);
}

TEST(Transport, DefaultConfigBytesUnchanged) {
  // The loopback default is what every single-host run has used: byte for byte.
  EXPECT_EQ(cyclone_config_xml(42),
            "<CycloneDDS><Domain id=\"42\"><General><Interfaces><NetworkInterface name=\"lo\"/>"
            "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
            "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>24"
            "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
            "<Internal><WriterLingerDuration>20ms</WriterLingerDuration></Internal><Tracing>"
            "<Verbosity>none</Verbosity></Tracing></Domain></CycloneDDS>");
  EXPECT_EQ(process_network(), NetworkOptions{});
}

TEST(Transport, ConfigWithInterfaceAddressAndPeers) {
  NetworkOptions options;
  options.interface_name = "10.213.0.2";
  options.peers = {"10.213.0.1", "10.213.0.2", "10.213.0.3"};
  const std::string xml = cyclone_config_xml(7, options);
  EXPECT_NE(xml.find("<NetworkInterface address=\"10.213.0.2\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peers><Peer address=\"10.213.0.1\"/><Peer address=\"10.213.0.2\"/>"
                     "<Peer address=\"10.213.0.3\"/></Peers>"),
            std::string::npos)
      << xml;
  options.interface_name = "veth0";
  EXPECT_NE(cyclone_config_xml(7, options).find("<NetworkInterface name=\"veth0\"/>"),
            std::string::npos);
  EXPECT_NO_THROW(validate(options));
}

TEST(Transport, NetworkOptionsValidated) {
  NetworkOptions bad_peer;
  bad_peer.peers = {"10.0.0.1", "host\"/><x"};
  EXPECT_THROW(validate(bad_peer), std::invalid_argument);
  NetworkOptions bad_interface;
  bad_interface.interface_name = "lo\"/>";
  EXPECT_THROW(validate(bad_interface), std::invalid_argument);
  NetworkOptions no_peer;
  no_peer.peers.clear();
  EXPECT_THROW(validate(no_peer), std::invalid_argument);
  EXPECT_THROW(set_process_network(no_peer), std::invalid_argument);
  EXPECT_EQ(split_peers("10.0.0.1,10.0.0.2"), (std::vector<std::string>{"10.0.0.1", "10.0.0.2"}));
  EXPECT_EQ(join_peers({"10.0.0.1", "10.0.0.2"}), "10.0.0.1,10.0.0.2");
  EXPECT_TRUE(split_peers("").empty());
  EXPECT_FALSE(is_ipv4_address("10.0.0"));
  EXPECT_TRUE(is_ipv4_address("10.213.4.1"));
}

namespace {

// A leg-command topic with a writer and a reader of it, in one participant on a leased domain.
struct LegCommandLoop {
  LegCommandLoop(int domain_offset, hannibal::model::NodeId node)
      : lease(test_domain(domain_offset)),
        participant(lease.id()),
        topic(participant, hannibal::cluster::topics::leg_command(node), qos::lockstep()),
        writer(participant, topic, qos::lockstep()),
        reader(participant, topic, qos::lockstep()) {}
  DomainLease lease;
  Participant participant;
  Topic<hannibal_msg_LegCommand> topic;
  Writer<hannibal_msg_LegCommand> writer;
  Reader<hannibal_msg_LegCommand> reader;
};

}  // namespace

TEST(Transport, TypedWriteTakeInOneProcess) {
  LegCommandLoop loop(1, 2);
  auto& [lease, participant, topic, writer, reader] = loop;
  hannibal_msg_LegCommand cmd{};
  cmd.node = 2;
  cmd.tick = 77;
  cmd.target[1] = 0.25;
  cmd.report_tick = 70;
  ASSERT_GE(writer.write(cmd), 0);
  WaitSet waitset(participant);
  waitset.attach(reader.condition(), 9);
  std::array<dds_attach_t, 2> fired{};
  ASSERT_EQ(waitset.wait(fired, DDS_SECS(5)), 1);
  EXPECT_EQ(fired[0], 9);
  int n = 0;
  reader.take([&](const hannibal_msg_LegCommand& s, const dds_sample_info_t&) {
    ++n;
    EXPECT_EQ(s.node, 2);
    EXPECT_EQ(s.tick, 77u);
    EXPECT_DOUBLE_EQ(s.target[1], 0.25);
    EXPECT_EQ(s.report_tick, 70u);
  });
  EXPECT_EQ(n, 1);
  // Nothing left: the wait times out.
  EXPECT_EQ(waitset.wait(fired, DDS_MSECS(50)), 0);
}

// take() is noexcept exactly when its callback is, and a callback's exception reaches the
// caller (it used to be std::terminate: take() was noexcept whatever the callback did) with
// the loan returned, so the reader goes on taking.
TEST(Transport, TakePassesACallbacksExceptionOnAndTheReaderGoesOn) {
  LegCommandLoop loop(9, 3);
  auto& [lease, participant, topic, writer, reader] = loop;
  const auto quiet = [](const hannibal_msg_LegCommand&, const dds_sample_info_t&) noexcept {};
  const auto loud = [](const hannibal_msg_LegCommand&, const dds_sample_info_t&) {
    throw std::runtime_error("callback");
  };
  static_assert(noexcept(reader.take(quiet)));
  static_assert(!noexcept(reader.take(loud)));

  WaitSet waitset(participant);
  waitset.attach(reader.condition(), 1);
  std::array<dds_attach_t, 2> fired{};
  hannibal_msg_LegCommand cmd{};
  cmd.node = 3;
  cmd.tick = 1;
  ASSERT_GE(writer.write(cmd), 0);
  ASSERT_EQ(waitset.wait(fired, DDS_SECS(5)), 1);
  EXPECT_THROW(reader.take(loud), std::runtime_error);

  cmd.tick = 2;
  ASSERT_GE(writer.write(cmd), 0);
  ASSERT_EQ(waitset.wait(fired, DDS_SECS(5)), 1);
  std::uint32_t taken = 0;
  EXPECT_EQ(reader.take([&](const hannibal_msg_LegCommand& c, const dds_sample_info_t&) {
    taken = c.tick;
  }),
            1);
  EXPECT_EQ(taken, 2u);
}

TEST(Transport, GuardConditionWakesWaitSet) {
  const DomainLease lease = test_domain(2);
  Participant participant(lease.id());
  GuardCondition guard(participant);
  WaitSet waitset(participant);
  waitset.attach(guard.handle(), 5);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    guard.trigger();
  });
  std::array<dds_attach_t, 2> fired{};
  EXPECT_EQ(waitset.wait(fired, DDS_SECS(5)), 1);
  EXPECT_EQ(fired[0], 5);
  t.join();
}

TEST(Transport, WaitForMatchesBlocksUntilEveryCountIsReached) {
  const DomainLease lease = test_domain(6);
  Participant participant(lease.id());
  Topic<hannibal_msg_RunControl> topic(participant, "match", qos::control());
  Writer<hannibal_msg_RunControl> writer(participant, topic, qos::control());
  Reader<hannibal_msg_RunControl> first(participant, topic, qos::control());
  std::uint32_t mask_before = 0;
  ASSERT_GE(dds_get_status_mask(writer.handle(), &mask_before), 0);
  // The second reader comes later: the wait must last until it is matched.
  std::optional<Reader<hannibal_msg_RunControl>> second;
  // Timed from before the thread starts: a loaded machine may run the thread's sleep before
  // this thread reads the clock again.
  const auto t0 = std::chrono::steady_clock::now();
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(80));
    second.emplace(participant, topic, qos::control());
  });
  const std::array peers{match_target(writer, 2), match_target(first)};
  EXPECT_EQ(wait_for_matches(participant, peers, std::chrono::seconds(10)), MatchWait::matched);
  const auto waited = std::chrono::steady_clock::now() - t0;
  late.join();
  EXPECT_GE(waited, std::chrono::milliseconds(80));
  EXPECT_LT(waited, std::chrono::seconds(10));
  EXPECT_EQ(writer.matched_readers(), 2u);
  std::uint32_t mask_after = 0;
  ASSERT_GE(dds_get_status_mask(writer.handle(), &mask_after), 0);
  EXPECT_EQ(mask_after, mask_before) << "the writer's status mask was not restored";
}

TEST(Transport, WaitForMatchesTimesOutWithoutPeers) {
  const DomainLease lease = test_domain(7);
  Participant participant(lease.id());
  Topic<hannibal_msg_RunControl> topic(participant, "nobody", qos::control());
  Writer<hannibal_msg_RunControl> writer(participant, topic, qos::control());
  const auto t0 = std::chrono::steady_clock::now();
  const std::array peers{match_target(writer)};
  EXPECT_EQ(wait_for_matches(participant, peers, std::chrono::milliseconds(150)),
            MatchWait::timed_out);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(150));
}

TEST(Transport, WaitForMatchesEndsWhenTheAbortGuardTriggers) {
  const DomainLease lease = test_domain(8);
  Participant participant(lease.id());
  Topic<hannibal_msg_RunControl> topic(participant, "nobody", qos::control());
  Reader<hannibal_msg_RunControl> reader(participant, topic, qos::control());
  GuardCondition stop(participant);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    stop.trigger();
  });
  const auto t0 = std::chrono::steady_clock::now();
  const std::array peers{match_target(reader)};
  EXPECT_EQ(wait_for_matches(participant, peers, std::chrono::seconds(10), stop.handle()),
            MatchWait::aborted);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  t.join();
}

TEST(Transport, TwoProcessesExchangeThousandSamplesWithNoneLost) {
  const DomainLease lease = test_domain(3);
  const std::uint32_t domain = lease.id();
  const pid_t peer = spawn_peer(domain, 1000);
  const ExchangeResult r = exchange(domain, 11, 1000);
  EXPECT_EQ(r.received.size(), 1000u);
  EXPECT_EQ(r.foreign, 0);
  if (!r.received.empty()) {
    EXPECT_EQ(*r.received.begin(), 0u);
    EXPECT_EQ(*r.received.rbegin(), 999u);
  }
  EXPECT_EQ(wait_exit(peer), 0);
}

TEST(Transport, ExchangesOnDifferentDomainsDoNotHearEachOther) {
  const DomainLease l1 = test_domain(4);
  const DomainLease l2 = test_domain(5);
  const std::uint32_t d1 = l1.id();
  const std::uint32_t d2 = l2.id();
  ASSERT_NE(d1, d2);
  const pid_t p1 = spawn_peer(d1, 500);
  const pid_t p2 = spawn_peer(d2, 500);
  auto f1 = std::async(std::launch::async, [&] { return exchange(d1, 1, 500); });
  auto f2 = std::async(std::launch::async, [&] { return exchange(d2, 2, 500); });
  const ExchangeResult r1 = f1.get();
  const ExchangeResult r2 = f2.get();
  EXPECT_EQ(r1.received.size(), 500u);
  EXPECT_EQ(r2.received.size(), 500u);
  EXPECT_EQ(r1.foreign, 0) << "domain " << d1 << " heard domain " << d2;
  EXPECT_EQ(r2.foreign, 0) << "domain " << d2 << " heard domain " << d1;
  EXPECT_EQ(wait_exit(p1), 0);
  EXPECT_EQ(wait_exit(p2), 0);
}
