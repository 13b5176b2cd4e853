#include "hannibal/transport/config.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace hannibal::transport {

std::string cyclone_config_xml(std::uint32_t domain_id, const NetworkOptions& options) {
  // Unicast discovery to the peer only: no multicast, bound to one interface, so runs on
  // one host never reach the network and each domain id is its own world.
  std::string xml;
  xml += "<CycloneDDS><Domain id=\"" + std::to_string(domain_id) + "\">";
  xml += "<General><Interfaces><NetworkInterface name=\"" + options.interface_name +
         "\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>";
  xml += "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>" +
         std::to_string(options.max_participants) +
         "</MaxAutoParticipantIndex><Peers><Peer address=\"" + options.peer +
         "\"/></Peers></Discovery>";
  // A deleted writer waits for its readers' acks at most this long (Cyclone's default is 1 s,
  // and without a heartbeat due the acks come only after 100 ms): what must arrive before a
  // participant goes is waited for explicitly (dds_wait_for_acks, or held until STOP).
  xml += "<Internal><WriterLingerDuration>20ms</WriterLingerDuration></Internal>";
  xml += "<Tracing><Verbosity>none</Verbosity></Tracing>";
  xml += "</Domain></CycloneDDS>";
  return xml;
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
