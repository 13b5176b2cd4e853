// What every cluster process shares: its logger, its status heartbeat, discovery waits
// and the lockstep barrier bookkeeping.
#pragma once

#include <spdlog/logger.h>

#include <bitset>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/types.hpp"

namespace hannibal::transport {

// One logger per process: everything to <run_dir>/logs/<name>.log (flushed every second
// and on warnings), warnings and errors also to stderr. Registered as spdlog's default.
std::shared_ptr<spdlog::logger> make_process_logger(const std::string& name, const std::filesystem::path& run_dir);

// Polls `ready` until it holds or `timeout` passes (discovery is not on the tick path).
bool wait_until(const std::function<bool()>& ready, std::chrono::milliseconds timeout,
                const std::function<bool()>& abort = [] { return false; });

// Heartbeat and progress on the keyed, keep-last status topic.
class StatusPublisher {
 public:
  StatusPublisher(const Participant& participant, std::uint8_t node);
  void publish(hannibal_msg_Health health, std::uint32_t tick, double sim_time) noexcept;
  hannibal_msg_Status& sample() noexcept { return sample_; }  // fill extra fields first

 private:
  Topic<hannibal_msg_Status> topic_;
  Writer<hannibal_msg_Status> writer_;
  hannibal_msg_Status sample_{};
};

// The lockstep barrier of one stream: which of the N parties have delivered their sample
// for the current tick, and which are expected to.
template <std::size_t N>
class TickBarrier {
 public:
  void begin(std::uint32_t tick, std::bitset<N> expected) noexcept {
    tick_ = tick;
    expected_ = expected;
    arrived_.reset();
  }
  // Records a sample; returns false when it is not for the current tick.
  bool arrive(std::size_t party, std::uint32_t tick) noexcept {
    if (tick != tick_ || party >= N) return false;
    arrived_.set(party);
    return true;
  }
  bool expected(std::size_t party) const noexcept { return party < N && expected_[party]; }
  bool complete() const noexcept { return (expected_ & ~arrived_).none(); }
  std::bitset<N> missing() const noexcept { return expected_ & ~arrived_; }
  std::bitset<N> arrived() const noexcept { return arrived_; }
  std::uint32_t tick() const noexcept { return tick_; }

 private:
  std::uint32_t tick_ = 0;
  std::bitset<N> expected_;
  std::bitset<N> arrived_;
};

}  // namespace hannibal::transport
