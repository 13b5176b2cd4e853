// Domain selection and the loopback-only Cyclone configuration generated at start-up.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hannibal::transport {

struct NetworkOptions {
  // The interface to bind to: a name ("lo", "eth0") or an IPv4 address of this host.
  std::string interface_name = "lo";               // loopback only by default
  std::vector<std::string> peers = {"127.0.0.1"};  // unicast discovery peers (no multicast)
  int max_participants = 24;  // participant indices probed by unicast discovery, per peer
  bool operator==(const NetworkOptions&) const = default;
};

// Cyclone XML for one domain with the given options.
std::string cyclone_config_xml(std::uint32_t domain_id, const NetworkOptions& options = {});

// True for a dotted IPv4 address ("10.213.0.1"), the form peers and interface addresses take.
bool is_ipv4_address(const std::string& text);

// Throws std::invalid_argument naming the value when the interface is empty or holds
// anything but letters, digits, '.', '-', '_', ':' (it goes into XML), or a peer is not an
// IPv4 address, or there is no peer.
void validate(const NetworkOptions& options);

// "10.0.0.1,10.0.0.2" <-> {"10.0.0.1", "10.0.0.2"} (the --peers argument of the processes).
std::vector<std::string> split_peers(const std::string& text);
std::string join_peers(const std::vector<std::string>& peers);

// The network a participant uses when none is given: loopback, unless the process set
// another once at start-up (a cluster process placed on a remote host, from --interface
// and --peers). Cyclone configures a domain once per process, so this is process-wide.
const NetworkOptions& process_network() noexcept;
void set_process_network(const NetworkOptions& options);  // validates; before any participant

// Highest domain id whose port range (7400 + 250·id) stays below 65536.
inline constexpr std::uint32_t kMaxDomainId = 230;

// A domain id that no other run on this host is using right now: probes the discovery
// port of candidate ids, starting from one derived from `salt` (e.g. the pid). Does not
// reserve it (see DomainLease).
std::uint32_t choose_free_domain_id(std::uint64_t salt);

// A domain id held for the lifetime of this object: an flock()ed file per id under
// /tmp/hannibal-domains, taken only when the id's discovery port is also free, so two
// launchers started at the same instant never pick the same domain.
class DomainLease {
 public:
  explicit DomainLease(std::uint64_t salt);  // throws std::runtime_error when none is free
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  ~DomainLease();
  std::uint32_t id() const noexcept { return id_; }

 private:
  std::uint32_t id_ = 0;
  int fd_ = -1;
};

// Domain id from the HANNIBAL_DOMAIN environment variable, or `fallback`.
std::uint32_t domain_from_environment(std::uint32_t fallback);

}  // namespace hannibal::transport
