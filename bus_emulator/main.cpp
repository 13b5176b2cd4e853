// bus_emulator: every inter-leg message of the cluster crosses this process. Per tick k it
// takes the seven transmit batches of tick k (queued at t(k)), runs the I²C model to
// t(k+1), and publishes one delivery batch per node for tick k+1 (frames whose transfer
// finished in (t(k), t(k+1)]). Writes bus.csv, bus_utilization.csv and bus_stats.json.
#include <spdlog/spdlog.h>

#include <array>
#include <bitset>
#include <chrono>
#include <cmath>
#include <deque>
#include <set>
#include <fstream>

#include <nlohmann/json.hpp>

#include "hannibal/bus_emulator/bus_model.hpp"
#include "hannibal/bus_emulator/fault_schedule.hpp"
#include "hannibal/bus_emulator/run_files.hpp"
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
namespace bus = hannibal::bus;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kNodes = tp::kControllers;

hannibal_msg_FrameStatus to_idl(bus::FrameStatus s) {
  switch (s) {
    case bus::FrameStatus::delivered: return hannibal_msg_FRAME_DELIVERED;
    case bus::FrameStatus::corrupted: return hannibal_msg_FRAME_CORRUPTED;
    case bus::FrameStatus::duplicate: return hannibal_msg_FRAME_DUPLICATE;
    case bus::FrameStatus::nacked: return hannibal_msg_FRAME_NACKED;
    case bus::FrameStatus::lost:
    case bus::FrameStatus::corrupt_detected: return hannibal_msg_FRAME_LOST;
    case bus::FrameStatus::dropped_queue:
    case bus::FrameStatus::partitioned:
    case bus::FrameStatus::sender_absent: return hannibal_msg_FRAME_DROPPED_QUEUE;
    case bus::FrameStatus::rejected: return hannibal_msg_FRAME_REJECTED;
  }
  return hannibal_msg_FRAME_REJECTED;
}

class BusServer {
 public:
  BusServer(const sc::Scenario& s, std::uint32_t domain, std::filesystem::path run_dir, tp::ShutdownSignal& sig)
      : scenario_(s),
        run_dir_(std::move(run_dir)),
        shutdown_(sig),
        model_(s.bus, bus::Options{.seed = s.seed}),
        attendance_(sc::absence_windows(s)),
        faults_(s),
        participant_(domain),
        control_topic_(participant_, tp::topics::control(), tp::qos::control()),
        control_reader_(participant_, control_topic_, tp::qos::control()),
        status_(participant_, hannibal_msg_NODE_BUS),
        stop_(participant_),
        waitset_(participant_) {
    tick_s_ = s.controller.tick_ms / 1000.0;
    total_ticks_ = static_cast<std::uint32_t>(std::llround(s.duration_s / tick_s_));
    for (std::size_t n = 0; n < kNodes; ++n) {
      const auto node = static_cast<std::uint8_t>(n);
      tx_topics_[n] = std::make_unique<tp::Topic<hannibal_msg_BusTransmitBatch>>(participant_, tp::topics::bus_transmit(node),
                                                                                 tp::qos::lockstep());
      tx_readers_[n] = std::make_unique<tp::Reader<hannibal_msg_BusTransmitBatch>>(participant_, *tx_topics_[n],
                                                                                   tp::qos::lockstep());
      rx_topics_[n] = std::make_unique<tp::Topic<hannibal_msg_BusDeliveryBatch>>(participant_, tp::topics::bus_delivery(node),
                                                                                 tp::qos::lockstep());
      rx_writers_[n] = std::make_unique<tp::Writer<hannibal_msg_BusDeliveryBatch>>(participant_, *rx_topics_[n],
                                                                                   tp::qos::lockstep());
      waitset_.attach(tx_readers_[n]->condition(), static_cast<dds_attach_t>(n));
      out_[n].node = node;
      out_[n].frames._buffer = out_frames_[n].data();
      out_[n].frames._maximum = static_cast<std::uint32_t>(out_frames_[n].size());
      out_[n].frames._release = false;
    }
    waitset_.attach(control_reader_.condition(), 100);
    shutdown_.attach(stop_.handle());
    waitset_.attach(stop_.handle(), 101);
  }

  int run() {
    const bool matched = tp::wait_until(
        [&] {
          for (std::size_t n = 0; n < kNodes; ++n) {
            if (tx_readers_[n]->matched_writers() == 0 || rx_writers_[n]->matched_readers() == 0) return false;
          }
          return control_reader_.matched_writers() > 0;
        },
        std::chrono::seconds(30), [&] { return shutdown_.requested(); });
    if (!matched) {
      spdlog::error("discovery timed out");
      return shutdown_.requested() ? 0 : 1;
    }
    trace_ = std::make_unique<bus::TraceCsvFile>(run_dir_ / "bus.csv");
    status_.publish(hannibal_msg_HEALTH_READY, 0, 0.0);
    spdlog::info("ready: {} bit/s, duty cap {}, frame {} bits = {} us", scenario_.bus.bitrate_bps, scenario_.bus.duty_cap,
                 bus::kFrameBits, static_cast<double>(model_.frame_duration_ns()) / 1000.0);
    if (!wait_for_start()) return finish(false);
    const bool ok = scenario_.mode == sc::Mode::lockstep ? run_lockstep() : run_realtime();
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

  // STOP, and run-time bus knobs and partitions (`hannibal inject`), applied at their time.
  void on_control(const hannibal_msg_RunControl& c) {
    if (c.kind == hannibal_msg_CONTROL_STOP) stopped_ = true;
    if (auto f = tp::bus_fault(c)) {
      spdlog::info("run-time {} fault at t={:.3f} received", sc::to_string(f->action), f->t);
      faults_.add(*f);
    }
  }

  double t_of(std::uint32_t k) const { return static_cast<double>(k) * tick_s_; }

  void apply_scheduled_faults(double t) {
    if (faults_.apply_due(model_, t) > 0) spdlog::info("t={:.3f}: bus faults applied", t);
  }

  void submit_batch(std::size_t n, const hannibal_msg_BusTransmitBatch& b, double t) {
    std::array<bus::Message, hannibal_msg_MAX_FRAMES_PER_BATCH> msgs{};
    std::size_t count = 0;
    for (std::uint32_t i = 0; i < b.frames._length && count < msgs.size(); ++i) {
      const hannibal_msg_BusFrame& f = b.frames._buffer[i];
      msgs[count++] = bus::Message{f.dst, f.wire, f.value};
    }
    if (count > 0) model_.submit(static_cast<bus::NodeId>(n), t, std::span<const bus::Message>(msgs.data(), count));
  }

  // Deliveries of the model, sorted into per-node batches (overflow waits a tick).
  void collect(std::span<const bus::Delivery> deliveries) {
    for (const bus::Delivery& d : deliveries) {
      if (d.to < kNodes) pending_[d.to].push_back(d);
    }
  }

  void publish_deliveries(std::uint32_t k, std::bitset<kNodes> to, bool rebuild) {
    for (std::size_t n = 0; n < kNodes; ++n) {
      if (!to[n]) continue;
      if (rebuild) {
        std::uint32_t len = 0;
        while (!pending_[n].empty() && len < out_frames_[n].size()) {
          const bus::Delivery& d = pending_[n].front();
          hannibal_msg_BusFrame& f = out_frames_[n][len++];
          f.src = d.src;
          f.dst = d.dst;
          f.wire = d.wire;
          f.value = d.value;
          f.t_queued = bus::to_seconds(d.t_queued);
          f.t_start = bus::to_seconds(d.t_start);
          f.t_end = bus::to_seconds(d.t_end);
          f.status = to_idl(d.status);
          pending_[n].pop_front();
        }
        if (!pending_[n].empty()) ++deferred_batches_;
        out_[n].frames._length = len;
        out_[n].tick = k;
        out_[n].sim_time = t_of(k);
      }
      rx_writers_[n]->write(out_[n]);
    }
  }

  void flush_trace() {
    if (trace_) trace_->drain(model_);
  }

  void publish_status(std::uint32_t k) {
    const bus::Stats& st = model_.stats();
    status_.sample().bus_utilization = st.utilization;  // since the start (the last second may be partial)
    status_.sample().deadline_misses = static_cast<std::uint32_t>(deadline_misses_);
    status_.sample().rejected_samples = static_cast<std::uint32_t>(st.rejected);
    status_.publish(hannibal_msg_HEALTH_RUNNING, k, t_of(k));
  }

  bool run_lockstep() {
    const tp::BarrierWait limits{.deadline = std::chrono::milliseconds(std::llround(scenario_.lockstep.deadline_ms))};
    publish_deliveries(0, std::bitset<kNodes>().set(), true);
    for (std::uint32_t k = 0; k <= total_ticks_; ++k) {
      const double t = t_of(k);
      apply_scheduled_faults(t);
      const tp::Attendance::Roll roll = attendance_.begin(t);
      // Presence first: a node that is back this tick may transmit this tick.
      for (std::size_t n = 0; n < kNodes; ++n) model_.set_present(static_cast<bus::NodeId>(n), roll.expected[n]);
      tp::TickBarrier<kNodes> barrier;
      barrier.begin(k, roll.expected);
      const tp::WaitOutcome outcome = tp::wait_for_barrier(
          waitset_, barrier, roll.rejoining, limits,
          [&] {
            poll_control();
            return shutdown_.requested() || stopped_;
          },
          [&] { take_batches(k, barrier, t); },
          [&](const tp::NodeSet& missing) { publish_deliveries(k, missing, false); });
      if (outcome == tp::WaitOutcome::stopped) return false;
      deadline_misses_ += attendance_.settle(barrier.arrived(), barrier.missing(), k, t);
      for (std::size_t n = 0; n < kNodes; ++n) {
        if (barrier.missing()[n]) model_.set_present(static_cast<bus::NodeId>(n), false);
      }
      collect(model_.advance_to(t_of(k + 1)));
      publish_deliveries(k + 1, std::bitset<kNodes>().set(), true);
      if (k % 100 == 0) {
        flush_trace();
        publish_status(k);
      }
    }
    return true;
  }

  // Takes every transmit batch: those of tick k are submitted queued at t(k).
  void take_batches(std::uint32_t k, tp::TickBarrier<kNodes>& barrier, double t) {
    for (std::size_t n = 0; n < kNodes; ++n) {
      tx_readers_[n]->take([&](const hannibal_msg_BusTransmitBatch& b, const dds_sample_info_t&) {
        if (b.tick != k || barrier.arrived()[n]) return;  // stale, or a resend we already have
        if (!barrier.expected(n)) return;                   // taken away by the scenario
        barrier.arrive(n, k);
        submit_batch(n, b, t);
      });
    }
  }

  bool run_realtime() {
    const double factor = scenario_.lockstep.realtime_factor;
    const auto wall_start = Clock::now();
    for (std::uint32_t k = 0; k <= total_ticks_; ++k) {
      const double t = t_of(k);
      apply_scheduled_faults(t);
      for (std::size_t n = 0; n < kNodes; ++n) {
        model_.set_present(static_cast<bus::NodeId>(n), !attendance_.away_by_schedule(n, t));
      }
      const auto tick_end = wall_start + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(t_of(k + 1) / factor));
      while (Clock::now() < tick_end) {
        std::array<dds_attach_t, 16> fired{};
        const auto left = std::chrono::duration_cast<std::chrono::microseconds>(tick_end - Clock::now()).count();
        waitset_.wait(fired, DDS_USECS(std::max<std::int64_t>(left, 0)));
        if (shutdown_.requested()) return false;
        poll_control();
        if (stopped_) return false;
        for (std::size_t n = 0; n < kNodes; ++n) {
          // In realtime a batch is queued when it arrives (here: the current tick's time).
          tx_readers_[n]->take([&](const hannibal_msg_BusTransmitBatch& b, const dds_sample_info_t&) {
            submit_batch(n, b, std::max(t, b.sim_time));
          });
        }
      }
      collect(model_.advance_to(t_of(k + 1)));
      publish_deliveries(k + 1, std::bitset<kNodes>().set(), true);
      if (k % 100 == 0) {
        flush_trace();
        publish_status(k);
      }
    }
    return true;
  }

  int finish(bool complete) {
    flush_trace();
    trace_.reset();
    const bus::Stats& st = model_.stats();
    bus::write_stats_json(run_dir_ / "bus_stats.json", st,
                          {{"complete", complete},
                           {"deadline_misses", deadline_misses_},
                           {"deferred_delivery_batches", deferred_batches_},
                           {"frame_bits", bus::kFrameBits}});
    bus::write_utilization_csv(run_dir_ / "bus_utilization.csv", st);
    spdlog::info("{}: {} frames, utilisation {:.4f}, {} NACKed, {} dropped, latency p50 {:.0f} us p99 {:.0f} us",
                 complete ? "done" : "stopped", st.frames, st.utilization, st.nacked, st.dropped, st.latency.p50_us,
                 st.latency.p99_us);
    status_.sample().bus_utilization = st.utilization;
    status_.publish(complete ? hannibal_msg_HEALTH_DONE : hannibal_msg_HEALTH_FAILED, total_ticks_, model_.now());
    // Wait (bounded) for STOP so that late samples of the nodes do not block them.
    const auto until = Clock::now() + std::chrono::seconds(10);
    while (!stopped_ && !shutdown_.requested() && Clock::now() < until) {
      std::array<dds_attach_t, 16> fired{};
      waitset_.wait(fired, DDS_MSECS(100));
      poll_control();
      for (auto& r : tx_readers_) r->take([](const hannibal_msg_BusTransmitBatch&, const dds_sample_info_t&) {});
    }
    return 0;
  }

  const sc::Scenario& scenario_;
  std::filesystem::path run_dir_;
  tp::ShutdownSignal& shutdown_;
  bus::BusModel model_;
  tp::Attendance attendance_;
  bus::FaultSchedule faults_;
  tp::Participant participant_;
  tp::Topic<hannibal_msg_RunControl> control_topic_;
  tp::Reader<hannibal_msg_RunControl> control_reader_;
  tp::StatusPublisher status_;
  tp::GuardCondition stop_;
  tp::WaitSet waitset_;
  std::array<std::unique_ptr<tp::Topic<hannibal_msg_BusTransmitBatch>>, kNodes> tx_topics_;
  std::array<std::unique_ptr<tp::Reader<hannibal_msg_BusTransmitBatch>>, kNodes> tx_readers_;
  std::array<std::unique_ptr<tp::Topic<hannibal_msg_BusDeliveryBatch>>, kNodes> rx_topics_;
  std::array<std::unique_ptr<tp::Writer<hannibal_msg_BusDeliveryBatch>>, kNodes> rx_writers_;
  std::array<hannibal_msg_BusDeliveryBatch, kNodes> out_{};
  std::array<std::array<hannibal_msg_BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH>, kNodes> out_frames_{};
  std::array<std::deque<bus::Delivery>, kNodes> pending_;
  double tick_s_ = 0.01;
  std::uint32_t total_ticks_ = 0;
  std::unique_ptr<bus::TraceCsvFile> trace_;
  std::uint64_t deadline_misses_ = 0;
  std::uint64_t deferred_batches_ = 0;
  bool stopped_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  return tp::run_process_main(
      argc, argv, {.description = "bus_emulator: Hannibal's I2C bus between the controller processes", .name = "bus"},
      [](const tp::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        BusServer server(s, a.domain, a.run_dir, shutdown);
        return server.run();
      });
}
