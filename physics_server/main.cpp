// physics_server: the world of the cluster, the physics stage of the one tick loop over
// DDS. Per tick k it publishes one sensor frame per node, waits for the seven commands of
// tick k (lockstep) or for the wall clock (realtime), takes the controllers' reports,
// records the telemetry row of tick k, applies the commands and steps (lockstep/server.hpp,
// physics_server/physics_stage.hpp).
#include <array>
#include <chrono>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/process_main.hpp"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/cluster/server_process.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/lockstep/server.hpp"
#include "hannibal/physics_server/physics_stage.hpp"

namespace {

namespace cl = hannibal::cluster;
namespace tp = hannibal::transport;
namespace sc = hannibal::scenario;
namespace ph = hannibal::physics;
namespace md = hannibal::model;
namespace ls = hannibal::lockstep;
using Clock = std::chrono::steady_clock;

class PhysicsProcess final : public cl::ServerProcess {
 public:
  PhysicsProcess(const sc::Scenario& s, std::uint32_t domain, std::filesystem::path run_dir,
                 tp::ShutdownSignal& sig)
      : ServerProcess(domain, hannibal_msg_NODE_PHYSICS, sig),
        ticks_(cl::tick_range(s)),
        realtime_(s.mode == sc::Mode::realtime),
        legs_(leg_streams(participant())),
        body_sensor_topic_(participant(), cl::topics::body_sensors(), tp::qos::lockstep()),
        body_sensor_writer_(participant(), body_sensor_topic_, tp::qos::lockstep()),
        body_command_topic_(participant(), cl::topics::body_command(), tp::qos::lockstep()),
        body_command_reader_(participant(), body_command_topic_, tp::qos::lockstep()),
        reports_(report_streams(participant())),
        stage_(s, std::move(run_dir)),
        server_(s, stage_) {
    for (const LegStreams& l : legs_) attach(l.command_reader->condition());
    attach(body_command_reader_.condition());
    for (const Reports& r : reports_) attach(r.reader->condition());
  }

  int run(const sc::Scenario& s) {
    std::vector<tp::MatchTarget> peers;
    for (const LegStreams& l : legs_) {
      peers.push_back(tp::match_target(*l.sensor_writer));
      peers.push_back(tp::match_target(*l.command_reader));
    }
    peers.push_back(tp::match_target(body_sensor_writer_));
    peers.push_back(tp::match_target(body_command_reader_));
    for (const Reports& r : reports_) peers.push_back(tp::match_target(*r.reader));
    const bool matched = wait_for_peers(std::move(peers));
    if (!matched) return interrupted() ? 0 : 1;
    stage_.open_files();
    status().publish(hannibal_msg_HEALTH_READY, 0.0);
    spdlog::info("ready: {} ticks of {} ms, {} physics steps per tick, mode {}",
                 server_.total_ticks(), s.controller.tick_ms,
                 stage_.world().substeps_per_tick(s.controller.tick_ms / 1000.0),
                 sc::to_string(s.mode));
    if (!wait_for_start(server_)) return finish(false, 0.0);
    const auto wall_start = Clock::now();
    const bool complete = server_.run(*this);
    return finish(complete, std::chrono::duration<double>(Clock::now() - wall_start).count());
  }

  void send(std::uint32_t k, const ls::NodeSet& to) noexcept override {
    const double t = server_.t_of(k);
    for (int leg = 0; leg < md::kNumLegs; ++leg) {
      const md::NodeId node = md::leg_node(leg);
      if (!to[node]) continue;
      const ph::LegSensors& s = stage_.leg_sensors(leg);
      hannibal_msg_LegSensorFrame f{};
      f.node = node;
      f.tick = k;
      f.sim_time = t;
      for (std::size_t j = 0; j < 3; ++j) f.joint_angle[j] = s.angle[j];
      f.load_vertical = s.load;
      f.force_horizontal = s.horizontal_force;
      f.ankle = s.ankle;
      write(*legs_[static_cast<std::size_t>(leg)].sensor_writer, f, k);
    }
    if (to[md::kBodyNode]) {
      const ph::BodySensors& b = stage_.body_sensors();
      hannibal_msg_BodySensorFrame f{};
      f.tick = k;
      f.sim_time = t;
      f.pitch = b.pitch;
      f.roll = b.roll;
      f.spine = b.spine;
      write(body_sensor_writer_, f, k);
    }
  }

  // Commands of tick k (realtime: of tick k or before; the newest wins) from an expected
  // node, or one welcome back after an unannounced absence, are applied; a node the
  // scenario has taken away does not act, even if its last sample arrives after the kill
  // (so a fault run is the same whatever the timing).
  void receive(std::uint32_t k, ls::TickBarrier& barrier, bool realtime) noexcept override {
    take_reports();  // before the commands that name them
    const auto counts = [&](std::uint32_t tick, md::NodeId node) {
      return (tick == k || (realtime && tick < k)) && barrier.accepts(node);
    };
    for (int leg = 0; leg < md::kNumLegs; ++leg) {
      const md::NodeId node = md::leg_node(leg);
      legs_[static_cast<std::size_t>(leg)].command_reader->take(
          [&](const hannibal_msg_LegCommand& c, const dds_sample_info_t&) {
            if (refused_.refuse(cl::check_command(c, node, ticks_), "command")) return;
            if (!counts(c.tick, node)) return;
            barrier.arrive(node, k);
            ph::LegCommand cmd;
            for (std::size_t j = 0; j < 3; ++j) {
              cmd.target[j] = c.target[j];
              cmd.max_velocity[j] = c.max_velocity[j];
              cmd.max_force[j] = c.max_force[j];
            }
            stage_.accept_leg(node, cmd, c.report_tick);
          });
    }
    body_command_reader_.take([&](const hannibal_msg_BodyCommand& c, const dds_sample_info_t&) {
      if (refused_.refuse(cl::check_command(c, ticks_), "body command")) return;
      if (!counts(c.tick, md::kBodyNode)) return;
      barrier.arrive(md::kBodyNode, k);
      stage_.accept_body({c.spine_target, c.spine_max_velocity, c.spine_max_force}, c.report_tick);
    });
  }

  void progress(std::uint32_t k) noexcept override {
    publish_status(k, hannibal_msg_HEALTH_RUNNING);
  }

 private:
  struct Reports {
    std::unique_ptr<tp::Topic<hannibal_msg_ControllerReport>> topic;
    std::unique_ptr<tp::Reader<hannibal_msg_ControllerReport>> reader;
  };

  struct LegStreams {
    std::unique_ptr<tp::Topic<hannibal_msg_LegSensorFrame>> sensor_topic;
    std::unique_ptr<tp::Writer<hannibal_msg_LegSensorFrame>> sensor_writer;
    std::unique_ptr<tp::Topic<hannibal_msg_LegCommand>> command_topic;
    std::unique_ptr<tp::Reader<hannibal_msg_LegCommand>> command_reader;
  };

  // The endpoints come before the world (members in this order), so that discovery runs
  // while Bullet builds it.
  static std::array<LegStreams, md::kNumLegs> leg_streams(const tp::Participant& p) {
    std::array<LegStreams, md::kNumLegs> legs;
    for (int leg = 0; leg < md::kNumLegs; ++leg) {
      const md::NodeId node = md::leg_node(leg);
      LegStreams& l = legs[static_cast<std::size_t>(leg)];
      l.sensor_topic = std::make_unique<tp::Topic<hannibal_msg_LegSensorFrame>>(
          p, cl::topics::leg_sensors(node), tp::qos::lockstep());
      l.sensor_writer = std::make_unique<tp::Writer<hannibal_msg_LegSensorFrame>>(
          p, *l.sensor_topic, tp::qos::lockstep());
      l.command_topic = std::make_unique<tp::Topic<hannibal_msg_LegCommand>>(
          p, cl::topics::leg_command(node), tp::qos::lockstep());
      l.command_reader = std::make_unique<tp::Reader<hannibal_msg_LegCommand>>(p, *l.command_topic,
                                                                               tp::qos::lockstep());
    }
    return legs;
  }

  static std::array<Reports, md::kNodeCount> report_streams(const tp::Participant& p) {
    std::array<Reports, md::kNodeCount> reports;
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      Reports& r = reports[n];
      r.topic = std::make_unique<tp::Topic<hannibal_msg_ControllerReport>>(
          p, cl::topics::report(static_cast<md::NodeId>(n)), tp::qos::lockstep());
      r.reader = std::make_unique<tp::Reader<hannibal_msg_ControllerReport>>(p, *r.topic,
                                                                             tp::qos::lockstep());
    }
    return reports;
  }

  void take_reports() noexcept {
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      const auto node = static_cast<md::NodeId>(n);
      reports_[n].reader->take(
          [&](const hannibal_msg_ControllerReport& r, const dds_sample_info_t&) {
            if (refused_.refuse(cl::check_report(r, node, ticks_), "report")) return;
            stage_.accept_report(node, {.tick = r.tick,
                                        .clock = r.clock,
                                        .recovery = r.recovery,
                                        .stages = r.stages_per_period,
                                        .behaviours = r.behaviours});
          });
    }
  }

  // After the run: commands nobody counts any more (taken, so the waitset blocks again).
  void drain_commands() noexcept {
    for (auto& l : legs_)
      l.command_reader->take([](const hannibal_msg_LegCommand&, const dds_sample_info_t&) {});
    body_command_reader_.take([](const hannibal_msg_BodyCommand&, const dds_sample_info_t&) {});
  }

  // The last rows wait for reports still on their way (bounded: a dead node never sends).
  void wait_for_reports() {
    const auto until = Clock::now() + std::chrono::seconds(2);
    std::vector<sc::Fault> ignored;  // run-time faults after the last tick
    while (stage_.rows_waiting() > 0 && Clock::now() < until && !interrupted()) {
      take_reports();
      if (stage_.rows_waiting() == 0) break;
      drain_commands();
      if (poll_control(ignored)) break;  // STOP or a signal
      ignored.clear();
      wait(std::chrono::milliseconds(50));
    }
  }

  template <typename Writer, typename Sample>
  static void write(Writer& w, const Sample& s, std::uint32_t k) noexcept {
    const dds_return_t rc = w.write(s);
    if (rc < 0) spdlog::warn("tick {}: sensor write failed: {}", k, tp::dds_error_text(rc));
  }

  void publish_status(std::uint32_t k, hannibal_msg_Health health) noexcept {
    status().sample().distance_m = stage_.distance();
    status().publish(health, server_.t_of(k));
  }

  int finish(bool complete, double wall_s) {
    wait_for_reports();
    stage_.finish(complete, wall_s, server_.deadline_misses(), {},
                  realtime_ ? std::optional(server_.lateness()) : std::nullopt,
                  server_.departures(), server_.injected_faults());
    const ph::World& w = stage_.world();
    publish_status(static_cast<std::uint32_t>(w.ticks()),
                   complete ? hannibal_msg_HEALTH_DONE : hannibal_msg_HEALTH_FAILED);
    spdlog::info(
        "{} at t={:.2f} s after {:.2f} s wall; {} deadline misses, {} rejected commands, {} "
        "refused samples",
        complete ? "done" : "stopped", w.sim_time(), wall_s, server_.deadline_misses(),
        w.rejected_commands(), refused_.count());
    if (realtime_) {
      const ls::TickLateness l = server_.lateness();
      spdlog::info(
          "tick start lateness over {} ticks: p50 {} us, p99 {} us, max {} us; wake-up "
          "lateness p50 {} us, p99 {} us, max {} us",
          l.start.ticks, l.start.p50_us, l.start.p99_us, l.start.max_us, l.wake.p50_us,
          l.wake.p99_us, l.wake.max_us);
    }
    // Hold the participant until the launcher has seen DONE and says STOP (bounded).
    if (complete) {
      hold_until_stop(std::chrono::seconds(5), [&] {
        drain_commands();
        for (auto& r : reports_)
          r.reader->take([](const hannibal_msg_ControllerReport&, const dds_sample_info_t&) {});
      });
    }
    return 0;
  }

  cl::TickRange ticks_;
  cl::RefusedSamples refused_;  // command samples that failed their check
  bool realtime_;
  std::array<LegStreams, md::kNumLegs> legs_;
  tp::Topic<hannibal_msg_BodySensorFrame> body_sensor_topic_;
  tp::Writer<hannibal_msg_BodySensorFrame> body_sensor_writer_;
  tp::Topic<hannibal_msg_BodyCommand> body_command_topic_;
  tp::Reader<hannibal_msg_BodyCommand> body_command_reader_;
  std::array<Reports, md::kNodeCount> reports_;
  ph::PhysicsStage stage_;  // after the endpoints: see leg_streams()
  ls::LockstepServer server_;
};

}  // namespace

int main(int argc, char** argv) {
  return cl::run_process_main(
      argc, argv,
      {.description = "physics_server: Hannibal in Bullet, publishing sensor frames over DDS",
       .name = "physics"},
      [](const cl::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        PhysicsProcess process(s, a.domain, a.run_dir, shutdown);
        return process.run(s);
      });
}
