// Small RAII types over the Cyclone DDS C API: participant, topic, writer, reader,
// waitset, guard condition, and loaned samples. Cyclone has no C++ binding in Debian.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>

#include <dds/dds.h>

#include "hannibal/transport/config.hpp"
#include "hannibal/transport/entity.hpp"
#include "hannibal/transport/error.hpp"
#include "hannibal/transport/qos.hpp"

namespace hannibal::transport {

// Maps a generated C type to its topic descriptor; specialised in types.hpp.
template <typename T>
struct TopicTraits;

// A participant on its own domain, created with the generated configuration: the process's
// network (process_network(), loopback unless set) or the one given. Several participants of
// one process may share a domain (reference-counted; the first one's network configures it).
class Participant {
 public:
  explicit Participant(std::uint32_t domain_id) : Participant(domain_id, process_network()) {}
  Participant(std::uint32_t domain_id, const NetworkOptions& options);
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) noexcept = default;
  Participant& operator=(Participant&&) noexcept = default;
  ~Participant();

  dds_entity_t handle() const noexcept { return entity_.handle(); }
  std::uint32_t domain_id() const noexcept { return domain_id_; }

 private:
  std::uint32_t domain_id_;
  Entity entity_;
};

template <typename T>
class Topic {
 public:
  Topic(const Participant& participant, const std::string& name, const Qos& qos)
      : name_(name),
        entity_(check(dds_create_topic(participant.handle(), TopicTraits<T>::descriptor(),
                                       name.c_str(), qos.get(), nullptr),
                      "dds_create_topic " + name)) {}
  dds_entity_t handle() const noexcept { return entity_.handle(); }
  const std::string& name() const noexcept { return name_; }

 private:
  std::string name_;
  Entity entity_;
};

template <typename T>
class Writer {
 public:
  Writer(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : topic_name_(topic.name()),
        entity_(check(dds_create_writer(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "dds_create_writer " + topic.name())) {}

  // Per-tick path: returns the Cyclone code rather than throwing.
  dds_return_t write(const T& sample) noexcept { return dds_write(entity_.handle(), &sample); }
  // Number of matched readers (for discovery waits).
  std::uint32_t matched_readers() const {
    dds_publication_matched_status_t st{};
    check(dds_get_publication_matched_status(entity_.handle(), &st),
          "publication_matched " + topic_name_);
    return st.current_count;
  }
  // Blocks until every matched reader has acknowledged all that was written, or `timeout`
  // (DDS_RETCODE_TIMEOUT): before a participant goes whose last samples must arrive.
  dds_return_t wait_for_acks(dds_duration_t timeout) const noexcept {
    return dds_wait_for_acks(entity_.handle(), timeout);
  }
  dds_entity_t handle() const noexcept { return entity_.handle(); }

 private:
  std::string topic_name_;
  Entity entity_;
};

template <typename T>
class Reader {
 public:
  static constexpr std::int32_t kBatch = 32;

  Reader(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : topic_name_(topic.name()),
        entity_(check(dds_create_reader(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "dds_create_reader " + topic.name())),
        condition_(check(dds_create_readcondition(entity_.handle(), DDS_ANY_STATE),
                         "dds_create_readcondition " + topic.name())) {}

  // Takes every available sample, calling on_sample(const T&, const dds_sample_info_t&)
  // for each one with valid data. Samples are loaned (no copy, no allocation) and
  // returned before take() returns. Returns the number of samples taken or a negative code.
  // noexcept exactly when on_sample is: a callback that may throw (the launcher's, which
  // write files) has its exception passed on, after the loan is returned.
  template <typename F>
  dds_return_t take(F&& on_sample) noexcept(
      noexcept(on_sample(std::declval<const T&>(), std::declval<const dds_sample_info_t&>()))) {
    dds_return_t total = 0;
    for (;;) {
      std::array<void*, kBatch> buffer{};
      std::array<dds_sample_info_t, kBatch> info{};
      const dds_return_t n =
          dds_take(entity_.handle(), buffer.data(), info.data(), static_cast<size_t>(kBatch),
                   static_cast<std::uint32_t>(kBatch));
      if (n < 0) return n;
      if (n == 0) break;
      const Loan loan{entity_.handle(), buffer.data(), n};
      for (dds_return_t i = 0; i < n; ++i) {
        const auto idx = static_cast<std::size_t>(i);
        if (info[idx].valid_data) on_sample(*static_cast<const T*>(buffer[idx]), info[idx]);
      }
      total += n;
      if (n < kBatch) break;
    }
    return total;
  }

  std::uint32_t matched_writers() const {
    dds_subscription_matched_status_t st{};
    check(dds_get_subscription_matched_status(entity_.handle(), &st),
          "subscription_matched " + topic_name_);
    return st.current_count;
  }
  dds_entity_t handle() const noexcept { return entity_.handle(); }
  // Triggers a waitset while unread samples are present.
  dds_entity_t condition() const noexcept { return condition_.handle(); }

 private:
  // The samples of one dds_take, returned to the reader however the scope ends.
  class Loan {
   public:
    Loan(dds_entity_t reader, void** samples, dds_return_t count) noexcept
        : reader_(reader), samples_(samples), count_(count) {}
    Loan(const Loan&) = delete;
    Loan& operator=(const Loan&) = delete;
    ~Loan() { (void)dds_return_loan(reader_, samples_, count_); }

   private:
    dds_entity_t reader_;
    void** samples_;
    dds_return_t count_;
  };

  std::string topic_name_;
  Entity entity_;
  Entity condition_;
};

class GuardCondition {
 public:
  explicit GuardCondition(const Participant& participant);
  void trigger() noexcept { dds_set_guardcondition(entity_.handle(), true); }
  void reset() noexcept { dds_set_guardcondition(entity_.handle(), false); }
  bool triggered() const noexcept;
  dds_entity_t handle() const noexcept { return entity_.handle(); }

 private:
  Entity entity_;
};

// Blocks until an attached condition triggers or the timeout passes.
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  void attach(dds_entity_t condition, dds_attach_t tag);
  void detach(dds_entity_t condition);
  // Fills `triggered` with the tags of the triggered conditions; returns how many (0 on
  // timeout) or a negative Cyclone code.
  dds_return_t wait(std::span<dds_attach_t> triggered, dds_duration_t timeout) noexcept;
  // The same until `deadline`, an absolute time on dds_time()'s clock (CLOCK_REALTIME).
  dds_return_t wait_until(std::span<dds_attach_t> triggered, dds_time_t deadline) noexcept;

 private:
  Entity entity_;
};

}  // namespace hannibal::transport
