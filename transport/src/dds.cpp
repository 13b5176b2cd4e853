#include "hannibal/transport/dds.hpp"

#include <map>
#include <mutex>

namespace hannibal::transport {

namespace {
// dds_create_domain may be called once per domain and process; participants of one
// process share it. Reference-counted so the domain goes when its last participant does.
struct DomainRegistry {
  std::mutex mutex;
  std::map<std::uint32_t, std::pair<dds_entity_t, int>> domains;

  void acquire(std::uint32_t id, const NetworkOptions& options) {
    std::lock_guard lock(mutex);
    auto it = domains.find(id);
    if (it != domains.end()) {
      ++it->second.second;
      return;
    }
    const std::string xml = cyclone_config_xml(id, options);
    const dds_entity_t domain =
        check(dds_create_domain(id, xml.c_str()), "dds_create_domain " + std::to_string(id));
    domains.emplace(id, std::make_pair(domain, 1));
  }
  void release(std::uint32_t id) noexcept {
    std::lock_guard lock(mutex);
    auto it = domains.find(id);
    if (it == domains.end()) return;
    if (--it->second.second == 0) {
      dds_delete(it->second.first);
      domains.erase(it);
    }
  }
};
DomainRegistry& registry() {
  static DomainRegistry r;
  return r;
}
}  // namespace

Participant::Participant(std::uint32_t domain_id, const NetworkOptions& options)
    : domain_id_(domain_id) {
  registry().acquire(domain_id, options);
  const dds_entity_t p = dds_create_participant(domain_id, nullptr, nullptr);
  if (p < 0) {
    registry().release(domain_id);
    throw DdsError("dds_create_participant on domain " + std::to_string(domain_id), p);
  }
  entity_ = Entity(p);
}

Participant::~Participant() {
  if (entity_) {
    entity_.reset();
    registry().release(domain_id_);
  }
}

GuardCondition::GuardCondition(const Participant& participant)
    : entity_(check(dds_create_guardcondition(participant.handle()), "dds_create_guardcondition")) {
}

bool GuardCondition::triggered() const noexcept {
  bool value = false;
  dds_read_guardcondition(entity_.handle(), &value);
  return value;
}

WaitSet::WaitSet(const Participant& participant)
    : entity_(check(dds_create_waitset(participant.handle()), "dds_create_waitset")) {}

void WaitSet::attach(dds_entity_t condition, dds_attach_t tag) {
  check(dds_waitset_attach(entity_.handle(), condition, tag), "dds_waitset_attach");
}

void WaitSet::detach(dds_entity_t condition) {
  check(dds_waitset_detach(entity_.handle(), condition), "dds_waitset_detach");
}

dds_return_t WaitSet::wait(std::span<dds_attach_t> triggered, dds_duration_t timeout) noexcept {
  return dds_waitset_wait(entity_.handle(), triggered.data(), triggered.size(), timeout);
}

dds_return_t WaitSet::wait_until(std::span<dds_attach_t> triggered, dds_time_t deadline) noexcept {
  return dds_waitset_wait_until(entity_.handle(), triggered.data(), triggered.size(), deadline);
}

}  // namespace hannibal::transport
