// The controller side of the lockstep barrier (docs/architecture.md, "One tick"), shared by the leg
// and body processes: per tick k, wait for this node's sensor frame k and bus delivery batch k,
// step the controller once, publish exactly one command and one transmit batch for tick k
// (empty batches too), and before them a ControllerReport if the controller's telemetry state
// changed (the command names the newest report). In realtime mode the same loop simply runs on
// arrival.
//
// Robustness rules, so that a late-joining, restarted or resumed node fits in:
// - frames older than --start-tick are ignored (a restarted node rejoins at a known tick);
// - a tick seen again (physics or bus re-sent it while waiting) re-sends the cached outputs;
// - after a gap (the process was paused, or late in realtime), the newest complete tick is
//   stepped with the elapsed time as dt, and with the frames of the delivery batches of the
//   ticks it skipped before its own (the bus delivered them; a receive buffer holds them):
//   at most a batch's worth, the newest kept.
//
// The centralised hosting (controller/satellite.hpp): the master also writes the report of
// every node whose state it holds (`hosted_reports`, every tick, before its command), and a
// satellite writes none (`own_report` false): its command names the tick itself, whose
// report the master writes.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/process.hpp"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/model/bus_frame.hpp"
#include "hannibal/transport/dds.hpp"
#include "hannibal/transport/process.hpp"
#include "hannibal/transport/signals.hpp"

namespace hannibal::cluster {

// Bus frames as the controllers see them (model/bus_frame.hpp), status included.
using model::BusFrame;

struct TickContext {
  std::uint32_t tick = 0;
  double sim_time = 0.0;
  double dt = 0.0;  // sim seconds since the previous step (T, or more after a gap)
  const BusFrame* messages = nullptr;
  std::size_t message_count = 0;
};

// Messages a controller wants to transmit this tick.
struct TransmitList {
  std::array<BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> messages{};
  std::size_t count = 0;
  std::uint32_t overflow = 0;  // messages that did not fit (counted, not sent)
  void clear() noexcept { count = 0; }
  bool push(const BusFrame& m) noexcept {
    if (count >= messages.size()) {
      ++overflow;
      return false;
    }
    messages[count++] = m;
    return true;
  }
};

struct LockstepNodeConfig {
  std::uint8_t node = 0;  // 0 body, 1..6 legs
  std::string sensor_topic;
  std::string command_topic;
  double tick_s = 0.01;
  std::uint32_t last_tick = 0;  // the run's last tick: a sample of a later one is refused
  std::uint32_t start_tick = 0;
  std::chrono::milliseconds discovery_timeout{30000};
  bool own_report = true;                     // false: a satellite, its master reports for it
  std::vector<model::NodeId> hosted_reports;  // nodes this one reports for (the master)
};

template <typename Sensor, typename Command>
class LockstepNode {
 public:
  // step(const Sensor&, const TickContext&, Command& out, Report& out, TransmitList& out) -> void
  // fills the command's servo values and the report's state (not their keys or ticks); it must
  // be noexcept and allocation-free.
  using Report = hannibal_msg_ControllerReport;
  using StepFn =
      std::function<void(const Sensor&, const TickContext&, Command&, Report&, TransmitList&)>;

  LockstepNode(const transport::Participant& participant, transport::ShutdownSignal& shutdown,
               LockstepNodeConfig config)
      : config_(std::move(config)),
        participant_(participant),
        shutdown_(shutdown),
        sensor_topic_(participant, config_.sensor_topic, transport::qos::lockstep()),
        command_topic_(participant, config_.command_topic, transport::qos::lockstep()),
        report_topic_(participant, topics::report(config_.node), transport::qos::lockstep()),
        tx_topic_(participant, topics::bus_transmit(config_.node), transport::qos::lockstep()),
        rx_topic_(participant, topics::bus_delivery(config_.node), transport::qos::lockstep()),
        control_topic_(participant, topics::control(), transport::qos::control()),
        sensor_reader_(participant, sensor_topic_, transport::qos::lockstep()),
        rx_reader_(participant, rx_topic_, transport::qos::lockstep()),
        control_reader_(participant, control_topic_, transport::qos::control()),
        command_writer_(participant, command_topic_, transport::qos::lockstep()),
        report_writer_(participant, report_topic_, transport::qos::lockstep()),
        tx_writer_(participant, tx_topic_, transport::qos::lockstep()),
        status_(participant, config_.node),
        stop_(participant),
        waitset_(participant) {
    shutdown_.attach(stop_.handle());
    waitset_.attach(sensor_reader_.condition(), kSensor);
    waitset_.attach(rx_reader_.condition(), kDelivery);
    waitset_.attach(control_reader_.condition(), kControl);
    waitset_.attach(stop_.handle(), kStop);
    tx_sample_.node = config_.node;
    report_.node = config_.node;
    tx_sample_.frames._buffer = tx_frames_.data();
    tx_sample_.frames._maximum = static_cast<std::uint32_t>(tx_frames_.size());
    tx_sample_.frames._release = false;
    for (const model::NodeId n : config_.hosted_reports) {
      hosted_.push_back(std::make_unique<Hosted>(participant, n));
    }
  }

  hannibal_msg_Status& status_sample() noexcept { return status_.sample(); }
  // The report of the i-th of `hosted_reports`, filled by the step (state only: not its keys
  // or tick); written every tick.
  Report& hosted_report(std::size_t i) noexcept { return hosted_[i]->report; }

  // Called with every control sample other than STOP (run-time faults for this node),
  // between steps: a fault for a later tick is in place before that tick is stepped.
  using ControlFn = std::function<void(const hannibal_msg_RunControl&)>;
  void on_control(ControlFn fn) { on_control_ = std::move(fn); }

  // Returns the process exit code: 0 after STOP or a signal, 1 if discovery failed.
  int run(const StepFn& step) {
    std::vector peers{transport::match_target(sensor_reader_), transport::match_target(rx_reader_),
                      transport::match_target(command_writer_), transport::match_target(tx_writer_),
                      transport::match_target(report_writer_)};
    for (const auto& h : hosted_) peers.push_back(transport::match_target(h->writer));
    const bool matched =
        transport::wait_for_matches(participant_, peers, config_.discovery_timeout,
                                    stop_.handle()) == transport::MatchWait::matched;
    if (!matched) {
      if (shutdown_.requested()) return 0;
      spdlog::error(
          "discovery timed out: sensors {} deliveries {} command readers {} tx readers {} report "
          "readers {}",
          sensor_reader_.matched_writers(), rx_reader_.matched_writers(),
          command_writer_.matched_readers(), tx_writer_.matched_readers(),
          report_writer_.matched_readers());
      return 1;
    }
    status_.publish(hannibal_msg_HEALTH_READY, 0.0);
    spdlog::info("node {} ready (start tick {})", model::node_name(config_.node),
                 config_.start_tick);
    double last_status_time = -1.0;
    while (!stopping_) {
      std::array<dds_attach_t, 8> fired{};
      const dds_return_t n = waitset_.wait(fired, DDS_SECS(1));
      if (n < 0) {
        spdlog::error("waitset: {}", transport::dds_error_text(n));
        return 1;
      }
      if (shutdown_.requested()) break;
      control_reader_.take([&](const hannibal_msg_RunControl& c, const dds_sample_info_t&) {
        if (c.kind == hannibal_msg_CONTROL_STOP)
          stopping_ = true;
        else if (on_control_)
          on_control_(c);
      });
      sensor_reader_.take([&](const Sensor& s, const dds_sample_info_t&) { store_sensor(s); });
      rx_reader_.take([&](const hannibal_msg_BusDeliveryBatch& b, const dds_sample_info_t&) {
        store_delivery(b);
      });
      process_ready(step);
      if (have_stepped_ && last_sim_time_ - last_status_time >= 1.0) {
        status_.publish(hannibal_msg_HEALTH_RUNNING, last_sim_time_);
        last_status_time = last_sim_time_;
      }
    }
    status_.publish(hannibal_msg_HEALTH_DONE, last_sim_time_);
    spdlog::info(
        "node {} stopping after tick {} ({} steps, {} resends, {} samples or frames refused; "
        "after gaps, {} frames of skipped ticks handed over, {} dropped)",
        model::node_name(config_.node), last_tick_, steps_, resends_, refused_.count(),
        skipped_frames_, skipped_dropped_);
    return 0;
  }

  std::uint64_t steps() const noexcept { return steps_; }

 private:
  ControlFn on_control_;
  static constexpr dds_attach_t kSensor = 1;
  static constexpr dds_attach_t kDelivery = 2;
  static constexpr dds_attach_t kControl = 3;
  static constexpr dds_attach_t kStop = 4;
  static constexpr std::size_t kSlots = 8;  // ticks buffered while waiting for the pair

  struct DeliverySlot {
    bool valid = false;
    std::uint32_t tick = 0;
    std::size_t count = 0;
    std::array<BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> messages{};
  };
  struct SensorSlot {
    bool valid = false;
    Sensor sample{};
  };
  struct Hosted {
    Hosted(const transport::Participant& p, model::NodeId node)
        : topic(p, topics::report(node), transport::qos::lockstep()),
          writer(p, topic, transport::qos::lockstep()) {
      report.node = node;
    }
    transport::Topic<Report> topic;
    transport::Writer<Report> writer;
    Report report{};
  };

  // The hosted reports of the tick just stepped (or re-sent); false if one failed.
  bool write_hosted() noexcept {
    bool ok = true;
    for (const auto& h : hosted_) {
      const dds_return_t rc = h->writer.write(h->report);
      if (rc < 0) {
        ok = false;
        spdlog::warn("tick {}: hosted report of {} failed: {}", h->report.tick,
                     model::node_name(h->report.node), transport::dds_error_text(rc));
      }
    }
    return ok;
  }

  static void warn_if_failed(std::uint32_t tick, const char* what, dds_return_t report,
                             dds_return_t command, dds_return_t transmit) noexcept {
    if (report < 0 || command < 0 || transmit < 0)
      spdlog::warn("tick {}: {} failed: report {} / command {} / transmit {}", tick, what,
                   transport::dds_error_text(report), transport::dds_error_text(command),
                   transport::dds_error_text(transmit));
  }

  static bool same_state(const Report& a, const Report& b) noexcept {
    return a.clock == b.clock && a.recovery == b.recovery &&
           a.stages_per_period == b.stages_per_period && a.behaviours == b.behaviours;
  }

  TickRange tick_range() const noexcept { return {config_.last_tick, config_.tick_s}; }
  void store_sensor(const Sensor& s) noexcept {
    if (refused_.refuse(check_sensor_frame(s, config_.node, tick_range()), "sensor frame")) return;
    if (s.tick < config_.start_tick) return;
    SensorSlot& slot = sensors_[s.tick % kSlots];
    slot.valid = true;
    slot.sample = s;  // plain struct without pointers: a copy is safe
  }

  void store_delivery(const hannibal_msg_BusDeliveryBatch& b) noexcept {
    if (refused_.refuse(check_delivery_batch(b, config_.node, tick_range()), "delivery batch"))
      return;
    if (b.tick < config_.start_tick) return;
    DeliverySlot& slot = deliveries_[b.tick % kSlots];
    // A batch not stepped yet that a newer tick's takes the place of (a long gap): its
    // frames wait in the backlog for the next step.
    if (slot.valid && slot.tick < b.tick && (!have_stepped_ || slot.tick > last_tick_))
      keep_in_backlog({slot.messages.data(), slot.count});
    slot.valid = true;
    slot.tick = b.tick;
    slot.count = 0;
    for (std::uint32_t i = 0; i < b.frames._length && slot.count < slot.messages.size(); ++i) {
      SampleFault why = SampleFault::none;
      if (const auto frame = delivered_frame(b.frames._buffer[i], config_.node, why)) {
        slot.messages[slot.count++] = *frame;
      } else {
        refused_.refuse(why, "delivered frame");
      }
    }
  }

  // The frames the step of `tick` gets: those of the batches of the ticks skipped since the
  // last step (the backlog's, then the slots'), oldest first, then its own. A lockstep node skips
  // no batch it was sent: the barrier waits for it, and a node taken away is sent none.
  void keep_in_backlog(std::span<const BusFrame> frames) noexcept {
    for (const BusFrame& f : frames) {
      if (backlog_count_ == backlog_.size()) {  // full: the oldest goes
        std::copy(backlog_.begin() + 1, backlog_.end(), backlog_.begin());
        --backlog_count_;
        ++skipped_dropped_;
      }
      backlog_[backlog_count_++] = f;
    }
  }

  std::span<const BusFrame> inbox_of(std::uint32_t tick, const DeliverySlot& own) noexcept {
    std::array<const DeliverySlot*, kSlots> skipped{};
    std::size_t n_skipped = 0;
    std::size_t total = backlog_count_ + own.count;
    for (const DeliverySlot& d : deliveries_) {
      if (!d.valid || d.tick >= tick || (have_stepped_ && d.tick <= last_tick_)) continue;
      std::size_t i = n_skipped++;
      for (; i > 0 && skipped[i - 1]->tick > d.tick; --i) skipped[i] = skipped[i - 1];
      skipped[i] = &d;
      total += d.count;
    }
    if (n_skipped == 0 && backlog_count_ == 0) return {own.messages.data(), own.count};
    // More than a batch: the oldest are dropped, the newest state wins.
    std::size_t drop = total > merged_.size() ? total - merged_.size() : 0;
    skipped_dropped_ += drop;
    std::size_t len = 0;
    const auto append = [&](std::span<const BusFrame> frames) {
      for (const BusFrame& f : frames) {
        if (drop > 0) {
          --drop;
          continue;
        }
        merged_[len++] = f;
      }
    };
    append({backlog_.data(), backlog_count_});
    backlog_count_ = 0;
    for (std::size_t i = 0; i < n_skipped; ++i)
      append({skipped[i]->messages.data(), skipped[i]->count});
    skipped_frames_ += len;
    append({own.messages.data(), own.count});
    return {merged_.data(), len};
  }

  // Steps the newest tick for which both halves are here; re-sends for a repeated tick.
  void process_ready(const StepFn& step) noexcept {
    std::int64_t best = -1;
    for (std::size_t i = 0; i < kSlots; ++i) {
      const SensorSlot& s = sensors_[i];
      const DeliverySlot& d = deliveries_[i];
      if (s.valid && d.valid && s.sample.tick == d.tick &&
          static_cast<std::int64_t>(d.tick) > best) {
        best = d.tick;
      }
    }
    if (best < 0) return;
    const auto tick = static_cast<std::uint32_t>(best);
    SensorSlot& s = sensors_[tick % kSlots];
    DeliverySlot& d = deliveries_[tick % kSlots];
    if (have_stepped_ && tick <= last_tick_) {
      if (tick == last_tick_) {
        // physics or bus is waiting for us and re-sent the tick: our outputs were lost, the
        // report the command names perhaps too (a duplicate report is harmless).
        write_hosted();
        const dds_return_t rc0 = config_.own_report ? report_writer_.write(report_) : 0;
        const dds_return_t rc1 = command_writer_.write(command_);
        const dds_return_t rc2 = tx_writer_.write(tx_sample_);
        warn_if_failed(tick, "re-send", rc0, rc1, rc2);
        ++resends_;
      }
      s.valid = false;
      d.valid = false;
      return;
    }
    TickContext ctx;
    ctx.tick = tick;
    ctx.sim_time = s.sample.sim_time;
    ctx.dt =
        have_stepped_ ? static_cast<double>(tick - last_tick_) * config_.tick_s : config_.tick_s;
    const std::span<const BusFrame> inbox = inbox_of(tick, d);
    ctx.messages = inbox.data();
    ctx.message_count = inbox.size();
    tx_.clear();
    Report state = report_;
    step(s.sample, ctx, command_, state, tx_);
    // The report goes first: physics writes row k once it holds the report command k names.
    dds_return_t rc0 = DDS_RETCODE_OK;
    for (const auto& h : hosted_) h->report.tick = tick;
    write_hosted();
    if (config_.own_report && (!have_stepped_ || !same_state(state, report_))) {
      const Report previous = report_;
      report_ = state;
      report_.node = config_.node;
      report_.tick = tick;
      rc0 = report_writer_.write(report_);
      // Not written: the command names the last report physics can get; retried next tick.
      if (rc0 < 0) report_ = previous;
    }
    command_.tick = tick;
    command_.report_tick = config_.own_report ? report_.tick : tick;
    tx_sample_.tick = tick;
    tx_sample_.sim_time = s.sample.sim_time;
    tx_sample_.frames._length = static_cast<std::uint32_t>(tx_.count);
    for (std::size_t i = 0; i < tx_.count; ++i) {
      const BusFrame& m = tx_.messages[i];
      hannibal_msg_BusFrame& f = tx_frames_[i];
      f = hannibal_msg_BusFrame{};
      f.src = config_.node;
      f.dst = m.dst;
      f.wire = m.wire;
      f.value = m.value;
      f.status = hannibal_msg_FRAME_QUEUED;
    }
    const dds_return_t rc1 = command_writer_.write(command_);
    const dds_return_t rc2 = tx_writer_.write(tx_sample_);
    warn_if_failed(tick, "write", rc0, rc1, rc2);
    have_stepped_ = true;
    last_tick_ = tick;
    last_sim_time_ = s.sample.sim_time;
    ++steps_;
    // Everything at or before this tick is done with.
    for (std::size_t i = 0; i < kSlots; ++i) {
      if (sensors_[i].valid && sensors_[i].sample.tick <= tick) sensors_[i].valid = false;
      if (deliveries_[i].valid && deliveries_[i].tick <= tick) deliveries_[i].valid = false;
    }
  }

  LockstepNodeConfig config_;
  const transport::Participant& participant_;
  transport::ShutdownSignal& shutdown_;
  transport::Topic<Sensor> sensor_topic_;
  transport::Topic<Command> command_topic_;
  transport::Topic<Report> report_topic_;
  transport::Topic<hannibal_msg_BusTransmitBatch> tx_topic_;
  transport::Topic<hannibal_msg_BusDeliveryBatch> rx_topic_;
  transport::Topic<hannibal_msg_RunControl> control_topic_;
  transport::Reader<Sensor> sensor_reader_;
  transport::Reader<hannibal_msg_BusDeliveryBatch> rx_reader_;
  transport::Reader<hannibal_msg_RunControl> control_reader_;
  transport::Writer<Command> command_writer_;
  transport::Writer<Report> report_writer_;
  transport::Writer<hannibal_msg_BusTransmitBatch> tx_writer_;
  StatusPublisher status_;
  transport::GuardCondition stop_;
  transport::WaitSet waitset_;

  std::vector<std::unique_ptr<Hosted>> hosted_;
  std::array<SensorSlot, kSlots> sensors_{};
  std::array<DeliverySlot, kSlots> deliveries_{};
  Command command_{};
  Report report_{};  // the last report written
  TransmitList tx_;
  std::array<BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> merged_{};   // inbox_of's
  std::array<BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> backlog_{};  // of evicted batches
  std::size_t backlog_count_ = 0;
  std::uint64_t skipped_frames_ = 0;   // frames of skipped ticks handed to a later step
  std::uint64_t skipped_dropped_ = 0;  // frames of skipped ticks that did not fit
  std::array<hannibal_msg_BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> tx_frames_{};
  hannibal_msg_BusTransmitBatch tx_sample_{};
  bool stopping_ = false;
  bool have_stepped_ = false;
  std::uint32_t last_tick_ = 0;
  double last_sim_time_ = 0.0;
  std::uint64_t steps_ = 0;
  std::uint64_t resends_ = 0;
  RefusedSamples refused_;  // samples and frames refused (cluster/sample_checks.hpp)
};

}  // namespace hannibal::cluster
