// The DDS side of a tick-loop server process (physics, bus): the participant, the control
// and status topics, a stop guard that signals trigger, and the waitset the loop blocks
// on. It implements the parts of lockstep::ServerPort that do not depend on the stage;
// the process adds its readers and writers and implements send() and receive().
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include "hannibal/cluster/process.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/signals.hpp"

namespace hannibal::cluster {

class ServerProcess : public lockstep::ServerPort {
 public:
  // `node` is the status topic key: hannibal_msg_NODE_PHYSICS or hannibal_msg_NODE_BUS.
  ServerProcess(std::uint32_t domain, std::uint8_t node, transport::ShutdownSignal& shutdown);

  transport::Participant& participant() noexcept { return participant_; }
  StatusPublisher& status() noexcept { return status_; }
  // Wakes the waitset when `condition` (a reader's) triggers.
  void attach(dds_entity_t condition);

  // Blocks until every one of `peers` and the launcher's control writer is matched (30 s);
  // false on a timeout or a signal.
  bool wait_for_peers(std::vector<transport::MatchTarget> peers);
  // Blocks until START (true) or STOP/a signal (false); run-time faults that come before
  // START go to the server.
  bool wait_for_start(lockstep::LockstepServer& server);
  // After the run: keeps the participant (so late samples do not block the nodes) until
  // STOP, a signal or `limit`, calling `drain` on every wake-up.
  void hold_until_stop(std::chrono::milliseconds limit, const std::function<void()>& drain);
  bool interrupted() const noexcept { return shutdown_.requested(); }

  void wait(std::chrono::microseconds timeout) noexcept override;
  void wait_until(lockstep::RealtimeClock::time_point deadline) noexcept override;
  // START's origin if it carried a valid one, else the time START arrived.
  lockstep::RealtimeClock::time_point realtime_origin() const noexcept override { return origin_; }
  bool poll_control(std::vector<scenario::Fault>& runtime_faults) override;
  void take_exits(std::vector<lockstep::NodeExit>& exits) override;

 private:
  transport::ShutdownSignal& shutdown_;
  transport::Participant participant_;
  transport::Topic<hannibal_msg_RunControl> control_topic_;
  transport::Reader<hannibal_msg_RunControl> control_reader_;
  StatusPublisher status_;
  transport::GuardCondition stop_;
  transport::WaitSet waitset_;
  std::vector<lockstep::NodeExit> exits_;  // received, not yet taken
  bool stopped_ = false;
  bool started_ = false;
  lockstep::RealtimeClock::time_point origin_;
};

}  // namespace hannibal::cluster
