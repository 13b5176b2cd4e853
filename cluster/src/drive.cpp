#include "hannibal/cluster/drive.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>
#include <thread>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/transport/process.hpp"

namespace hannibal::cluster {

DriveInbox::DriveInbox(const std::filesystem::path& record)
    : fd_(::open(record.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644)) {
  if (fd_ < 0)
    throw std::system_error(errno, std::generic_category(), "cannot open " + record.string());
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && st.st_size == 0) {
    const std::string_view h = scenario::kCommandsCsvHeader;
    if (::write(fd_, h.data(), h.size()) != static_cast<ssize_t>(h.size())) ++record_failures_;
  }
}

DriveInbox::~DriveInbox() {
  if (fd_ >= 0) ::close(fd_);
}

bool DriveInbox::receive(const hannibal_msg_RunControl& c) noexcept {
  SampleFault why = SampleFault::none;
  const std::optional<DriveSetting> d = drive_setting(c, why);
  if (refused_.refuse(why, "drive sample")) return false;
  if (count_ == pending_.size()) {
    refused_.refuse(SampleFault::out_of_range, "drive sample (more than 64 in one tick)");
    return false;
  }
  pending_[count_++] = *d;
  return true;
}

bool DriveInbox::apply(std::uint32_t tick, double sim_time, scenario::TimelineStep& due) noexcept {
  if (count_ == 0) return false;
  scenario::Command merged;
  std::array<char, 128> sources{};  // the distinct senders, joined by '+'
  std::size_t sources_len = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    const DriveSetting& d = pending_[i];
    if (d.change.gait) {
      merged.gait = d.change.gait;
      due.stages = scenario::stages_per_period(*d.change.gait);
    }
    if (d.change.turn) {
      merged.turn = d.change.turn;
      due.turn = d.change.turn;
    }
    if (d.change.direction) {
      merged.direction = d.change.direction;
      due.direction = *d.change.direction == scenario::Direction::forward ? 1 : -1;
    }
    bool seen = false;
    for (std::size_t j = 0; j < i && !seen; ++j)
      seen = pending_[j].source_name() == d.source_name();
    const std::string_view name = d.source_name();
    if (!seen && sources_len + name.size() + 1 < sources.size()) {
      if (sources_len > 0) sources[sources_len++] = '+';
      std::memcpy(sources.data() + sources_len, name.data(), name.size());
      sources_len += name.size();
    }
  }
  applied_ += count_;
  count_ = 0;
  std::array<char, 256> row{};
  const std::size_t n = scenario::format_commands_row(row.data(), row.size(), tick, sim_time,
                                                      merged, {sources.data(), sources_len});
  if (n == 0 || ::write(fd_, row.data(), n) != static_cast<ssize_t>(n)) ++record_failures_;
  // A human's rate, not the tick's: worth a line in the body's log.
  if (n > 0)
    spdlog::info("t={:.3f} (tick {}): drive command applied: {}", sim_time, tick,
                 std::string_view(row.data(), n - 1));
  return true;
}

DrivePublisher::DrivePublisher(std::uint32_t domain, std::string source)
    : source_(std::move(source)),
      participant_(domain),
      topic_(participant_, topics::drive(), transport::qos::reliable_keep_all()),
      writer_(participant_, topic_, transport::qos::reliable_keep_all()) {
  if (!is_drive_source(source_))
    throw std::invalid_argument("drive sender name '" + source_ +
                                "': expected 1 to 31 of a-z, 0-9, '_', '-'");
}

bool DrivePublisher::wait_for_body(std::chrono::milliseconds timeout) {
  const std::array peers{transport::match_target(writer_, 1)};
  return transport::wait_for_matches(participant_, peers, timeout) == transport::MatchWait::matched;
}

std::string DrivePublisher::send(const scenario::Command& change,
                                 std::chrono::milliseconds ack_timeout) {
  const std::lock_guard lock(mutex_);
  const std::vector<hannibal_msg_RunControl> samples = to_control(change, source_);
  if (samples.empty()) return "nothing to send: no gait, turn or direction";
  if (writer_.matched_readers() == 0)
    return "no run on DDS domain " + std::to_string(domain()) + ": no body reads drive commands";
  for (const hannibal_msg_RunControl& c : samples) {
    const dds_return_t rc = writer_.write(c);
    if (rc < 0) return "drive sample not written: " + transport::dds_error_text(rc);
  }
  const dds_return_t acked = writer_.wait_for_acks(
      std::chrono::duration_cast<std::chrono::nanoseconds>(ack_timeout).count());
  if (acked < 0)
    return "drive command not acknowledged by the body on DDS domain " + std::to_string(domain()) +
           ": " + transport::dds_error_text(acked);
  return {};
}

std::string drive_request(DrivePublisher& publisher, std::string_view request) {
  scenario::Command change;
  try {
    change = parse_drive_request(request);
  } catch (const DriveRequestError& e) {
    return e.what();
  }
  if (!publisher.wait_for_body(std::chrono::seconds(2)))
    return "no run on DDS domain " + std::to_string(publisher.domain()) +
           ": no body reads drive commands";
  return publisher.send(change);
}

}  // namespace hannibal::cluster
