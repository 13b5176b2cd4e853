// A user-space Ethernet hub with a fixed one-way delay, for the multi-host test's links on
// kernels without tc netem (CONFIG_NET_SCH_NETEM): every frame that arrives on one port is
// sent out of every other port `delay_ms` later. Ports are interfaces of the namespace it
// runs in. Usage: delay_hub DELAY_MS IFACE... (runs until SIGTERM/SIGINT).
#include <arpa/inet.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <utility>
#include <vector>

#include <linux/if_ether.h>
#include <linux/if_packet.h>
#include <net/if.h>

namespace {

using Clock = std::chrono::steady_clock;

volatile sig_atomic_t stop_requested = 0;
void on_signal(int /*signo*/) {
  stop_requested = 1;
}

struct Frame {
  Clock::time_point due;
  std::size_t in_port = 0;
  std::vector<unsigned char> bytes;
};

// veth leaves the UDP checksum to an offload that a frame re-sent from user space never
// gets; UDP over IPv4 may carry none (0), which the receiver then does not verify.
void clear_udp_checksum(std::vector<unsigned char>& frame) {
  constexpr std::size_t kEth = 14;
  if (frame.size() < kEth + 20 || frame[12] != 0x08 || frame[13] != 0x00) return;  // IPv4
  const std::size_t ihl = static_cast<std::size_t>(frame[kEth] & 0x0fU) * 4;
  const bool first_fragment = ((frame[kEth + 6] & 0x1fU) | frame[kEth + 7]) == 0;
  if (frame[kEth + 9] != 17 || !first_fragment || frame.size() < kEth + ihl + 8) return;  // UDP
  frame[kEth + ihl + 6] = 0;
  frame[kEth + ihl + 7] = 0;
}

int open_port(const char* name) {
  const int fd = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
  if (fd < 0) return -1;
  sockaddr_ll addr{};
  addr.sll_family = AF_PACKET;
  addr.sll_protocol = htons(ETH_P_ALL);
  addr.sll_ifindex = static_cast<int>(::if_nametoindex(name));
  if (addr.sll_ifindex == 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  packet_mreq mreq{};
  mreq.mr_ifindex = addr.sll_ifindex;
  mreq.mr_type = PACKET_MR_PROMISC;
  ::setsockopt(fd, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mreq, sizeof mreq);
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: delay_hub DELAY_MS IFACE IFACE...\n");
    return 2;
  }
  const auto delay = std::chrono::microseconds(std::llround(std::atof(argv[1]) * 1000.0));
  std::vector<int> ports;
  for (int i = 2; i < argc; ++i) {
    const int fd = open_port(argv[i]);
    if (fd < 0) {
      std::fprintf(stderr, "delay_hub: %s: %s\n", argv[i], std::strerror(errno));
      return 1;
    }
    ports.push_back(fd);
  }
  struct sigaction action {};
  action.sa_handler = on_signal;
  ::sigaction(SIGTERM, &action, nullptr);
  ::sigaction(SIGINT, &action, nullptr);
  std::vector<pollfd> fds;
  fds.reserve(ports.size());
  for (const int fd : ports) fds.push_back({.fd = fd, .events = POLLIN, .revents = 0});
  std::deque<Frame> queue;  // one delay for all: arrival order is due order
  std::vector<unsigned char> buffer(65536);
  while (stop_requested == 0) {
    // Microsecond timeouts (ppoll): poll's milliseconds would add up to 1 ms per frame.
    long long wait_ns = 100'000'000;
    if (!queue.empty()) {
      const auto left =
          std::chrono::duration_cast<std::chrono::nanoseconds>(queue.front().due - Clock::now());
      wait_ns = std::max<long long>(0, left.count());
    }
    const timespec timeout{.tv_sec = wait_ns / 1'000'000'000, .tv_nsec = wait_ns % 1'000'000'000};
    if (::ppoll(fds.data(), fds.size(), &timeout, nullptr) < 0 && errno != EINTR) return 1;
    for (std::size_t p = 0; p < fds.size(); ++p) {
      if ((fds[p].revents & POLLIN) == 0) continue;
      for (;;) {
        sockaddr_ll from{};
        socklen_t from_len = sizeof from;
        const ssize_t n = ::recvfrom(ports[p], buffer.data(), buffer.size(), MSG_DONTWAIT,
                                     reinterpret_cast<sockaddr*>(&from), &from_len);
        if (n <= 0) break;
        if (from.sll_pkttype == PACKET_OUTGOING) continue;  // our own sends, seen again
        Frame frame;
        frame.due = Clock::now() + delay;
        frame.in_port = p;
        frame.bytes.assign(buffer.begin(), buffer.begin() + n);
        clear_udp_checksum(frame.bytes);
        queue.push_back(std::move(frame));
      }
    }
    const auto now = Clock::now();
    while (!queue.empty() && queue.front().due <= now) {
      const Frame& f = queue.front();
      for (std::size_t p = 0; p < ports.size(); ++p) {
        if (p != f.in_port) ::send(ports[p], f.bytes.data(), f.bytes.size(), MSG_DONTWAIT);
      }
      queue.pop_front();
    }
  }
  return 0;
}
