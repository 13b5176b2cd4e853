// bus_emulator: every inter-leg message of the cluster crosses this process, the bus stage
// of the one tick loop over DDS. Per tick k it publishes one delivery batch per node (the
// frames whose transfer ended in (t(k-1), t(k)]), takes the seven transmit batches of tick k
// (queued at t(k)) and runs the I²C model to t(k+1) (lockstep/server.hpp,
// bus_emulator/bus_stage.hpp). Writes bus.csv, bus_utilization.csv and bus_stats.json.
#include <array>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/bus_emulator/bus_stage.hpp"
#include "hannibal/cluster/process_main.hpp"
#include "hannibal/cluster/sample_checks.hpp"
#include "hannibal/cluster/server_process.hpp"
#include "hannibal/cluster/types.hpp"
#include "hannibal/lockstep/server.hpp"

namespace {

namespace cl = hannibal::cluster;
namespace tp = hannibal::transport;
namespace sc = hannibal::scenario;
namespace bus = hannibal::bus;
namespace md = hannibal::model;
namespace ls = hannibal::lockstep;

// The wire status of a frame handed to a receiver; nullopt for outcomes that reach no
// receiver (they are in bus.csv only).
std::optional<hannibal_msg_FrameStatus> to_idl(md::FrameStatus s) noexcept {
  switch (s) {
    case md::FrameStatus::delivered: return hannibal_msg_FRAME_DELIVERED;
    case md::FrameStatus::corrupted: return hannibal_msg_FRAME_CORRUPTED;
    case md::FrameStatus::duplicate: return hannibal_msg_FRAME_DUPLICATE;
    case md::FrameStatus::nacked: return hannibal_msg_FRAME_NACKED;
    default: return std::nullopt;
  }
}

class BusProcess final : public cl::ServerProcess {
 public:
  BusProcess(const sc::Scenario& s, std::uint32_t domain, std::filesystem::path run_dir,
             tp::ShutdownSignal& sig)
      : ServerProcess(domain, hannibal_msg_NODE_BUS, sig),
        stage_(s, std::move(run_dir)),
        server_(s, stage_),
        ticks_(cl::tick_range(s)) {
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      const auto node = static_cast<md::NodeId>(n);
      Streams& st = nodes_[n];
      st.tx_topic = std::make_unique<tp::Topic<hannibal_msg_BusTransmitBatch>>(
          participant(), cl::topics::bus_transmit(node), tp::qos::lockstep());
      st.tx_reader = std::make_unique<tp::Reader<hannibal_msg_BusTransmitBatch>>(
          participant(), *st.tx_topic, tp::qos::lockstep());
      st.rx_topic = std::make_unique<tp::Topic<hannibal_msg_BusDeliveryBatch>>(
          participant(), cl::topics::bus_delivery(node), tp::qos::lockstep());
      st.rx_writer = std::make_unique<tp::Writer<hannibal_msg_BusDeliveryBatch>>(
          participant(), *st.rx_topic, tp::qos::lockstep());
      attach(st.tx_reader->condition());
      st.out.node = node;
      st.out.frames._buffer = st.out_frames.data();
      st.out.frames._maximum = static_cast<std::uint32_t>(st.out_frames.size());
      st.out.frames._release = false;
    }
  }

  int run(const sc::Scenario& s) {
    std::vector<tp::MatchTarget> peers;
    for (const Streams& st : nodes_) {
      peers.push_back(tp::match_target(*st.tx_reader));
      peers.push_back(tp::match_target(*st.rx_writer));
    }
    const bool matched = wait_for_peers(std::move(peers));
    if (!matched) return interrupted() ? 0 : 1;
    stage_.open_files();
    status().publish(hannibal_msg_HEALTH_READY, 0.0);
    spdlog::info("ready: {} bit/s, duty cap {}, frame {} bits = {} us", s.bus.bitrate_bps,
                 s.bus.duty_cap, bus::kFrameBits,
                 static_cast<double>(stage_.model().frame_duration_ns()) / 1000.0);
    if (!wait_for_start(server_)) return finish(false);
    return finish(server_.run(*this));
  }

  // The delivery batch of tick k (built by the stage at the start of the tick).
  void send(std::uint32_t k, const ls::NodeSet& to) noexcept override {
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      if (!to[n]) continue;
      Streams& st = nodes_[n];
      if (st.built_for != k) {
        const auto frames = stage_.deliveries(static_cast<md::NodeId>(n));
        std::uint32_t len = 0;
        for (const md::BusFrame& d : frames) {
          if (const auto status = to_idl(d.status)) {
            st.out_frames[len++] = hannibal_msg_BusFrame{d.src, d.dst, d.wire, d.value, *status};
          }
        }
        st.out.frames._length = len;
        st.out.tick = k;
        st.built_for = k;
      }
      const dds_return_t rc = st.rx_writer->write(st.out);
      if (rc < 0) spdlog::warn("tick {}: delivery write failed: {}", k, tp::dds_error_text(rc));
    }
  }

  // Lockstep: the batch of tick k of an expected node, queued at t(k). Realtime: every
  // batch, queued when it arrives (here: the current tick's time); one of tick k or before
  // is the node's answer for tick k, as physics counts its commands.
  void receive(std::uint32_t k, ls::TickBarrier& barrier, bool realtime) noexcept override {
    const double t = server_.t_of(k);
    for (std::size_t n = 0; n < md::kNodeCount; ++n) {
      const auto node = static_cast<md::NodeId>(n);
      nodes_[n].tx_reader->take(
          [&](const hannibal_msg_BusTransmitBatch& b, const dds_sample_info_t&) {
            if (refused_.refuse(cl::check_transmit_batch(b, node, ticks_), "transmit batch"))
              return;
            if (realtime) {
              submit(node, std::max(t, b.sim_time), b);
              if (b.tick <= k) barrier.arrive(n, k);
              return;
            }
            if (b.tick != k || barrier.has_arrived(n) || !barrier.accepts(n))
              return;  // stale, a resend, or away
            barrier.arrive(n, k);
            submit(node, t, b);
          });
    }
  }

  void progress(std::uint32_t k) noexcept override {
    const bus::Stats& st = stage_.model().stats();
    status().sample().bus_utilization = st.utilization;  // since the start
    status().publish(hannibal_msg_HEALTH_RUNNING, server_.t_of(k));
  }

 private:
  struct Streams {
    std::unique_ptr<tp::Topic<hannibal_msg_BusTransmitBatch>> tx_topic;
    std::unique_ptr<tp::Reader<hannibal_msg_BusTransmitBatch>> tx_reader;
    std::unique_ptr<tp::Topic<hannibal_msg_BusDeliveryBatch>> rx_topic;
    std::unique_ptr<tp::Writer<hannibal_msg_BusDeliveryBatch>> rx_writer;
    hannibal_msg_BusDeliveryBatch out{};
    std::array<hannibal_msg_BusFrame, hannibal_msg_MAX_FRAMES_PER_BATCH> out_frames{};
    std::uint32_t built_for = UINT32_MAX;
  };

  void submit(md::NodeId node, double t, const hannibal_msg_BusTransmitBatch& b) noexcept {
    std::array<md::BusFrame, md::kMaxFramesPerTick> frames{};
    std::size_t count = 0;
    for (std::uint32_t i = 0; i < b.frames._length && count < frames.size(); ++i) {
      const hannibal_msg_BusFrame& f = b.frames._buffer[i];
      frames[count++] = md::BusFrame{node, f.dst, f.wire, f.value, md::FrameStatus::queued};
    }
    stage_.accept(node, t, {frames.data(), count});
  }

  int finish(bool complete) {
    stage_.finish(
        complete,
        {{"deadline_misses", server_.deadline_misses()},
         {"refused_batches", refused_.count()},
         {"injected_faults", hannibal::lockstep::injected_faults_json(server_.injected_faults())}});
    const bus::Stats& st = stage_.model().stats();
    spdlog::info(
        "{}: {} frames, utilisation {:.4f}, {} NACKed, {} dropped, latency p50 {:.0f} us p99 "
        "{:.0f} us",
        complete ? "done" : "stopped", st.frames, st.utilization, st.nacked, st.dropped,
        st.latency.p50_us, st.latency.p99_us);
    status().sample().bus_utilization = st.utilization;
    status().publish(complete ? hannibal_msg_HEALTH_DONE : hannibal_msg_HEALTH_FAILED,
                     stage_.model().now());
    // Wait (bounded) for STOP so that late samples of the nodes do not block them.
    hold_until_stop(std::chrono::seconds(10), [&] {
      for (auto& node : nodes_)
        node.tx_reader->take([](const hannibal_msg_BusTransmitBatch&, const dds_sample_info_t&) {});
    });
    return 0;
  }

  bus::BusStage stage_;
  ls::LockstepServer server_;
  cl::TickRange ticks_;
  cl::RefusedSamples refused_;  // transmit batches that failed their check
  std::array<Streams, md::kNodeCount> nodes_;
};

}  // namespace

int main(int argc, char** argv) {
  return cl::run_process_main(
      argc, argv,
      {.description = "bus_emulator: Hannibal's I2C bus between the controller processes",
       .name = "bus"},
      [](const cl::ProcessArgs& a, const sc::Scenario& s, tp::ShutdownSignal& shutdown) {
        BusProcess process(s, a.domain, a.run_dir, shutdown);
        return process.run(s);
      });
}
