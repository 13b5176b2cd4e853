#include "hannibal/cluster/sample_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>

#include <spdlog/spdlog.h>

#include "hannibal/model/sensor_scale.hpp"
#include "hannibal/scenario/validate.hpp"

namespace hannibal::cluster {

namespace {

namespace scale = model::sensor_scale;

bool tick_ok(std::uint32_t tick, const TickRange& r) noexcept {
  return tick <= r.last_tick;
}

bool sim_time_ok(std::uint32_t tick, double sim_time, const TickRange& r) noexcept {
  return std::isfinite(sim_time) &&
         std::abs(sim_time - static_cast<double>(tick) * r.tick_s) <= 0.5 * r.tick_s;
}

// A reading on a channel of this LSB: finite, and inside its grid.
SampleFault reading(double v, double lsb) noexcept {
  if (!std::isfinite(v)) return SampleFault::not_finite;
  return std::abs(v) <= scale::full_scale(lsb) ? SampleFault::none : SampleFault::out_of_range;
}

SampleFault first_fault(std::initializer_list<SampleFault> faults) noexcept {
  for (SampleFault f : faults) {
    if (f != SampleFault::none) return f;
  }
  return SampleFault::none;
}

// A wire boolean as its byte: a value other than 0 or 1 must not be read as a bool.
bool bool_byte_ok(const bool& b) noexcept {
  unsigned char byte = 0;
  std::memcpy(&byte, &b, 1);
  return byte <= 1;
}

bool all_finite(const double* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace

std::string_view to_string(SampleFault f) noexcept {
  switch (f) {
    case SampleFault::none: return "none";
    case SampleFault::wrong_node: return "wrong_node";
    case SampleFault::bad_tick: return "bad_tick";
    case SampleFault::not_finite: return "not_finite";
    case SampleFault::out_of_range: return "out_of_range";
    case SampleFault::bad_status: return "bad_status";
    case SampleFault::bad_address: return "bad_address";
    case SampleFault::bad_kind: return "bad_kind";
    case SampleFault::bad_time: return "bad_time";
    case SampleFault::bad_source: return "bad_source";
  }
  return "unknown";
}

bool RefusedSamples::refuse(SampleFault why, std::string_view what) noexcept {
  if (why == SampleFault::none) return false;
  if (count_++ < 10) spdlog::warn("{} refused: {}", what, to_string(why));
  return true;
}

std::optional<model::FrameStatus> frame_status_of(const hannibal_msg_FrameStatus& s) noexcept {
  // Read as its integer: a hostile writer can send any value, and loading an enum outside
  // its range is undefined behaviour in C++.
  std::int32_t wire = 0;
  static_assert(sizeof wire == sizeof s);
  std::memcpy(&wire, &s, sizeof wire);
  switch (wire) {
    case hannibal_msg_FRAME_QUEUED: return model::FrameStatus::queued;
    case hannibal_msg_FRAME_DELIVERED: return model::FrameStatus::delivered;
    case hannibal_msg_FRAME_NACKED: return model::FrameStatus::nacked;
    case hannibal_msg_FRAME_CORRUPTED: return model::FrameStatus::corrupted;
    case hannibal_msg_FRAME_DUPLICATE: return model::FrameStatus::duplicate;
  }
  return std::nullopt;
}

SampleFault check_sensor_frame(const hannibal_msg_LegSensorFrame& f, model::NodeId node,
                               const TickRange& ticks) noexcept {
  if (f.node != node || !model::is_leg_node(node)) return SampleFault::wrong_node;
  if (!tick_ok(f.tick, ticks) || !sim_time_ok(f.tick, f.sim_time, ticks))
    return SampleFault::bad_tick;
  return first_fault(
      {reading(f.joint_angle[0], scale::kAngle), reading(f.joint_angle[1], scale::kAngle),
       reading(f.joint_angle[2], scale::kExtension), reading(f.load_vertical, scale::kForce),
       reading(f.force_horizontal, scale::kForce), reading(f.ankle, scale::kAnkle)});
}

SampleFault check_sensor_frame(const hannibal_msg_BodySensorFrame& f, model::NodeId node,
                               const TickRange& ticks) noexcept {
  if (node != model::kBodyNode) return SampleFault::wrong_node;
  if (!tick_ok(f.tick, ticks) || !sim_time_ok(f.tick, f.sim_time, ticks))
    return SampleFault::bad_tick;
  return first_fault({reading(f.pitch, scale::kAngle), reading(f.roll, scale::kAngle),
                      reading(f.spine, scale::kAngle)});
}

SampleFault check_delivery_batch(const hannibal_msg_BusDeliveryBatch& b, model::NodeId receiver,
                                 const TickRange& ticks) noexcept {
  if (b.node != receiver || !model::is_node(receiver)) return SampleFault::wrong_node;
  return tick_ok(b.tick, ticks) ? SampleFault::none : SampleFault::bad_tick;
}

std::optional<model::BusFrame> delivered_frame(const hannibal_msg_BusFrame& f,
                                               model::NodeId receiver, SampleFault& why) noexcept {
  why = SampleFault::none;
  const std::optional<model::FrameStatus> status = frame_status_of(f.status);
  if (!status || *status == model::FrameStatus::queued) {
    why = SampleFault::bad_status;
    return std::nullopt;
  }
  // A NACK comes back to its sender; everything else goes to its destination.
  const bool addressed = *status == model::FrameStatus::nacked
                             ? f.src == receiver
                             : (f.dst == receiver || f.dst == model::kBroadcastNode);
  if (!model::is_node(f.src) || !addressed ||
      !(model::is_node(f.dst) || f.dst == model::kBroadcastNode) || f.src == f.dst ||
      f.wire > 0xFF) {
    why = SampleFault::bad_address;
    return std::nullopt;
  }
  return model::BusFrame{f.src, f.dst, f.wire, f.value, *status};
}

SampleFault check_command(const hannibal_msg_LegCommand& c, model::NodeId node,
                          const TickRange& ticks) noexcept {
  if (c.node != node || !model::is_leg_node(node)) return SampleFault::wrong_node;
  if (!tick_ok(c.tick, ticks)) return SampleFault::bad_tick;
  if (!all_finite(c.target, 3) || !all_finite(c.max_velocity, 3) || !all_finite(c.max_force, 3))
    return SampleFault::not_finite;
  if (c.report_tick > c.tick) return SampleFault::bad_tick;
  return SampleFault::none;
}

SampleFault check_command(const hannibal_msg_BodyCommand& c, const TickRange& ticks) noexcept {
  if (!tick_ok(c.tick, ticks)) return SampleFault::bad_tick;
  if (!std::isfinite(c.spine_target) || !std::isfinite(c.spine_max_velocity) ||
      !std::isfinite(c.spine_max_force))
    return SampleFault::not_finite;
  if (c.report_tick > c.tick) return SampleFault::bad_tick;
  return SampleFault::none;
}

SampleFault check_report(const hannibal_msg_ControllerReport& r, model::NodeId node,
                         const TickRange& ticks) noexcept {
  if (r.node != node || !model::is_node(node)) return SampleFault::wrong_node;
  if (!tick_ok(r.tick, ticks)) return SampleFault::bad_tick;
  if (r.clock < 0 || r.clock > kMaxClock || !bool_byte_ok(r.recovery) || r.stages_per_period < 0 ||
      r.stages_per_period > kMaxClock)
    return SampleFault::out_of_range;
  return SampleFault::none;
}

SampleFault check_transmit_batch(const hannibal_msg_BusTransmitBatch& b, model::NodeId sender,
                                 const TickRange& ticks) noexcept {
  if (b.node != sender || !model::is_node(sender)) return SampleFault::wrong_node;
  if (!tick_ok(b.tick, ticks) || !sim_time_ok(b.tick, b.sim_time, ticks))
    return SampleFault::bad_tick;
  return SampleFault::none;
}

bool is_drive_source(std::string_view source) noexcept {
  if (source.empty() || source.size() > kMaxDriveSource) return false;
  return std::all_of(source.begin(), source.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '-';
  });
}

std::optional<DriveSetting> drive_setting(const hannibal_msg_RunControl& c,
                                          SampleFault& why) noexcept {
  auto refused = [&why](SampleFault f) {
    why = f;
    return std::optional<DriveSetting>{};
  };
  why = SampleFault::none;
  // The kind as its integer: an enum loaded outside its range is undefined behaviour.
  std::int32_t kind = 0;
  static_assert(sizeof kind == sizeof c.kind);
  std::memcpy(&kind, &c.kind, sizeof kind);
  if (kind != hannibal_msg_CONTROL_GAIT && kind != hannibal_msg_CONTROL_TURN &&
      kind != hannibal_msg_CONTROL_DIRECTION)
    return refused(SampleFault::bad_kind);
  if (c.target != model::kBodyNode) return refused(SampleFault::wrong_node);
  if (c.t != 0.0) return refused(SampleFault::bad_time);  // NaN too
  const std::size_t len = strnlen(c.text, sizeof c.text);
  const std::string_view source(c.text, len);
  if (len == sizeof c.text || !is_drive_source(source)) return refused(SampleFault::bad_source);
  DriveSetting d;
  std::memcpy(d.source.data(), source.data(), source.size());
  switch (kind) {
    case hannibal_msg_CONTROL_GAIT:
      d.change.gait = scenario::gait_from(c.ivalue);
      if (!d.change.gait) return refused(SampleFault::out_of_range);
      break;
    case hannibal_msg_CONTROL_DIRECTION:
      d.change.direction = scenario::direction_from(c.ivalue);
      if (!d.change.direction) return refused(SampleFault::out_of_range);
      break;
    default:
      if (!std::isfinite(c.fvalue)) return refused(SampleFault::not_finite);
      if (std::abs(c.fvalue) > 1.0) return refused(SampleFault::out_of_range);
      d.change.turn = scenario::round_to_yaml_precision(c.fvalue);
      break;
  }
  return d;
}

std::optional<hannibal_msg_Health> health_of(const hannibal_msg_Status& s) noexcept {
  if (!model::is_node(s.node) && s.node != hannibal_msg_NODE_PHYSICS &&
      s.node != hannibal_msg_NODE_BUS)
    return std::nullopt;
  std::int32_t wire = 0;
  static_assert(sizeof wire == sizeof s.health);
  std::memcpy(&wire, &s.health, sizeof wire);
  switch (wire) {
    case hannibal_msg_HEALTH_READY: return hannibal_msg_HEALTH_READY;
    case hannibal_msg_HEALTH_RUNNING: return hannibal_msg_HEALTH_RUNNING;
    case hannibal_msg_HEALTH_DONE: return hannibal_msg_HEALTH_DONE;
    case hannibal_msg_HEALTH_FAILED: return hannibal_msg_HEALTH_FAILED;
  }
  return std::nullopt;
}

}  // namespace hannibal::cluster
