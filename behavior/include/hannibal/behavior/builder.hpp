// NetworkBuilder: the definition of a network (AFSM instances, behaviours and layers,
// sensors, actuators, suppressors, inhibitors, wires, hosts). build() checks the wiring
// and returns an immutable Network.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hannibal/behavior/afsm.hpp"
#include "hannibal/behavior/types.hpp"

namespace hannibal::behavior {

class Network;

inline constexpr const char* kDefaultHost = "main";

struct AfsmOptions {
  std::string host = kDefaultHost;  ///< processor that runs the AFSM
  std::string behavior{};           ///< owning behaviour or agent ("" = none, always runs)
  std::string layer{};              ///< layer when there is no behaviour (else the behaviour's)
  std::vector<std::pair<std::string, std::int32_t>> params{};  ///< overrides of type params
};

/// Behavior Language activation (paper fig. 9):
///   activation = clamp(received-activation, received_min, received_max) + constant
///   active     = activation >= threshold, or the last tick where that held is less than
///                `continuance` ago.
/// received-activation is the sum of the messages that reached the behaviour (wires whose
/// target is the behaviour's name) during the tick, before its gate is evaluated.
struct Activation {
  std::int32_t constant = 0;
  std::int32_t received_min = -32768;
  std::int32_t received_max = 32767;
  std::int32_t threshold = 0;
  Duration continuance = Duration::zero();
};

enum class BehaviorKind : std::uint8_t { behavior, agent };

struct BehaviorOptions {
  std::string layer{};  ///< level of competence this behaviour belongs to
  BehaviorKind kind = BehaviorKind::behavior;
  Activation activation{};
};

struct SensorOptions {
  std::string host = kDefaultHost;
  std::string type{};
};

struct ActuatorOptions {
  std::string host = kDefaultHost;
  std::string type{};
  bool allow_multiple_drivers = false;
};

struct WireOptions {
  /// Deliver these connections at the start of the next tick (closing a loop here).
  bool delayed = false;
  /// When the wire reaches other hosts, send one broadcast bus message instead of one
  /// message per receiving host.
  bool broadcast = false;
  /// When a bus message of this wire is not acknowledged (lost on the bus), its sender
  /// sends it again, as an I2C master does after a NACK: for messages that count
  /// (heartbeats) or that are sent only when they change (commands), not for values that
  /// the next message soon supersedes.
  bool resend_unacknowledged = false;
};

/// How wires between two hosts that are both in the network being built are carried.
enum class CrossHostWires : std::uint8_t {
  immediate,  ///< within the tick, like any local wire (one processor, as on Hannibal)
  next_tick,  ///< at the start of the next tick: the same timing as a distributed build
              ///< whose caller delivers each tick's transmit list at the next tick
};

/// Whether the tick prefetches the data of the AFSMs about to run. It pays off once the
/// state no longer fits in the caches; the result of a tick is the same either way.
enum class Prefetch : std::uint8_t { automatic, always, never };

struct BuildOptions {
  /// Hosts whose AFSMs this network runs; empty = every host (the whole robot).
  std::vector<std::string> hosts{};
  CrossHostWires cross_host = CrossHostWires::immediate;
  Prefetch prefetch = Prefetch::automatic;  ///< automatic: from 20 000 AFSMs up
};

/// Declares a network. Names are global: AFSMs, behaviours, sensors, actuators,
/// suppressors and inhibitors share one namespace. Ports are named "afsm.port" (the AFSM
/// name is everything before the last '.'). Wires are named after their source.
/// Declarations are order-independent: build() sorts everything by name, so two builders
/// with the same declarations in any order produce identical networks.
class NetworkBuilder {
 public:
  NetworkBuilder();
  ~NetworkBuilder();
  NetworkBuilder(NetworkBuilder&& other) noexcept;
  NetworkBuilder& operator=(NetworkBuilder&& other) noexcept;
  NetworkBuilder(const NetworkBuilder&) = delete;
  NetworkBuilder& operator=(const NetworkBuilder&) = delete;

  /// An AFSM instance of `type`. Instances sharing a type share its rules.
  NetworkBuilder& afsm(std::string name, std::shared_ptr<const AfsmType> type,
                       AfsmOptions opts = {});
  NetworkBuilder& afsm(std::string name, const AfsmType& type, AfsmOptions opts = {});

  NetworkBuilder& behavior(std::string name, BehaviorOptions opts = {});

  /// External input (a physical sensor): its value is injected with StepInputs::sensors.
  NetworkBuilder& sensor(std::string name, SensorOptions opts = {});
  /// External output (an actuator command): a register read with Context::value().
  NetworkBuilder& actuator(std::string name, ActuatorOptions opts = {});

  /// A suppressor node `name` placed on the line feeding `on`: an input port ("afsm.port"),
  /// an actuator, or another suppressor (then `on` dominates this one). A message on a
  /// wire into `name` replaces the normal input for `period`: normal messages are dropped
  /// on every tick whose time is < (time of the last suppressing message + period).
  NetworkBuilder& suppressor(std::string name, std::string on, Duration period);
  /// An inhibitor node `name` on output `on` ("afsm.port" or a sensor). A message on a
  /// wire into `name` blocks the output on every tick whose time is < (time of the last
  /// inhibiting message + period). Several inhibitors may sit on one output.
  NetworkBuilder& inhibitor(std::string name, std::string on, Duration period);

  /// A wire from an output ("afsm.port" or a sensor) to inputs, actuators, suppressors,
  /// inhibitors or behaviours (activation). Several connect() calls with one source extend
  /// the same wire.
  NetworkBuilder& connect(std::string from, std::string to, WireOptions opts = {});
  NetworkBuilder& connect(const std::string& from, std::initializer_list<std::string> to,
                          WireOptions opts = {});

  /// Checks the wiring and compiles. Throws WiringError.
  [[nodiscard]] Network build(const BuildOptions& opts = {}) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hannibal::behavior
