#include "hannibal/transport/qos.hpp"

#include <new>
#include <utility>

namespace hannibal::transport {

Qos::Qos() : qos_(dds_create_qos()) {
  if (qos_ == nullptr) throw std::bad_alloc();
}
Qos::Qos(Qos&& other) noexcept : qos_(std::exchange(other.qos_, nullptr)) {}
Qos::~Qos() {
  if (qos_ != nullptr) dds_delete_qos(qos_);
}

namespace qos {
namespace {
constexpr std::int32_t kStatusSamplesKept = 4096;  // a few seconds of a flood, a few kB each
}  // namespace
Qos lockstep(std::int32_t depth) {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  return q;
}
Qos status() {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}
Qos status_every_sample() {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_resource_limits(q.get(), kStatusSamplesKept, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return q;
}
Qos control() {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_durability_service(q.get(), 0, DDS_HISTORY_KEEP_ALL, 0, DDS_LENGTH_UNLIMITED,
                              DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return q;
}
Qos reliable_keep_all() {
  Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(5));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  return q;
}
}  // namespace qos

}  // namespace hannibal::transport
