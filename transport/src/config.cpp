#include "hannibal/transport/config.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace hannibal::transport {

std::string cyclone_config_xml(std::uint32_t domain_id, const NetworkOptions& options) {
  // Unicast discovery to the peer only: no multicast, bound to one interface, so runs on
  // one host never reach the network and each domain id is its own world.
  std::string xml;
  xml += "<CycloneDDS><Domain id=\"" + std::to_string(domain_id) + "\">";
  // An interface given by address binds to whichever interface holds it.
  const char* by = is_ipv4_address(options.interface_name) ? "address" : "name";
  xml += std::string("<General><Interfaces><NetworkInterface ") + by + "=\"" +
         options.interface_name +
         "\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>";
  xml += "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>" +
         std::to_string(options.max_participants) + "</MaxAutoParticipantIndex><Peers>";
  for (const std::string& peer : options.peers) xml += "<Peer address=\"" + peer + "\"/>";
  xml += "</Peers></Discovery>";
  // A deleted writer waits for its readers' acks at most this long (Cyclone's default is 1 s,
  // and without a heartbeat due the acks come only after 100 ms): what must arrive before a
  // participant goes is waited for explicitly (dds_wait_for_acks, or held until STOP).
  xml += "<Internal><WriterLingerDuration>20ms</WriterLingerDuration></Internal>";
  xml += "<Tracing><Verbosity>none</Verbosity></Tracing>";
  xml += "</Domain></CycloneDDS>";
  return xml;
}

bool is_ipv4_address(const std::string& text) {
  in_addr parsed{};
  return !text.empty() && ::inet_pton(AF_INET, text.c_str(), &parsed) == 1;
}

void validate(const NetworkOptions& options) {
  const std::string& name = options.interface_name;
  const bool name_ok =
      !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == '-' ||
               c == '_' || c == ':';
      });
  if (!name_ok)
    throw std::invalid_argument("network interface '" + name +
                                "': expected an interface name or an IPv4 address");
  if (options.peers.empty()) throw std::invalid_argument("network: no discovery peer");
  for (const std::string& peer : options.peers) {
    if (!is_ipv4_address(peer))
      throw std::invalid_argument("network peer '" + peer + "': expected an IPv4 address");
  }
  if (options.max_participants < 1 || options.max_participants > 120)
    throw std::invalid_argument("network max_participants " +
                                std::to_string(options.max_participants) + ": expected 1..120");
}

std::vector<std::string> split_peers(const std::string& text) {
  std::vector<std::string> peers;
  std::size_t from = 0;
  while (from <= text.size()) {
    const std::size_t comma = std::min(text.find(',', from), text.size());
    if (comma > from) peers.push_back(text.substr(from, comma - from));
    from = comma + 1;
  }
  return peers;
}

std::string join_peers(const std::vector<std::string>& peers) {
  std::string text;
  for (const std::string& peer : peers) text += (text.empty() ? "" : ",") + peer;
  return text;
}

namespace {
NetworkOptions& mutable_process_network() {
  static NetworkOptions options;
  return options;
}
}  // namespace

const NetworkOptions& process_network() noexcept {
  return mutable_process_network();
}

void set_process_network(const NetworkOptions& options) {
  validate(options);
  mutable_process_network() = options;
}

namespace {
// The discovery port of participant index 0 on a domain (RTPS port mapping).
int discovery_port(std::uint32_t domain_id) {
  return 7400 + 250 * static_cast<int>(domain_id) + 10;
}

bool port_free(int port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  ::close(fd);
  return ok;
}
}  // namespace

std::uint32_t choose_free_domain_id(std::uint64_t salt) {
  const std::uint32_t first = 1 + static_cast<std::uint32_t>(salt % (kMaxDomainId - 1));
  for (std::uint32_t i = 0; i < kMaxDomainId; ++i) {
    const std::uint32_t id = 1 + (first - 1 + i) % (kMaxDomainId - 1);
    if (port_free(discovery_port(id)) && port_free(discovery_port(id) + 2)) return id;
  }
  throw std::runtime_error("no free DDS domain id in 1.." + std::to_string(kMaxDomainId - 1));
}

DomainLease::DomainLease(std::uint64_t salt) {
  const char* dir = "/tmp/hannibal-domains";
  ::mkdir(dir, 0777);
  const std::uint32_t first = 1 + static_cast<std::uint32_t>(salt % (kMaxDomainId - 1));
  for (std::uint32_t i = 0; i < kMaxDomainId; ++i) {
    const std::uint32_t id = 1 + (first - 1 + i) % (kMaxDomainId - 1);
    const std::string path = std::string(dir) + "/" + std::to_string(id) + ".lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      continue;
    }
    if (port_free(discovery_port(id)) && port_free(discovery_port(id) + 2)) {
      id_ = id;
      fd_ = fd;
      return;
    }
    ::close(fd);
  }
  throw std::runtime_error("no free DDS domain id in 1.." + std::to_string(kMaxDomainId - 1));
}

DomainLease::~DomainLease() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the lock
}

std::uint32_t domain_from_environment(std::uint32_t fallback) {
  const char* value = std::getenv("HANNIBAL_DOMAIN");
  if (value == nullptr || *value == '\0') return fallback;
  char* end = nullptr;
  const unsigned long id = std::strtoul(value, &end, 10);
  if (*end != '\0' || id > kMaxDomainId) {
    throw std::runtime_error(std::string("HANNIBAL_DOMAIN='") + value +
                             "': expected an integer 0.." + std::to_string(kMaxDomainId));
  }
  return static_cast<std::uint32_t>(id);
}

}  // namespace hannibal::transport
