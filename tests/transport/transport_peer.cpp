// Test peer: on --domain D, echoes every RunControl sample from topic "ping" to "pong"
// until it has echoed --count samples or --timeout seconds pass. Exit 0 when all echoed.
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "hannibal/cluster/types.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/signals.hpp"

using namespace hannibal::transport;

int main(int argc, char** argv) {
  ShutdownSignal shutdown;
  die_with_parent();
  std::uint32_t domain = 0;
  long count = 1000;
  double timeout_s = 30;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--domain") domain = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    if (key == "--count") count = std::atol(argv[i + 1]);
    if (key == "--timeout") timeout_s = std::atof(argv[i + 1]);
  }
  try {
    Participant participant(domain);
    Topic<hannibal_msg_RunControl> ping(participant, "ping", qos::reliable_keep_all());
    Topic<hannibal_msg_RunControl> pong(participant, "pong", qos::reliable_keep_all());
    Reader<hannibal_msg_RunControl> reader(participant, ping, qos::reliable_keep_all());
    Writer<hannibal_msg_RunControl> writer(participant, pong, qos::reliable_keep_all());
    GuardCondition stop(participant);
    shutdown.attach(stop.handle());
    WaitSet waitset(participant);
    waitset.attach(reader.condition(), 1);
    waitset.attach(stop.handle(), 2);
    long echoed = 0;
    const auto timeout = std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::duration<double>(timeout_s));
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    // Volatile samples written before the pong reader is matched would go nowhere.
    const std::array peers{match_target(writer)};
    if (wait_for_matches(participant, peers, timeout, stop.handle()) != MatchWait::matched) {
      std::fprintf(stderr, "transport_peer: the pong reader did not match within %.1f s\n",
                   timeout_s);
      return 1;
    }
    while (echoed < count && !shutdown.requested() && std::chrono::steady_clock::now() < deadline) {
      std::array<dds_attach_t, 4> fired{};
      check(waitset.wait(fired, DDS_MSECS(100)), "dds_waitset_wait");
      // take() is noexcept: a failed write is kept and thrown after it.
      dds_return_t write_rc = DDS_RETCODE_OK;
      check(reader.take([&](const hannibal_msg_RunControl& s, const dds_sample_info_t&) {
        if (const dds_return_t rc = writer.write(s); rc < 0) {
          write_rc = rc;
        } else {
          ++echoed;
        }
      }),
            "dds_take ping");
      check(write_rc, "dds_write pong");
    }
    // The last pongs must be acknowledged before the participant goes.
    check(writer.wait_for_acks(DDS_SECS(5)), "dds_wait_for_acks pong");
    std::printf("echoed %ld\n", echoed);
    return echoed == count ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "transport_peer: %s\n", e.what());
    return 3;
  }
}
