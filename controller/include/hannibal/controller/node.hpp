// One host's controller as a unit: its built network, its context, and the per-tick glue
// (sensors in, bus messages in and out, servo targets out). The leg and body processes and
// the in-process mode all step hosts through these, so they compute the same thing.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/io.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/model/bus_frame.hpp"

namespace hannibal::controller {

// A message as the bus carries it (model/bus_frame.hpp): the wire id is the network's bus
// port.
using model::BusFrame;
inline constexpr std::size_t kMaxMessagesPerTick = model::kMaxFramesPerTick;
// How many times a host resends a message the bus did not acknowledge, on the wires that
// ask for it (behavior::WireOptions::resend_unacknowledged), before it gives up until its
// network sends that wire again.
inline constexpr std::uint8_t kMaxResends = 3;

class HostNode {
 public:
  // Builds the network of `host` ("body", "L1".."R3"); throws behavior::WiringError.
  HostNode(const ControllerParams& params, std::string host);
  // Forgets all state (a restarted process starts from scratch); the wire faults whose
  // time has come apply again at the next step, as in a restarted process.
  void reset() {
    ctx_ = net_.make_context();
    wire_faults_.rewind();
    resends_.fill(kMaxResends);  // nothing to resend until the network sends again
  }
  // A wire fault sent at run time (the control topic); false if this host does not run
  // the wire's source (the host that does applies it).
  bool add_wire_fault(const scenario::Fault& f) { return wire_faults_.add(net_, f); }
  const WireFaultSchedule& wire_faults() const noexcept { return wire_faults_; }

  const behavior::Network& network() const noexcept { return net_; }
  const behavior::Context& context() const noexcept { return ctx_; }
  std::uint8_t node() const noexcept { return node_; }
  const std::string& host() const noexcept { return host_; }
  // Messages written in the last step, in bus form.
  std::span<const BusFrame> transmit() const noexcept { return {tx_.data(), tx_count_}; }
  std::uint64_t faults() const noexcept { return faults_; }
  // Frames the bus handed back because nobody acknowledged them (never seen as data).
  std::uint64_t nacks() const noexcept { return nacks_; }
  // Of those, the ones sent again (their wire asks for it, kMaxResends at most).
  std::uint64_t resent() const noexcept { return resent_; }

 protected:
  // Steps the network to `sim_time` (its clock follows sim time exactly) with the given
  // sensors and the frames the bus delivered; only frames that carry data reach the
  // network (a NACK is the bus telling the sender, not a message).
  void step(double sim_time, std::span<const BusFrame> delivered,
            std::span<const behavior::SensorInput> sensors) noexcept;

  ControllerParams params_;
  std::string host_;
  std::uint8_t node_;
  behavior::Network net_;
  behavior::Context ctx_;
  HostMap hosts_;
  WireFaultSchedule wire_faults_;

 private:
  std::array<behavior::BusMessage, kMaxMessagesPerTick> inbox_{};
  bool sent_anew(std::uint16_t wire) const noexcept;

  std::array<BusFrame, kMaxMessagesPerTick> tx_{};
  std::size_t tx_count_ = 0;
  // This step's NACKed frames of wires that are resent; per bus port the message the
  // network sent last on it (only that one is resent: a NACK of an older message that
  // waited on the bus, or one that names another value, is not) and how often it was.
  std::array<BusFrame, kMaxMessagesPerTick> unacknowledged_{};
  std::size_t unacknowledged_count_ = 0;
  std::array<std::uint8_t, model::kFirstSatelliteWire> resends_{};
  std::array<BusFrame, model::kFirstSatelliteWire> last_sent_{};
  std::uint64_t faults_ = 0;
  std::uint64_t nacks_ = 0;
  std::uint64_t resent_ = 0;
};

struct LegCommandOut {
  std::array<double, 3> target{};  // lift, swing, extension
  std::array<double, 3> max_velocity{};
  std::array<double, 3> max_force{};
  int clock = 0;
  bool recovery = false;
  std::uint16_t behaviours = 0;  // active behaviours, bits of kBehaviours
};

class LegNode : public HostNode {
 public:
  LegNode(const ControllerParams& params, const std::string& leg);
  LegCommandOut step(double sim_time, const LegReadings& readings,
                     std::span<const BusFrame> delivered) noexcept;

 private:
  LegIo io_;
};

struct BodyCommandOut {
  double spine_target = 0.0;
  double spine_max_velocity = 0.0;
  double spine_max_force = 0.0;
  int stages = 0;
  std::uint16_t behaviours = 0;  // active behaviours, bits of kBehaviours
};

struct BodyCommands {
  std::optional<int> m;
  std::optional<int> direction;
  std::optional<double> turn;
};

class BodyNode : public HostNode {
 public:
  explicit BodyNode(const ControllerParams& params);
  BodyCommandOut step(double sim_time, const BodyReadings& readings, const BodyCommands& commands,
                      std::span<const BusFrame> delivered) noexcept;

 private:
  BodyIo io_;
};

}  // namespace hannibal::controller
