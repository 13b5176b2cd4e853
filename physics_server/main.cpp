// physics_server: the world of the cluster. Owns sim time: per tick k it publishes one
// sensor frame per node, waits for the seven commands of tick k (lockstep) or for the wall
// clock (realtime), records the telemetry row of tick k, applies the commands and steps.
#include <spdlog/spdlog.h>

#include <array>
#include <bitset>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/physics_server/telemetry_csv.hpp"
#include "hannibal/physics_server/world.hpp"
#include "hannibal/scenario/parse.hpp"
#include "hannibal/transport/control.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/lockstep_server.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/process_main.hpp"
#include "hannibal/transport/signals.hpp"
#include "hannibal/transport/types.hpp"

namespace {

namespace tp = hannibal::transport;
namespace sc = hannibal::scenario;
namespace ph = hannibal::physics;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kNodes = tp::kControllers;  // IDL node ids: 0 body, 1..6 legs

// IDL node id <-> physics node index (legs 0..5, body 6).
int physics_index(std::size_t node) { return node == 0 ? ph::kBodyNode : static_cast<int>(node) - 1; }

class PhysicsServer {
 public:
  PhysicsServer(const sc::Scenario& s, std::uint32_t domain, std::filesystem::path run_dir, tp::ShutdownSignal& sig)
      : scenario_(s),
        run_dir_(std::move(run_dir)),
        shutdown_(sig),
        world_(hannibal::model::kHannibal, s.physics, s.terrain, s.seed),
        attendance_(sc::absence_windows(s)),
        participant_(domain),
        control_topic_(participant_, tp::topics::control(), tp::qos::control()),
        control_reader_(participant_, control_topic_, tp::qos::control()),
        status_(participant_, hannibal_msg_NODE_PHYSICS),
        stop_(participant_),
        waitset_(participant_) {
    tick_s_ = s.controller.tick_ms / 1000.0;
    total_ticks_ = static_cast<std::uint32_t>(std::llround(s.duration_s / tick_s_));
    for (std::size_t leg = 0; leg < 6; ++leg) {
      const auto node = static_cast<std::uint8_t>(leg + 1);
      leg_sensor_topics_[leg] = std::make_unique<tp::Topic<hannibal_msg_LegSensorFrame>>(
          participant_, tp::topics::leg_sensors(node), tp::qos::lockstep());
      leg_sensor_writers_[leg] = std::make_unique<tp::Writer<hannibal_msg_LegSensorFrame>>(
          participant_, *leg_sensor_topics_[leg], tp::qos::lockstep());
      leg_command_topics_[leg] = std::make_unique<tp::Topic<hannibal_msg_LegCommand>>(
          participant_, tp::topics::leg_command(node), tp::qos::lockstep());
      leg_command_readers_[leg] = std::make_unique<tp::Reader<hannibal_msg_LegCommand>>(
          participant_, *leg_command_topics_[leg], tp::qos::lockstep());
      waitset_.attach(leg_command_readers_[leg]->condition(), static_cast<dds_attach_t>(node));
    }
    body_sensor_topic_ = std::make_unique<tp::Topic<hannibal_msg_BodySensorFrame>>(
        participant_, tp::topics::body_sensors(), tp::qos::lockstep());
    body_sensor_writer_ = std::make_unique<tp::Writer<hannibal_msg_BodySensorFrame>>(participant_, *body_sensor_topic_,
                                                                                      tp::qos::lockstep());
    body_command_topic_ = std::make_unique<tp::Topic<hannibal_msg_BodyCommand>>(
        participant_, tp::topics::body_command(), tp::qos::lockstep());
    body_command_reader_ = std::make_unique<tp::Reader<hannibal_msg_BodyCommand>>(participant_, *body_command_topic_,
                                                                                   tp::qos::lockstep());
    waitset_.attach(body_command_reader_->condition(), 0);
    waitset_.attach(control_reader_.condition(), 100);
    shutdown_.attach(stop_.handle());
    waitset_.attach(stop_.handle(), 101);
    for (auto& c : clock_) c = 0;
  }

  int run() {
    const bool matched = tp::wait_until(
        [&] {
          for (std::size_t leg = 0; leg < 6; ++leg) {
            if (leg_sensor_writers_[leg]->matched_readers() == 0 || leg_command_readers_[leg]->matched_writers() == 0) {
              return false;
            }
          }
          return body_sensor_writer_->matched_readers() > 0 && body_command_reader_->matched_writers() > 0 &&
                 control_reader_.matched_writers() > 0;
        },
        std::chrono::seconds(30), [&] { return shutdown_.requested(); });
    if (!matched) {
      spdlog::error("discovery timed out");
      return shutdown_.requested() ? 0 : 1;
    }
    open_telemetry();
    status_.publish(hannibal_msg_HEALTH_READY, 0, 0.0);
    spdlog::info("ready: {} ticks of {} ms, {} physics steps per tick, mode {}", total_ticks_, scenario_.controller.tick_ms,
                 world_.substeps_per_tick(tick_s_), sc::to_string(scenario_.mode));
    if (!wait_for_start()) return finish(false);
    const auto wall_start = Clock::now();
    const bool ok = scenario_.mode == sc::Mode::lockstep ? run_lockstep() : run_realtime(wall_start);
    wall_s_ = std::chrono::duration<double>(Clock::now() - wall_start).count();
    return finish(ok);
  }

 private:
  bool wait_for_start() {
    return tp::wait_for_start(
        waitset_, control_reader_, [&] { return shutdown_.requested() || stopped_; },
        [&](const hannibal_msg_RunControl& c) { on_control(c); });
  }

  void poll_control() {
    control_reader_.take([&](const hannibal_msg_RunControl& c, const dds_sample_info_t&) { on_control(c); });
  }

  // STOP, and run-time sensor/joint faults (`hannibal inject`), applied at their sim time.
  void on_control(const hannibal_msg_RunControl& c) {
    if (c.kind == hannibal_msg_CONTROL_STOP) stopped_ = true;
    if (auto f = tp::physics_fault(c)) {
      spdlog::info("run-time {} fault for {} at t={:.3f} received", sc::to_string(f->action), f->target, f->t);
      runtime_faults_.push_back(*f);
    }
  }

  double t_of(std::uint32_t k) const { return static_cast<double>(k) * tick_s_; }

  void apply_scheduled_faults(double t) {
    for (auto it = runtime_faults_.begin(); it != runtime_faults_.end();) {
      if (it->t > t + 1e-9) {
        ++it;
        continue;
      }
      const bool ok = world_.apply_fault(*it);
      spdlog::info("t={:.3f}: run-time {} fault on {} {}", t, sc::to_string(it->action), it->target,
                   ok ? "applied" : "NOT applied");
      it = runtime_faults_.erase(it);
    }
    while (next_fault_ < scenario_.faults.size() && scenario_.faults[next_fault_].t <= t + 1e-9) {
      const sc::Fault& f = scenario_.faults[next_fault_++];
      if (f.action == sc::FaultAction::sensor || f.action == sc::FaultAction::joint) {
        const bool ok = world_.apply_fault(f);
        spdlog::info("t={:.3f}: {} fault on {} {}", t, sc::to_string(f.action), f.target, ok ? "applied" : "NOT applied");
      }
    }
  }

  void publish_sensors(std::uint32_t k, std::bitset<kNodes> to) {
    const double t = t_of(k);
    for (std::size_t leg = 0; leg < 6; ++leg) {
      if (!to[leg + 1]) continue;
      const ph::LegSensors s = world_.leg_sensors(static_cast<int>(leg));
      hannibal_msg_LegSensorFrame f{};
      f.node = static_cast<std::uint8_t>(leg + 1);
      f.tick = k;
      f.sim_time = t;
      for (std::size_t j = 0; j < 3; ++j) {
        f.joint_angle[j] = s.angle[j];
        f.joint_velocity[j] = s.velocity[j];
      }
      f.load_vertical = s.load;
      f.force_horizontal = s.horizontal_force;
      f.ankle = s.ankle;
      f.valid = true;
      leg_sensor_writers_[leg]->write(f);
    }
    if (to[0]) {
      const ph::BodySensors b = world_.body_sensors();
      hannibal_msg_BodySensorFrame f{};
      f.tick = k;
      f.sim_time = t;
      f.pitch = b.pitch;
      f.roll = b.roll;
      f.spine_angle = b.spine;
      body_sensor_writer_->write(f);
    }
  }

  // Takes every command sample; those of tick k are applied and mark their node arrived.
  void take_commands(std::uint32_t k, tp::TickBarrier<kNodes>& barrier, bool realtime) {
    for (std::size_t leg = 0; leg < 6; ++leg) {
      leg_command_readers_[leg]->take([&](const hannibal_msg_LegCommand& c, const dds_sample_info_t&) {
        if (c.tick != k && !(realtime && c.tick <= k)) return;
        // A node the scenario has taken away does not act, even if its last sample
        // arrives after the kill (so a fault run is the same whatever the timing).
        if (!barrier.expected(leg + 1)) return;
        barrier.arrive(leg + 1, k);
        ph::LegCommand cmd;
        for (std::size_t j = 0; j < 3; ++j) {
          cmd.target[j] = c.target[j];
          cmd.max_velocity[j] = c.max_velocity[j];
          cmd.max_force[j] = c.max_force[j];
        }
        const ph::CommandStatus st = world_.set_leg_command(static_cast<int>(leg), cmd);
        if (st != ph::CommandStatus::accepted && rejected_logged_++ < 20) {
          spdlog::warn("tick {}: leg {} command rejected: {}", k, sc::kLegNames[leg], ph::to_string(st));
        }
        clock_[leg] = c.clock;
        recovery_[leg] = c.recovery;
      });
    }
    body_command_reader_->take([&](const hannibal_msg_BodyCommand& c, const dds_sample_info_t&) {
      if (c.tick != k && !(realtime && c.tick <= k)) return;
      if (!barrier.expected(0)) return;
      barrier.arrive(0, k);
      ph::BodyCommand cmd;
      cmd.spine_target = c.spine_target;
      cmd.max_velocity = c.spine_max_velocity;
      cmd.max_force = c.spine_max_force;
      const ph::CommandStatus st = world_.set_body_command(cmd);
      if (st != ph::CommandStatus::accepted && rejected_logged_++ < 20) {
        spdlog::warn("tick {}: body command rejected: {}", k, ph::to_string(st));
      }
      stages_ = c.stages_per_period;
    });
  }

  bool run_lockstep() {
    const tp::BarrierWait limits{.deadline = std::chrono::milliseconds(std::llround(scenario_.lockstep.deadline_ms))};
    for (std::uint32_t k = 0;; ++k) {
      const double t = t_of(k);
      apply_scheduled_faults(t);
      const tp::Attendance::Roll roll = attendance_.begin(t);
      // The launcher restarts/resumes a node when our status reaches the fault time; tell it
      // we are at tick k now, or it waits for a status that only comes after the barrier.
      if (roll.rejoining.any()) publish_status(k, hannibal_msg_HEALTH_RUNNING);
      tp::TickBarrier<kNodes> barrier;
      barrier.begin(k, roll.expected);
      publish_sensors(k, std::bitset<kNodes>().set());
      const tp::WaitOutcome outcome = tp::wait_for_barrier(
          waitset_, barrier, roll.rejoining, limits,
          [&] {
            poll_control();
            return shutdown_.requested() || stopped_;
          },
          [&] { take_commands(k, barrier, false); }, [&](const tp::NodeSet& missing) { publish_sensors(k, missing); });
      if (outcome == tp::WaitOutcome::stopped) return false;
      deadline_misses_ += attendance_.settle(barrier.arrived(), barrier.missing(), k, t);
      present_ = barrier.arrived();
      for (std::size_t n = 0; n < kNodes; ++n) world_.set_node_absent(physics_index(n), !present_[n]);
      write_telemetry(k);
      if (k % 10 == 0) publish_status(k, hannibal_msg_HEALTH_RUNNING);
      if (k >= total_ticks_) return true;
      world_.step_tick(tick_s_);
    }
  }

  bool run_realtime(Clock::time_point wall_start) {
    const double factor = scenario_.lockstep.realtime_factor;
    for (std::uint32_t k = 0;; ++k) {
      const double t = t_of(k);
      apply_scheduled_faults(t);
      publish_sensors(k, std::bitset<kNodes>().set());
      tp::TickBarrier<kNodes> barrier;
      std::bitset<kNodes> expected;
      for (std::size_t n = 0; n < kNodes; ++n) {
        if (!attendance_.away_by_schedule(n, t)) expected.set(n);
      }
      barrier.begin(k, expected);
      const auto tick_end = wall_start + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(t_of(k + 1) / factor));
      while (Clock::now() < tick_end) {
        std::array<dds_attach_t, 16> fired{};
        const auto left = std::chrono::duration_cast<std::chrono::microseconds>(tick_end - Clock::now()).count();
        waitset_.wait(fired, DDS_USECS(std::max<std::int64_t>(left, 0)));
        if (shutdown_.requested()) return false;
        poll_control();
        if (stopped_) return false;
        take_commands(k, barrier, true);
      }
      deadline_misses_ += barrier.missing().count();
      present_ = barrier.arrived();
      write_telemetry(k);
      if (k % 10 == 0) publish_status(k, hannibal_msg_HEALTH_RUNNING);
      if (k >= total_ticks_) return true;
      world_.step_tick(tick_s_);
    }
  }

  void open_telemetry() { telemetry_ = std::make_unique<ph::TelemetryCsv>(run_dir_ / "telemetry.csv"); }

  void write_telemetry(std::uint32_t k) {
    const ph::Telemetry tel = world_.telemetry();
    ph::ControllerState c;
    c.clock = clock_;
    c.recovery = recovery_;
    c.stages = stages_;
    c.present_mask = static_cast<unsigned>(present_.to_ulong());
    telemetry_->write(t_of(k), tel, c);
    last_distance_ = tel.x;
  }

  void publish_status(std::uint32_t k, hannibal_msg_Health health) {
    status_.sample().distance_m = last_distance_;
    status_.sample().deadline_misses = static_cast<std::uint32_t>(deadline_misses_);
    status_.sample().rejected_samples = static_cast<std::uint32_t>(world_.rejected_commands());
    status_.publish(health, k, t_of(k));
  }

  int finish(bool complete) {
    telemetry_.reset();
    nlohmann::json stats = {{"complete", complete},
                            {"ticks", world_.ticks()},
                            {"physics_steps", world_.physics_steps()},
                            {"sim_time_s", world_.sim_time()},
                            {"wall_time_s", wall_s_},
                            {"deadline_misses", deadline_misses_},
                            {"rejected_commands", world_.rejected_commands()}};
    std::ofstream(run_dir_ / "physics_stats.json") << stats.dump(2) << "\n";
    const std::uint32_t k = static_cast<std::uint32_t>(world_.ticks());
    publish_status(k, complete ? hannibal_msg_HEALTH_DONE : hannibal_msg_HEALTH_FAILED);
    spdlog::info("{} at t={:.2f} s after {:.2f} s wall; {} deadline misses, {} rejected commands",
                 complete ? "done" : "stopped", world_.sim_time(), wall_s_, deadline_misses_,
                 world_.rejected_commands());
    // Hold the participant until the launcher has seen DONE and says STOP (bounded).
    const auto until = Clock::now() + std::chrono::seconds(5);
    while (complete && !stopped_ && !shutdown_.requested() && Clock::now() < until) {
      std::array<dds_attach_t, 16> fired{};
      waitset_.wait(fired, DDS_MSECS(100));
      poll_control();
      for (auto& r : leg_command_readers_) r->take([](const hannibal_msg_LegCommand&, const dds_sample_info_t&) {});
      body_command_reader_->take([](const hannibal_msg_BodyCommand&, const dds_sample_info_t&) {});
    }
    return 0;
  }

  const sc::Scenario& scenario_;
  std::filesystem::path run_dir_;
  tp::ShutdownSignal& shutdown_;
  ph::World world_;
  tp::Attendance attendance_;
  tp::Participant participant_;
  tp::Topic<hannibal_msg_RunControl> control_topic_;
  tp::Reader<hannibal_msg_RunControl> control_reader_;
  tp::StatusPublisher status_;
  tp::GuardCondition stop_;
  tp::WaitSet waitset_;
  std::array<std::unique_ptr<tp::Topic<hannibal_msg_LegSensorFrame>>, 6> leg_sensor_topics_;
  std::array<std::unique_ptr<tp::Writer<hannibal_msg_LegSensorFrame>>, 6> leg_sensor_writers_;
  std::array<std::unique_ptr<tp::Topic<hannibal_msg_LegCommand>>, 6> leg_command_topics_;
  std::array<std::unique_ptr<tp::Reader<hannibal_msg_LegCommand>>, 6> leg_command_readers_;
  std::unique_ptr<tp::Topic<hannibal_msg_BodySensorFrame>> body_sensor_topic_;
  std::unique_ptr<tp::Writer<hannibal_msg_BodySensorFrame>> body_sensor_writer_;
  std::unique_ptr<tp::Topic<hannibal_msg_BodyCommand>> body_command_topic_;
  std::unique_ptr<tp::Reader<hannibal_msg_BodyCommand>> body_command_reader_;

  double tick_s_ = 0.01;
  std::uint32_t total_ticks_ = 0;
  std::size_t next_fault_ = 0;
  std::vector<sc::Fault> runtime_faults_;
  std::unique_ptr<ph::TelemetryCsv> telemetry_;
  std::array<int, 6> clock_{};
  std::array<bool, 6> recovery_{};
  int stages_ = 0;
  std::bitset<kNodes> present_;
  std::uint64_t deadline_misses_ = 0;
  int rejected_logged_ = 0;
  bool stopped_ = false;
  double wall_s_ = 0.0;
  double last_distance_ = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  return tp::run_process_main(
      argc, argv, {.description = "physics_server: Hannibal in Bullet, publishing sensor frames over DDS", .name = "physics"},
      [](const tp::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        PhysicsServer server(s, a.domain, a.run_dir, shutdown);
        return server.run();
      });
}
