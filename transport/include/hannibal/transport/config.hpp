// Domain selection and the loopback-only Cyclone configuration generated at start-up.
#pragma once

#include <cstdint>
#include <string>

namespace hannibal::transport {

struct NetworkOptions {
  std::string interface_name = "lo";  // bind to loopback only by default
  std::string peer = "127.0.0.1";     // unicast discovery peer (no multicast)
  int max_participants = 24;          // participant indices probed by unicast discovery
};

// Cyclone XML for one domain with the given options.
std::string cyclone_config_xml(std::uint32_t domain_id, const NetworkOptions& options = {});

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
