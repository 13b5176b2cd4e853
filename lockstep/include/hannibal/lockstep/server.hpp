// The one tick loop of the cluster (docs/architecture.md, "One tick"). Physics and the bus
// are *stages* of it; the loop owns the rest: the faults due at each tick, attendance, the
// barrier (lockstep) or the wall-clock pacing (realtime), resends and deadlines, progress.
// The processes run it over DDS (cluster/server_process.hpp); the in-process mode calls
// the same begin_tick/end_tick and hands the inputs to the stages itself.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hannibal/lockstep/attendance.hpp"
#include "hannibal/lockstep/lateness.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::lockstep {

// What advances with the tick: physics (the world) or the bus (the I²C model).
class Stage {
 public:
  Stage() = default;
  Stage(const Stage&) = delete;
  Stage& operator=(const Stage&) = delete;
  virtual ~Stage() = default;
  // The faults this stage applies (physics: sensor and joint; the bus: bus, partition, heal).
  virtual bool owns(const scenario::Fault& fault) const noexcept = 0;
  // Returns false if the fault does not apply (logged by the loop).
  virtual bool apply(const scenario::Fault& fault) noexcept = 0;
  // Start of tick k, after the faults due at t(k): `expected` will be waited for; the
  // stage prepares its outputs of tick k (sensor frames, delivery batches).
  virtual void begin_tick(std::uint32_t k, double t, const NodeSet& expected) noexcept = 0;
  // Work of tick k that needs no input of tick k, done after the outputs are sent and
  // while the nodes compute (physics with an actuation delay steps here). Default: none.
  virtual void overlap_tick(std::uint32_t /*k*/, double /*t*/, bool /*last*/) noexcept {}
  // End of tick k; `present` answered. Physics records tick k and steps to t(k+1) (not
  // after the last tick); the bus runs its model to t(k+1).
  virtual void end_tick(std::uint32_t k, double t, const NodeSet& present, bool last) noexcept = 0;
  // Progress is reported every this many ticks.
  virtual std::uint32_t progress_every() const noexcept = 0;
};

// The longest wall time a stage keeps finished rows of its run files (telemetry.csv,
// bus.csv) before writing them out, so that a reader of the growing files (the live viewer)
// is at most this far behind, in realtime runs too. The bytes do not depend on it.
inline constexpr std::chrono::milliseconds kRunFileFlushInterval{250};

// The clock of the realtime schedule: the one Cyclone's absolute waitset deadlines are
// on (dds_time(), CLOCK_REALTIME), so a deadline reaches the waitset unconverted.
using RealtimeClock = std::chrono::system_clock;

// The launcher saw a controller's process end without the scenario ending it
// (CONTROL_NODE_EXITED on the control topic).
struct NodeExit {
  model::NodeId node = 0;
  std::string detail;      // "killed by signal 9", "exited with code 1"
  double wall_time = 0.0;  // when the launcher reaped it, seconds since the epoch
};

// How a server reaches its seven nodes (DDS in the cluster).
class ServerPort {
 public:
  ServerPort() = default;
  ServerPort(const ServerPort&) = delete;
  ServerPort& operator=(const ServerPort&) = delete;
  virtual ~ServerPort() = default;
  // Sends the stage's outputs of tick k to the nodes in `to` (again when they are late).
  virtual void send(std::uint32_t k, const NodeSet& to) noexcept = 0;
  // Takes the waiting inputs. Those that count for tick k (lockstep: of tick k; realtime:
  // of tick k or before) from an expected node that has not arrived go to the stage, and
  // the node arrives at the barrier.
  virtual void receive(std::uint32_t k, TickBarrier& barrier, bool realtime) noexcept = 0;
  // Blocks until an input or a control sample may have arrived, or `timeout` passes.
  virtual void wait(std::chrono::microseconds timeout) noexcept = 0;
  // The same until an absolute time (realtime pacing: no error accumulates over waits).
  virtual void wait_until(RealtimeClock::time_point deadline) noexcept = 0;
  // Takes control samples: appends run-time faults; true once STOP or a signal came.
  virtual bool poll_control(std::vector<scenario::Fault>& runtime_faults) = 0;
  // Takes the process exits that poll_control received (default: none arrive).
  virtual void take_exits(std::vector<NodeExit>& /*exits*/) {}
  // Reports that tick k has been reached (the launcher applies process faults by it).
  virtual void progress(std::uint32_t k) noexcept = 0;
  // Realtime: the wall time of tick 0, one for every server of the run so that physics and
  // the bus tick together (the cluster's START carries it).
  virtual RealtimeClock::time_point realtime_origin() const noexcept = 0;
};

struct ServerLimits {
  std::chrono::milliseconds deadline{2000};          // for nodes that were here last tick
  std::chrono::milliseconds rejoin_deadline{30000};  // when only rejoining nodes are missing
  std::chrono::milliseconds resend_every{100};       // re-send the tick's outputs to the missing
};

// A run-time fault (`hannibal inject`) as a stage applied it, t set to the tick it took
// effect at: as a scenario fault it replays the run (the launcher writes it into the run's
// scenario.yaml).
struct InjectedFault {
  scenario::Fault fault;
  std::uint32_t tick = 0;
  bool applied = false;  // the stage accepted it
};
// For the stage's statistics file: [{tick, t, fault (its scenario entry), applied}].
nlohmann::json injected_faults_json(std::span<const InjectedFault> faults);

class LockstepServer {
 public:
  LockstepServer(const scenario::Scenario& s, Stage& stage);

  std::uint32_t total_ticks() const noexcept { return total_ticks_; }
  double t_of(std::uint32_t k) const noexcept { return static_cast<double>(k) * tick_s_; }
  std::uint64_t deadline_misses() const noexcept { return deadline_misses_; }
  // Every controller that left unannounced (deadline or process exit), in order.
  const std::vector<Departure>& departures() const noexcept { return departures_; }
  // Realtime: how late each tick started against its scheduled wall time, and how late the
  // loop woke for each tick's deadline.
  TickLateness lateness() const noexcept {
    TickLateness l{.start = start_lateness_.summary(),
                   .wake = wake_lateness_.summary(),
                   .late_by_node = late_by_node_,
                   .late_ticks = late_ticks_.kept(),
                   .late_ticks_total = late_ticks_.total(),
                   .origin_epoch_s = origin_epoch_s_,
                   .interference = interference_};
    for (std::size_t n = 0; n < model::kNodeCount; ++n)
      l.response_by_node[n] = (*response_by_node_)[n].summary();
    return l;
  }

  // The two halves of tick k, for a caller that hands the stage its inputs itself (the
  // in-process mode): the faults due, attendance and the stage's begin; the stage's work
  // that overlaps the nodes; then, with who answered, attendance settles and the stage
  // ends the tick.
  Attendance::Roll begin_tick(std::uint32_t k);
  // Between the two halves, once the outputs of tick k are out (Stage::overlap_tick).
  void overlap_tick(std::uint32_t k);
  void end_tick(std::uint32_t k, const NodeSet& arrived, const NodeSet& missing,
                bool realtime = false);

  // A fault that arrived at run time (`hannibal inject`); applied at its time t.
  void add_fault(const scenario::Fault& fault);
  // The run-time faults this stage applied, in order (InjectedFault).
  const std::vector<InjectedFault>& injected_faults() const noexcept { return injected_; }
  // A controller's process ended: absent from now on (from the tick being waited for, if
  // it has not answered it yet), recorded as a departure.
  void node_exited(const NodeExit& exit);

  // The whole run over `port`, in the scenario's mode. False if stopped before the end.
  bool run(ServerPort& port);

 private:
  enum class Wait { complete, timed_out, stopped };
  bool run_lockstep(ServerPort& port);
  bool run_realtime(ServerPort& port);
  Wait wait_for_barrier(ServerPort& port, std::uint32_t k, const NodeSet& rejoining);
  bool poll(ServerPort& port);
  void apply_due(std::uint32_t k, double t);
  // Realtime: the inputs that arrived in the last receive, timed from the tick's send.
  void record_responses(const NodeSet& before, RealtimeClock::time_point sent) noexcept;

  Stage& stage_;
  scenario::Mode mode_;
  double tick_s_;
  double realtime_factor_;
  std::uint32_t total_ticks_;
  ServerLimits limits_;
  Attendance attendance_;
  TickBarrier barrier_;
  std::vector<scenario::Fault> scheduled_;  // the scenario's faults of this stage, by time
  std::size_t next_scheduled_ = 0;
  std::vector<scenario::Fault> runtime_;
  std::vector<InjectedFault> injected_;
  std::vector<scenario::Fault> incoming_;
  std::vector<NodeExit> exits_;
  std::vector<Departure> departures_;
  std::uint32_t current_tick_ = 0;  // the tick begun last, or the next one between ticks
  bool in_tick_ = false;            // between begin_tick and end_tick
  std::chrono::steady_clock::time_point wait_started_;  // of the current tick's barrier
  std::uint64_t deadline_misses_ = 0;
  std::array<std::uint64_t, model::kNodeCount> late_by_node_{};  // realtime
  // Realtime: when each node last answered (a node silent for the deadline is absent).
  std::array<std::chrono::steady_clock::time_point, model::kNodeCount> last_answer_{};
  LatenessStats start_lateness_;
  LatenessStats wake_lateness_;
  LateTickLog late_ticks_;
  double origin_epoch_s_ = 0.0;
  HostInterference interference_;
  // 96 KiB each: on the heap, allocated once.
  std::unique_ptr<std::array<LatenessStats, model::kNodeCount>> response_by_node_ =
      std::make_unique<std::array<LatenessStats, model::kNodeCount>>();
  bool stopped_ = false;
};

}  // namespace hannibal::lockstep
