// Driving a running cluster (docs/contracts.md §7.6): drive commands travel on their own
// topic (topics::drive()) from a sender (`hannibal drive`, the viewer) to the body, which
// applies them at its next tick, after the scenario's timeline, and records each in the run
// directory's commands.csv (scenario/commands_csv.hpp) with the tick it took effect at.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <string_view>

#include "hannibal.h"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/scenario/scenario.hpp"
#include "hannibal/transport/dds.hpp"

namespace hannibal::cluster {

// The body's side: received samples wait here for the next tick.
class DriveInbox {
 public:
  static constexpr std::size_t kCapacity = 64;  // settings per tick; more are refused

  // Appends to `record` (commands.csv), writing its header if the file is new or empty.
  // Throws std::system_error if it cannot be opened.
  explicit DriveInbox(const std::filesystem::path& record);
  ~DriveInbox();
  DriveInbox(const DriveInbox&) = delete;
  DriveInbox& operator=(const DriveInbox&) = delete;

  // Checks one received sample (cluster/sample_checks.hpp drive_setting): a good one waits
  // for the next tick, a bad one is counted and logged, never applied.
  bool receive(const hannibal_msg_RunControl& c) noexcept;

  // Folds the settings received since the last call into `due` (the timeline's step of this
  // tick: a drive setting overrides it) and writes them as one commands.csv row with the
  // tick and its sim time (one write: a crash leaves whole rows). True if any was applied.
  bool apply(std::uint32_t tick, double sim_time, scenario::TimelineStep& due) noexcept;

  std::uint64_t applied() const noexcept { return applied_; }
  std::uint64_t refused() const noexcept { return refused_.count(); }
  std::uint64_t record_failures() const noexcept { return record_failures_; }

 private:
  int fd_ = -1;
  std::array<DriveSetting, kCapacity> pending_{};
  std::size_t count_ = 0;
  std::uint64_t applied_ = 0;
  std::uint64_t record_failures_ = 0;
  RefusedSamples refused_;
};

// The sender's side: one participant on the run's domain, a writer on the drive topic.
// Thread-safe (a web server may call it from several threads).
class DrivePublisher {
 public:
  // `source` names the sender in commands.csv (is_drive_source; std::invalid_argument if not).
  DrivePublisher(std::uint32_t domain, std::string source);

  // Blocks until a body process reads the drive topic (a run is on the domain), at most
  // `timeout`; false if none did.
  bool wait_for_body(std::chrono::milliseconds timeout);

  // Publishes the change (one sample per key set) and waits up to `ack_timeout` for the
  // body to acknowledge it. Returns "" when acknowledged, else why not.
  std::string send(const scenario::Command& change,
                   std::chrono::milliseconds ack_timeout = std::chrono::seconds(5));

  std::uint32_t domain() const noexcept { return participant_.domain_id(); }

 private:
  std::mutex mutex_;
  std::string source_;
  transport::Participant participant_;
  transport::Topic<hannibal_msg_RunControl> topic_;
  transport::Writer<hannibal_msg_RunControl> writer_;
};

// The whole of a drive request, as the viewer's POST /api/control hands it over: parses and
// checks `request` (parse_drive_request: key=value items, one a line) and sends it through
// `publisher`, waiting briefly for the body if it has not matched yet. Returns "" when the
// body acknowledged it, else the message (the request's problem naming key, value and what
// was expected; or that no run is on the domain).
std::string drive_request(DrivePublisher& publisher, std::string_view request);

}  // namespace hannibal::cluster
