// What every cluster process shares: its logger and its status heartbeat.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <spdlog/logger.h>

#include "hannibal/cluster/types.hpp"
#include "hannibal/transport/dds.hpp"

namespace hannibal::cluster {

// One logger per process: everything to <run_dir>/logs/<name>.log (flushed every second,
// and at once from info up: a killed process loses none of those lines), warnings and
// errors also to stderr. Registered as spdlog's default.
std::shared_ptr<spdlog::logger> make_process_logger(const std::string& name,
                                                    const std::filesystem::path& run_dir);

// Heartbeat and progress on the keyed, keep-last status topic.
class StatusPublisher {
 public:
  StatusPublisher(const transport::Participant& participant, std::uint8_t node);
  void publish(hannibal_msg_Health health, double sim_time) noexcept;
  hannibal_msg_Status& sample() noexcept { return sample_; }  // fill extra fields first

 private:
  transport::Topic<hannibal_msg_Status> topic_;
  transport::Writer<hannibal_msg_Status> writer_;
  hannibal_msg_Status sample_{};
};

}  // namespace hannibal::cluster
