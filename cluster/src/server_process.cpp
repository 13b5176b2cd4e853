#include "hannibal/cluster/server_process.hpp"

#include <array>
#include <cmath>
#include <type_traits>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/control.hpp"
#include "hannibal/transport/process.hpp"

namespace hannibal::cluster {

namespace {
constexpr dds_attach_t kWake = 1;
using Clock = std::chrono::steady_clock;
using lockstep::RealtimeClock;

// START's fvalue: the wall time of tick 0 (seconds since the epoch). A value from another
// participant is trusted only if it is within a minute of now.
RealtimeClock::time_point realtime_origin_of(const hannibal_msg_RunControl& start) noexcept {
  const RealtimeClock::time_point now = RealtimeClock::now();
  const double now_s = std::chrono::duration<double>(now.time_since_epoch()).count();
  if (!std::isfinite(start.fvalue) || std::abs(start.fvalue - now_s) > 60.0) {
    spdlog::warn("START carries no usable realtime origin ({}); ticking from now", start.fvalue);
    return now;
  }
  if (start.fvalue < now_s)
    spdlog::warn("START came {:.1f} ms after the realtime origin: the first ticks are late",
                 (now_s - start.fvalue) * 1e3);
  return RealtimeClock::time_point(std::chrono::duration_cast<RealtimeClock::duration>(
      std::chrono::duration<double>(start.fvalue)));
}
}  // namespace

ServerProcess::ServerProcess(std::uint32_t domain, std::uint8_t node,
                             transport::ShutdownSignal& shutdown)
    : shutdown_(shutdown),
      participant_(domain),
      control_topic_(participant_, topics::control(), transport::qos::control()),
      control_reader_(participant_, control_topic_, transport::qos::control()),
      status_(participant_, node),
      stop_(participant_),
      waitset_(participant_) {
  waitset_.attach(control_reader_.condition(), kWake);
  shutdown_.attach(stop_.handle());
  waitset_.attach(stop_.handle(), kWake);
}

void ServerProcess::attach(dds_entity_t condition) {
  waitset_.attach(condition, kWake);
}

bool ServerProcess::wait_for_peers(std::vector<transport::MatchTarget> peers) {
  peers.push_back(transport::match_target(control_reader_));
  const transport::MatchWait result =
      transport::wait_for_matches(participant_, peers, std::chrono::seconds(30), stop_.handle());
  if (result == transport::MatchWait::timed_out) spdlog::error("discovery timed out");
  return result == transport::MatchWait::matched;
}

void ServerProcess::wait(std::chrono::microseconds timeout) noexcept {
  std::array<dds_attach_t, 16> fired{};
  const dds_return_t rc =
      waitset_.wait(fired, DDS_USECS(std::max<std::int64_t>(timeout.count(), 0)));
  if (rc < 0) spdlog::error("waitset: {}", transport::dds_error_text(rc));
}

void ServerProcess::wait_until(lockstep::RealtimeClock::time_point deadline) noexcept {
  // RealtimeClock is the system clock, whose epoch is dds_time()'s: no conversion.
  static_assert(std::is_same_v<lockstep::RealtimeClock, std::chrono::system_clock>);
  std::array<dds_attach_t, 16> fired{};
  const dds_return_t rc = waitset_.wait_until(
      fired,
      std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.time_since_epoch()).count());
  if (rc < 0) spdlog::error("waitset: {}", transport::dds_error_text(rc));
}

bool ServerProcess::poll_control(std::vector<scenario::Fault>& runtime_faults) {
  control_reader_.take([&](const hannibal_msg_RunControl& c, const dds_sample_info_t&) {
    if (c.kind == hannibal_msg_CONTROL_STOP) stopped_ = true;
    if (c.kind == hannibal_msg_CONTROL_START) {
      started_ = true;
      origin_ = realtime_origin_of(c);
    }
    if (auto f = physics_fault(c)) runtime_faults.push_back(*f);
    if (auto f = bus_fault(c)) runtime_faults.push_back(*f);
    if (auto e = node_exit(c)) exits_.push_back(std::move(*e));
  });
  return stopped_ || shutdown_.requested();
}

void ServerProcess::take_exits(std::vector<lockstep::NodeExit>& exits) {
  exits.insert(exits.end(), std::make_move_iterator(exits_.begin()),
               std::make_move_iterator(exits_.end()));
  exits_.clear();
}

bool ServerProcess::wait_for_start(lockstep::LockstepServer& server) {
  std::vector<scenario::Fault> faults;
  while (true) {
    faults.clear();
    const bool stop = poll_control(faults);
    for (const scenario::Fault& f : faults) server.add_fault(f);
    if (stop) return false;
    if (started_) return true;
    wait(std::chrono::milliseconds(200));
  }
}

void ServerProcess::hold_until_stop(std::chrono::milliseconds limit,
                                    const std::function<void()>& drain) {
  const auto until = Clock::now() + limit;
  std::vector<scenario::Fault> ignored;
  while (!poll_control(ignored) && Clock::now() < until) {
    wait(std::chrono::milliseconds(100));
    drain();
  }
}

}  // namespace hannibal::cluster
