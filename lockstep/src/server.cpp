#include "hannibal/lockstep/server.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <spdlog/spdlog.h>

#include "hannibal/scenario/parse.hpp"

namespace hannibal::lockstep {

namespace {
constexpr double kTimeEps = 1e-9;  // fault times are compared at tick times
using Clock = std::chrono::steady_clock;
}  // namespace

LockstepServer::LockstepServer(const scenario::Scenario& s, Stage& stage)
    : stage_(stage),
      mode_(s.mode),
      tick_s_(s.controller.tick_ms / 1000.0),
      realtime_factor_(s.lockstep.realtime_factor),
      total_ticks_(scenario::last_tick(s)),
      limits_{.deadline = std::chrono::milliseconds(std::llround(s.lockstep.deadline_ms))},
      attendance_(scenario::absence_windows(s)) {
  for (const scenario::Fault& f : s.faults) {
    if (stage_.owns(f)) scheduled_.push_back(f);  // the scenario keeps them sorted by time
  }
}

nlohmann::json injected_faults_json(std::span<const InjectedFault> faults) {
  nlohmann::json out = nlohmann::json::array();
  for (const InjectedFault& f : faults) {
    out.push_back({{"tick", f.tick},
                   {"t", f.fault.t},
                   {"fault", scenario::to_yaml(f.fault)},
                   {"applied", f.applied}});
  }
  return out;
}

void LockstepServer::add_fault(const scenario::Fault& fault) {
  if (!stage_.owns(fault)) return;
  spdlog::info("run-time {} fault for {} at t={:.3f} received", scenario::to_string(fault.action),
               fault.target, fault.t);
  runtime_.push_back(fault);
}

void LockstepServer::apply_due(std::uint32_t k, double t) {
  while (next_scheduled_ < scheduled_.size() && scheduled_[next_scheduled_].t <= t + kTimeEps) {
    const scenario::Fault& f = scheduled_[next_scheduled_++];
    const bool ok = stage_.apply(f);
    spdlog::info("t={:.3f}: {} fault on {} {}", t, scenario::to_string(f.action), f.target,
                 ok ? "applied" : "NOT applied");
  }
  for (auto it = runtime_.begin(); it != runtime_.end();) {
    if (it->t > t + kTimeEps) {
      ++it;
      continue;
    }
    const bool ok = stage_.apply(*it);
    spdlog::info("t={:.3f}: run-time {} fault on {} {}", t, scenario::to_string(it->action),
                 it->target, ok ? "applied" : "NOT applied");
    InjectedFault& record = injected_.emplace_back(InjectedFault{*it, k, ok});
    record.fault.t = t;
    it = runtime_.erase(it);
  }
}

namespace {
double epoch_seconds() noexcept {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

void LockstepServer::node_exited(const NodeExit& exit) {
  if (!model::is_node(exit.node)) return;
  Departure d{.node = exit.node,
              .tick = current_tick_,
              .t = 0.0,
              .how = "process exited: " + exit.detail,
              .waited_ms = 0.0,
              .wall_time = epoch_seconds(),
              .exit_wall_time = exit.wall_time};
  if (in_tick_) {
    if (barrier_.expected(exit.node) && !barrier_.has_arrived(exit.node)) {
      barrier_.excuse(exit.node);  // the barrier stops waiting for it now
      d.waited_ms = std::chrono::duration<double, std::milli>(Clock::now() - wait_started_).count();
    } else {
      ++d.tick;  // it answered this tick (or was not expected): absent from the next
    }
  }
  d.t = t_of(d.tick);
  attendance_.lose(exit.node);
  spdlog::warn("{} ({}) {}: absent from tick {} (t={:.2f}), detected after {:.1f} ms of waiting",
               model::node_name(exit.node), model::process_name(exit.node), d.how, d.tick, d.t,
               d.waited_ms);
  departures_.push_back(std::move(d));
}

Attendance::Roll LockstepServer::begin_tick(std::uint32_t k) {
  const double t = t_of(k);
  apply_due(k, t);
  const Attendance::Roll roll = attendance_.begin(t);
  barrier_.begin(k, roll.expected, roll.welcome);
  current_tick_ = k;
  in_tick_ = true;
  wait_started_ = Clock::now();
  stage_.begin_tick(k, t, roll.expected);
  return roll;
}

void LockstepServer::overlap_tick(std::uint32_t k) {
  stage_.overlap_tick(k, t_of(k), k >= total_ticks_);
}

void LockstepServer::end_tick(std::uint32_t k, const NodeSet& arrived, const NodeSet& missing,
                              bool realtime) {
  const double t = t_of(k);
  NodeSet present = arrived;
  if (realtime) {
    // Realtime has no barrier: a late node is late, not absent. Its last command holds and
    // it stays on the bus (frames to it are acknowledged, its own go out when they come), as
    // a slow processor on the real robot would. Only a node silent for the deadline is
    // declared absent, as in lockstep, and it is present again from the tick it answers.
    deadline_misses_ += missing.count();
    const auto now = Clock::now();
    NodeSet overdue;
    for (std::size_t n = 0; n < model::kNodeCount; ++n) {
      if (arrived[n]) last_answer_[n] = now;
      if (!missing[n]) continue;
      ++late_by_node_[n];
      if (now - last_answer_[n] >= limits_.deadline) overdue.set(n);
    }
    attendance_.settle(arrived, overdue, k, t);  // its misses are counted above
    for (std::size_t n = 0; n < model::kNodeCount; ++n) {
      if (!overdue[n]) continue;
      departures_.push_back(
          {.node = static_cast<model::NodeId>(n),
           .tick = k,
           .t = t,
           .how = "deadline",
           .waited_ms = std::chrono::duration<double, std::milli>(now - last_answer_[n]).count(),
           .wall_time = epoch_seconds()});
    }
    present = (missing & ~overdue) | arrived;
  } else {
    deadline_misses_ += attendance_.settle(arrived, missing, k, t);
    if (missing.any()) {
      const double waited =
          std::chrono::duration<double, std::milli>(Clock::now() - wait_started_).count();
      for (std::size_t n = 0; n < model::kNodeCount; ++n) {
        if (!missing[n]) continue;
        departures_.push_back({.node = static_cast<model::NodeId>(n),
                               .tick = k,
                               .t = t,
                               .how = "deadline",
                               .waited_ms = waited,
                               .wall_time = epoch_seconds()});
      }
    }
  }
  in_tick_ = false;
  current_tick_ = k + 1;
  stage_.end_tick(k, t, present, k >= total_ticks_);
}

bool LockstepServer::poll(ServerPort& port) {
  incoming_.clear();
  if (port.poll_control(incoming_)) stopped_ = true;
  for (const scenario::Fault& f : incoming_) add_fault(f);
  exits_.clear();
  port.take_exits(exits_);
  for (const NodeExit& e : exits_) node_exited(e);
  return stopped_;
}

LockstepServer::Wait LockstepServer::wait_for_barrier(ServerPort& port, std::uint32_t k,
                                                      const NodeSet& rejoining) {
  const auto started = Clock::now();
  wait_started_ = started;
  auto last_resend = started;
  port.receive(k, barrier_, false);
  while (!barrier_.complete()) {
    port.wait(std::chrono::milliseconds(20));
    if (poll(port)) return Wait::stopped;
    port.receive(k, barrier_, false);
    if (barrier_.complete()) break;
    const auto now = Clock::now();
    const NodeSet missing = barrier_.missing();
    const bool only_rejoiners = (missing & ~rejoining).none();
    if (now - started > (only_rejoiners ? limits_.rejoin_deadline : limits_.deadline))
      return Wait::timed_out;
    if (now - last_resend > limits_.resend_every) {
      port.send(k, missing);  // a rejoining node may have missed the first copy
      last_resend = now;
    }
  }
  return Wait::complete;
}

void LockstepServer::record_responses(const NodeSet& before,
                                      RealtimeClock::time_point sent) noexcept {
  const NodeSet now_arrived = barrier_.arrived() & ~before;
  if (now_arrived.none()) return;
  const auto response = RealtimeClock::now() - sent;
  for (std::size_t n = 0; n < model::kNodeCount; ++n) {
    if (now_arrived[n]) (*response_by_node_)[n].record(response);
  }
}

bool LockstepServer::run(ServerPort& port) {
  return mode_ == scenario::Mode::lockstep ? run_lockstep(port) : run_realtime(port);
}

bool LockstepServer::run_lockstep(ServerPort& port) {
  for (std::uint32_t k = 0; k <= total_ticks_; ++k) {
    if (poll(port)) return false;
    const Attendance::Roll roll = begin_tick(k);
    // The launcher restarts/resumes a node when our progress reaches the fault time; tell
    // it we are at tick k now, or it waits for a report that only comes after the barrier.
    if (roll.rejoining.any()) port.progress(k);
    // A node taken away gets nothing: what it is sent, it would act on after its return,
    // where the in-process mode (and the run without it) has nothing.
    port.send(k, roll.expected | roll.welcome);
    overlap_tick(k);
    if (wait_for_barrier(port, k, roll.rejoining) == Wait::stopped) return false;
    end_tick(k, barrier_.arrived(), barrier_.missing());
    if (k % stage_.progress_every() == 0) port.progress(k);
  }
  return true;
}

bool LockstepServer::run_realtime(ServerPort& port) {
  // Every deadline is an absolute offset from the run's one origin, and the waits are until
  // it: a late wake-up delays one tick, never the schedule.
  const auto origin = port.realtime_origin();
  const auto scheduled = [&](std::uint32_t k) {
    return origin + std::chrono::duration_cast<RealtimeClock::duration>(
                        std::chrono::duration<double>(t_of(k) / realtime_factor_));
  };
  origin_epoch_s_ = std::chrono::duration<double>(origin.time_since_epoch()).count();
  while (RealtimeClock::now() < origin) {
    port.wait_until(origin);
    if (poll(port)) return false;
  }
  // What the machine takes from the loop over the run, from here to the loop's end (or a
  // stop): the hypervisor's steal and this thread's preemptions.
  const std::optional<double> steal_at_start = host_steal_seconds();
  const std::uint64_t switches_at_start = thread_involuntary_switches();
  last_answer_.fill(Clock::now());  // the deadline counts from the start of the run
  const auto note_interference = [&] {
    const std::optional<double> steal = host_steal_seconds();
    interference_.steal_s =
        steal && steal_at_start ? std::optional<double>(*steal - *steal_at_start) : std::nullopt;
    interference_.involuntary_switches = thread_involuntary_switches() - switches_at_start;
  };
  const auto in_us = [](RealtimeClock::duration d) {
    return static_cast<std::uint32_t>(std::clamp<std::int64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(d).count(), 0, UINT32_MAX));
  };
  for (std::uint32_t k = 0; k <= total_ticks_; ++k) {
    const auto start_late = RealtimeClock::now() - scheduled(k);
    start_lateness_.record(start_late);
    if (poll(port)) {
      note_interference();
      return false;
    }
    const Attendance::Roll roll = begin_tick(k);
    const auto sent = RealtimeClock::now();
    port.send(k, roll.expected | roll.welcome);
    overlap_tick(k);
    const auto tick_end = scheduled(k + 1);
    // Inputs are taken once more after the deadline: a loop that woke late must not count
    // as late the commands that were waiting for it.
    for (;;) {
      const bool due = RealtimeClock::now() >= tick_end;
      const NodeSet before = barrier_.arrived();
      port.receive(k, barrier_, true);
      record_responses(before, sent);
      if (due) break;
      port.wait_until(tick_end);
      if (poll(port)) {
        note_interference();
        return false;
      }
    }
    const auto wake_late = RealtimeClock::now() - tick_end;
    wake_lateness_.record(wake_late);
    const NodeSet missing = barrier_.missing();
    if (missing.any()) {
      late_ticks_.record({.tick = k,
                          .late_nodes = static_cast<std::uint32_t>(missing.to_ulong()),
                          .start_us = in_us(start_late),
                          .wake_us = in_us(wake_late)});
    }
    end_tick(k, barrier_.arrived(), missing, true);
    if (k % stage_.progress_every() == 0) port.progress(k);
  }
  note_interference();
  return true;
}

}  // namespace hannibal::lockstep
