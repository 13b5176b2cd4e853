#include "hannibal/transport/lockstep_server.hpp"

namespace hannibal::transport {

std::string controller_process(std::size_t node) {
  return node == 0 ? std::string("body") : "leg_" + std::string(scenario::kLegNames.at(node - 1));
}

bool Attendance::away_by_schedule(std::size_t node, double t) const {
  return scenario::is_away(windows_, controller_process(node), t);
}

Attendance::Roll Attendance::begin(double t) {
  Roll roll;
  for (std::size_t n = 0; n < kControllers; ++n) {
    const bool away = away_by_schedule(n, t);
    if (!away && was_away_[n]) {
      roll.rejoining.set(n);
      deadline_absent_.reset(n);
    }
    was_away_[n] = away;
    if (!away && !deadline_absent_[n]) roll.expected.set(n);
  }
  return roll;
}

std::uint64_t Attendance::settle(const NodeSet& arrived, const NodeSet& missing, std::uint32_t tick, double t) {
  std::uint64_t misses = 0;
  for (std::size_t n = 0; n < kControllers; ++n) {
    if (arrived[n]) deadline_absent_.reset(n);
    if (!missing[n]) continue;
    deadline_absent_.set(n);
    ++misses;
    spdlog::warn("tick {} (t={:.2f}): {} missed its deadline; declared absent", tick, t,
                 node_name(static_cast<std::uint8_t>(n)));
  }
  return misses;
}

WaitOutcome wait_for_barrier(WaitSet& waitset, const TickBarrier<kControllers>& barrier, const NodeSet& rejoining,
                             const BarrierWait& limits, const std::function<bool()>& stop,
                             const std::function<void()>& take, const std::function<void(const NodeSet&)>& resend) {
  using Clock = std::chrono::steady_clock;
  const auto started = Clock::now();
  auto last_resend = started;
  while (!barrier.complete()) {
    std::array<dds_attach_t, 16> fired{};
    waitset.wait(fired, DDS_MSECS(20));
    if (stop()) return WaitOutcome::stopped;
    take();
    if (barrier.complete()) break;
    const auto now = Clock::now();
    const NodeSet missing = barrier.missing();
    const bool only_rejoiners = (missing & ~rejoining).none();
    if (now - started > (only_rejoiners ? limits.rejoin_deadline : limits.deadline)) return WaitOutcome::timed_out;
    if (now - last_resend > limits.resend_every) {
      resend(missing);  // a rejoining node may have missed the first copy
      last_resend = now;
    }
  }
  return WaitOutcome::complete;
}

bool wait_for_start(WaitSet& waitset, Reader<hannibal_msg_RunControl>& control, const std::function<bool()>& stop,
                    const std::function<void(const hannibal_msg_RunControl&)>& on_control) {
  while (!stop()) {
    std::array<dds_attach_t, 16> fired{};
    waitset.wait(fired, DDS_MSECS(200));
    bool start = false;
    control.take([&](const hannibal_msg_RunControl& c, const dds_sample_info_t&) {
      on_control(c);
      start = start || c.kind == hannibal_msg_CONTROL_START;
    });
    if (start && !stop()) return true;
  }
  return false;
}

}  // namespace hannibal::transport
