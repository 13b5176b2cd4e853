// The centralised hosting, as Hannibal was built (paper §2.4): the whole behaviour network
// runs on the master (the body's node, address 0x10), and each leg's processor is a
// satellite that, every satellite period, sends its six sensor readings to the master over
// the bus (one 16-bit value per frame) and servos its joints locally to the latest targets
// the master sent back. Wire ids and the frame count: model/bus_frame.hpp,
// docs/contracts.md §7.5. The leg and body processes and the in-process mode step these
// classes, so the cluster and in-process runs put the same frames on the bus.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/io.hpp"
#include "hannibal/controller/node.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/model/bus_frame.hpp"

namespace hannibal::controller {

// Bits of one frame on the wire, for the schedule (the frame format's home is the bus model,
// bus_emulator/types.hpp kFrameBits, above this layer; the in-process mode, which links
// both, checks at compile time that they agree).
inline constexpr int kSatelliteFrameBits = 47;

// When the two halves of the exchange go on the bus, in ticks of the period (tick % period).
struct SatelliteSchedule {
  std::uint32_t period_ticks = 10;
  // The master sends its targets this many ticks after the satellites sent their readings:
  // when, at the scenario's bit rate, all of the readings have arrived (at most period - 1).
  std::uint32_t target_offset_ticks = 2;
  // Whether a touch-down's frames (LegSatellite::kContactChannels) go between the periods: only
  // when they fit the duty cap with a period's exchange (half the legs landing at once).
  bool touchdown_frames = true;
  bool sensors_due(std::uint32_t tick) const noexcept { return tick % period_ticks == 0; }
  bool targets_due(std::uint32_t tick) const noexcept {
    return tick % period_ticks == target_offset_ticks;
  }
  // The last tick at or before `tick` at which the targets were due.
  std::uint32_t last_targets_tick(std::uint32_t tick) const noexcept {
    return tick - (tick + period_ticks - target_offset_ticks) % period_ticks;
  }
};
// The schedule of a scenario: its satellite period, the offset its bit rate needs for the
// six satellites' readings (6 x 6 frames of model's 47 bits), rounded up to whole ticks, and
// whether touch-downs fit the bus's duty cap (`duty_cap` of every `duty_window_s`). Decided
// once, at the start: a bit rate or duty cap changed by a fault at run time does not change it.
SatelliteSchedule satellite_schedule(const ControllerParams& params, double satellite_period_s,
                                     double bitrate_bps, double duty_cap,
                                     double duty_window_s) noexcept;
// The same from the scenario's satellite period and bus (what every process uses).
SatelliteSchedule satellite_schedule(const ControllerParams& params,
                                     const scenario::Scenario& s) noexcept;

// A leg satellite: sensors out every period, targets in, a servo command every tick.
class LegSatellite {
 public:
  // The channels a touch-down sends between the periods (names::kLegSensors: the lift and
  // extension pots, where the step agent measures the foothold, and the ankle, what the
  // ground-contact sensor sees first). Three frames: with the three of a tripod landing at
  // once, 54 + 9 frames in a 100 ms window at 100 kbit/s are 29.6 ms, under the 30 % cap.
  static constexpr std::size_t kAnkleChannel = 5;
  static constexpr std::array<std::size_t, 3> kContactChannels{0, 2, kAnkleChannel};
  // The master's last step is carried on for at most this many periods after it was computed
  // (the next targets come a period later; one lost, the joint stops a period on).
  static constexpr double kMaxCarryPeriods = 2.0;
  static constexpr std::uint32_t kNever = 0xFFFFFFFFU;

  LegSatellite(const ControllerParams& params, std::string_view leg, SatelliteSchedule schedule);
  void reset() noexcept;  // a restarted process knows no targets
  std::uint8_t node() const noexcept { return node_; }
  // The command for physics (the latest targets, or the joints where they are before the
  // first arrives); clock, recovery and behaviours are the master's (left 0).
  LegCommandOut step(std::uint32_t tick, const LegReadings& readings,
                     std::span<const BusFrame> delivered) noexcept;
  std::span<const BusFrame> transmit() const noexcept { return {tx_.data(), tx_count_}; }
  std::uint64_t nacks() const noexcept { return nacks_; }

 private:
  ControllerParams params_;
  std::uint8_t node_;
  SatelliteSchedule schedule_;
  // Per joint (rad, rad, m): the latest target, the tick the master computed it at, and the
  // master's step per period to it; the ramp from `from_` (at from_tick_) to target + step
  // at goal_tick_; the command now.
  std::array<double, 3> target_{};
  std::array<std::uint32_t, 3> sampled_tick_{};
  std::array<double, 3> step_{};
  std::array<double, 3> from_{};
  std::array<std::uint32_t, 3> from_tick_{};
  std::array<std::uint32_t, 3> goal_tick_{};
  std::array<double, 3> command_{};
  std::array<bool, 3> stopped_{};  // touched down since these targets came
  std::array<bool, 3> have_target_{};
  behavior::Value ankle_on_, ankle_off_;
  bool touching_ = false;
  std::uint32_t lifted_at_ = kNever;  // the tick the ankle last left the ground
  bool event_sent_ = false;           // a touch-down's readings went since the last period's
  std::array<BusFrame, model::kSensorChannels> tx_{};
  std::size_t tx_count_ = 0;
  std::uint64_t nacks_ = 0;
};

// The master: the whole network (cross-host wires within the tick), the body's sensors and
// spine locally, the legs' sensors as the satellites last sent them.
class CentralMaster {
 public:
  CentralMaster(const ControllerParams& params, SatelliteSchedule schedule);
  void reset() noexcept;
  const behavior::Network& network() const noexcept { return net_; }
  BodyCommandOut step(std::uint32_t tick, double sim_time, const BodyReadings& readings,
                      const BodyCommands& commands, std::span<const BusFrame> delivered) noexcept;
  // A leg's state after the last step, for its telemetry report.
  LegTargets leg_state(int leg) const noexcept;
  std::span<const BusFrame> transmit() const noexcept { return {tx_.data(), tx_count_}; }
  std::uint64_t faults() const noexcept { return faults_; }
  std::uint64_t nacks() const noexcept { return nacks_; }
  // Faults on behaviour wires: the master runs every wire (wire_faults.hpp).
  bool add_wire_fault(const scenario::Fault& f) { return wire_faults_.add(net_, f); }
  const WireFaultSchedule& wire_faults() const noexcept { return wire_faults_; }

 private:
  ControllerParams params_;
  SatelliteSchedule schedule_;
  behavior::Network net_;
  behavior::Context ctx_;
  WireFaultSchedule wire_faults_;
  BodyIo body_io_;
  std::array<LegIo, model::kNumLegs> leg_io_;
  std::array<LegSensorValues, model::kNumLegs> readings_{};
  std::array<unsigned, model::kNumLegs> received_{};  // bit i: channel i has arrived once
  std::array<behavior::SensorInput, 64> inputs_{};
  std::array<BusFrame, static_cast<std::size_t>(model::kNumLegs) * model::kTargetJoints> tx_{};
  std::size_t tx_count_ = 0;
  std::uint64_t faults_ = 0;
  std::uint64_t nacks_ = 0;
};

}  // namespace hannibal::controller
