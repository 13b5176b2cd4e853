// Checks of the samples that cross a process boundary, before anything uses them: a value
// from a misbehaving or hostile participant is counted and refused, never cast and used.
// Run-time faults (RunControl) are checked by cluster/control.hpp with the scenario's own
// validator; the frames a node queues are checked by the bus model (status `rejected`).
// Everything here is noexcept and allocation-free (it runs per sample).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "hannibal.h"
#include "hannibal/model/bus_frame.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::cluster {

enum class SampleFault : std::uint8_t {
  none,
  wrong_node,    // keyed for another node, or a node id that does not exist
  bad_tick,      // after the run's last tick, or a sim time that is not the tick's
  not_finite,    // NaN or infinity
  out_of_range,  // outside the channel's 16-bit grid or the field's range
  bad_status,    // a frame status outside the enum, or one a receiver never gets
  bad_address,   // a frame from a non-node, or to someone other than the receiver
  bad_kind,      // a control kind this reader does not take
  bad_time,      // a control time other than the one the kind takes
  bad_source,    // a drive sample without a sender name (is_drive_source)
};
std::string_view to_string(SampleFault f) noexcept;

// What the run's clock allows: ticks 0..last_tick of tick_s each.
struct TickRange {
  std::uint32_t last_tick = 0;
  double tick_s = 0.01;
};

inline TickRange tick_range(const scenario::Scenario& s) noexcept {
  return {scenario::last_tick(s), s.controller.tick_ms / 1000.0};
}

// Counts the samples a process refuses and logs the first few (then only counts).
class RefusedSamples {
 public:
  // True (and counted) if `why` is a fault.
  bool refuse(SampleFault why, std::string_view what) noexcept;
  std::uint64_t count() const noexcept { return count_; }

 private:
  std::uint64_t count_ = 0;
};

// The wire status as the frame status; a value outside the enum is refused, never cast.
std::optional<model::FrameStatus> frame_status_of(const hannibal_msg_FrameStatus& s) noexcept;

// Sensor frames from physics for `node`: its own key, a tick of the run whose sim time is
// the tick's, every value finite and inside its channel's grid (model/sensor_scale.hpp).
SampleFault check_sensor_frame(const hannibal_msg_LegSensorFrame& f, model::NodeId node,
                               const TickRange& ticks) noexcept;
SampleFault check_sensor_frame(const hannibal_msg_BodySensorFrame& f, model::NodeId node,
                               const TickRange& ticks) noexcept;

// A delivery batch for `receiver`: its key and a tick of the run.
SampleFault check_delivery_batch(const hannibal_msg_BusDeliveryBatch& b, model::NodeId receiver,
                                 const TickRange& ticks) noexcept;
// One frame of it: from a node to the receiver (or the broadcast), with a status a
// receiver gets (delivered, corrupted, duplicate, or NACKed back to its sender).
std::optional<model::BusFrame> delivered_frame(const hannibal_msg_BusFrame& f,
                                               model::NodeId receiver, SampleFault& why) noexcept;

// Commands from a controller to physics: its own key, a tick of the run, finite servo
// values (their ranges are the World's to check: it counts what it refuses), and a report
// tick no later than the command's.
SampleFault check_command(const hannibal_msg_LegCommand& c, model::NodeId node,
                          const TickRange& ticks) noexcept;
SampleFault check_command(const hannibal_msg_BodyCommand& c, const TickRange& ticks) noexcept;

// A controller's telemetry report: its own key, a tick of the run, values in range (clock
// 0..kMaxClock, stages 0..kMaxClock, recovery 0 or 1).
inline constexpr int kMaxClock = 64;
SampleFault check_report(const hannibal_msg_ControllerReport& r, model::NodeId node,
                         const TickRange& ticks) noexcept;

// A transmit batch from `sender` to the bus: its key and a tick of the run (the frames are
// the bus model's to check).
SampleFault check_transmit_batch(const hannibal_msg_BusTransmitBatch& b, model::NodeId sender,
                                 const TickRange& ticks) noexcept;

// Sender names of drive samples (the source column of commands.csv): 1..31 of a-z, 0-9,
// '_', '-'.
inline constexpr std::size_t kMaxDriveSource = 31;
bool is_drive_source(std::string_view source) noexcept;

// A drive sample (hannibal drive, the viewer) as the change the body applies: one of
// CONTROL_GAIT, CONTROL_TURN, CONTROL_DIRECTION, addressed to the body, t 0, a gait or
// direction that names one, a finite turn in [-1, 1] (returned rounded to the digits
// scenario.yaml keeps, so that the run replays from it), and a sender name in `text`.
struct DriveSetting {
  scenario::Command change;  // exactly one field set; t unused
  std::array<char, kMaxDriveSource + 1> source{};
  std::string_view source_name() const noexcept { return source.data(); }
};
std::optional<DriveSetting> drive_setting(const hannibal_msg_RunControl& c,
                                          SampleFault& why) noexcept;

// A status heartbeat's health; nullopt for a value outside the enum (and for a node id that
// is neither a controller, physics nor the bus).
std::optional<hannibal_msg_Health> health_of(const hannibal_msg_Status& s) noexcept;

}  // namespace hannibal::cluster
