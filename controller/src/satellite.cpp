#include "hannibal/controller/satellite.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace hannibal::controller {

namespace bl = hannibal::behavior;
namespace md = hannibal::model;

namespace {

template <std::size_t... I>
std::array<LegIo, md::kNumLegs> leg_ios(const bl::Network& net,
                                        std::index_sequence<I...> /*legs*/) {
  return {LegIo(net, md::kLegNames[I])...};
}

}  // namespace

SatelliteSchedule satellite_schedule(const ControllerParams& params, double satellite_period_s,
                                     double bitrate_bps) noexcept {
  SatelliteSchedule s;
  s.period_ticks = std::max<std::uint32_t>(
      1, static_cast<std::uint32_t>(std::llround(satellite_period_s / params.tick_s)));
  const double readings_s =
      static_cast<double>(md::kNumLegs * md::kSensorChannels * kSatelliteFrameBits) / bitrate_bps;
  const auto offset = static_cast<std::uint32_t>(std::ceil(readings_s / params.tick_s - 1e-9));
  s.target_offset_ticks = std::min(offset, s.period_ticks - 1);
  return s;
}

LegSatellite::LegSatellite(const ControllerParams& params, std::string_view leg,
                           SatelliteSchedule schedule)
    : params_(params),
      node_(md::node_from_name(leg).value_or(kBroadcastNode)),
      schedule_(schedule) {}

void LegSatellite::reset() noexcept {
  have_target_ = {};
  targets_ = {};
  previous_ = {};
}

LegCommandOut LegSatellite::step(std::uint32_t tick, const LegReadings& r,
                                 std::span<const BusFrame> delivered) noexcept {
  for (const BusFrame& f : delivered) {
    if (!md::carries_data(f.status)) {
      nacks_ += f.status == md::FrameStatus::nacked ? 1 : 0;
      continue;
    }
    if (f.src != md::kBodyNode || md::message_class(f.wire) != md::MessageClass::command) continue;
    const std::size_t j = f.wire - md::kTargetWire;
    previous_[j] = have_target_[j] ? targets_[j] : static_cast<bl::Value>(f.value);
    targets_[j] = static_cast<bl::Value>(f.value);
    have_target_[j] = true;
    arrived_[j] = tick;
  }
  LegCommandOut out;
  // The local servo loop (§2.4): every tick towards the latest target, carried on along the
  // master's last step for up to one period (the master's trajectory between its samples);
  // a joint with no target yet holds where it is.
  const std::array<double, 3> target = joint_targets(targets_);
  const std::array<double, 3> before = joint_targets(previous_);
  const std::array<double, 3> here{r.lift, r.swing, r.extension};
  for (std::size_t j = 0; j < 3; ++j) {
    const double ahead = std::min(
        1.0, static_cast<double>(tick - arrived_[j]) / static_cast<double>(schedule_.period_ticks));
    out.target[j] = have_target_[j] ? target[j] + (target[j] - before[j]) * ahead : here[j];
    out.max_velocity[j] = params_.model.limits(j).max_velocity;
    out.max_force[j] = params_.model.limits(j).max_force;
  }
  tx_count_ = 0;
  if (schedule_.sensors_due(tick)) {
    const LegSensorValues v = sensor_values(r);
    for (std::size_t i = 0; i < v.size(); ++i) {
      tx_[tx_count_++] =
          BusFrame{node_, md::kBodyNode, static_cast<std::uint16_t>(md::kSensorWire + i),
                   static_cast<std::uint16_t>(v[i]), md::FrameStatus::queued};
    }
  }
  return out;
}

CentralMaster::CentralMaster(const ControllerParams& params, SatelliteSchedule schedule)
    : params_(params),
      schedule_(schedule),
      net_(build_centralised(params, bl::CrossHostWires::immediate)),
      ctx_(net_.make_context()),
      wire_faults_(net_, params_.wire_faults, params_.seed),
      body_io_(net_),
      leg_io_(leg_ios(net_, std::make_index_sequence<md::kNumLegs>{})) {}

void CentralMaster::reset() noexcept {
  ctx_ = net_.make_context();
  wire_faults_.rewind();
  readings_ = {};
  received_ = {};
}

BodyCommandOut CentralMaster::step(std::uint32_t tick, double sim_time, const BodyReadings& r,
                                   const BodyCommands& c,
                                   std::span<const BusFrame> delivered) noexcept {
  // Readings replace the last ones the master got; a channel not heard from again keeps it.
  for (const BusFrame& f : delivered) {
    if (!md::carries_data(f.status)) {
      nacks_ += f.status == md::FrameStatus::nacked ? 1 : 0;
      continue;
    }
    if (!md::is_node(f.src) || f.src == md::kBodyNode ||
        md::message_class(f.wire) != md::MessageClass::sensor)
      continue;
    const std::size_t leg = f.src - 1U;
    const std::size_t ch = f.wire - md::kSensorWire;
    readings_[leg][ch] = static_cast<bl::Value>(f.value);
    received_[leg] |= 1U << ch;
  }
  std::size_t n = 0;
  for (const bl::SensorInput& in : body_io_.with_commands(r, c.m, c.direction, c.turn))
    inputs_[n++] = in;
  for (std::size_t i = 0; i < leg_io_.size(); ++i) {
    for (const bl::SensorInput& in : leg_io_[i].sensors(readings_[i], received_[i]))
      inputs_[n++] = in;
  }
  wire_faults_.apply_due(net_, ctx_, sim_time);
  const bl::Duration dt = bl::seconds(sim_time) - ctx_.time();
  const bl::StepReport rep = net_.step(ctx_, dt.count() > 0 ? dt : bl::Duration::zero(),
                                       {.bus = {}, .sensors = {inputs_.data(), n}});
  faults_ += rep.counters.faults;

  tx_count_ = 0;
  if (schedule_.targets_due(tick)) {
    for (std::size_t i = 0; i < leg_io_.size(); ++i) {
      if (!leg_io_[i].has_targets(ctx_)) continue;
      const LegTargetValues v = leg_io_[i].target_values(ctx_);
      for (std::size_t j = 0; j < v.size(); ++j) {
        tx_[tx_count_++] = BusFrame{md::kBodyNode, md::leg_node(static_cast<int>(i)),
                                    static_cast<std::uint16_t>(md::kTargetWire + j),
                                    static_cast<std::uint16_t>(v[j]), md::FrameStatus::queued};
      }
    }
  }
  BodyCommandOut out;
  out.spine_target = body_io_.spine_target(ctx_);
  out.spine_max_velocity = params_.model.spine.max_velocity;
  out.spine_max_force = params_.model.spine.max_force;
  out.stages = body_io_.stages(ctx_);
  out.behaviours = body_io_.behaviours(ctx_);
  return out;
}

LegTargets CentralMaster::leg_state(int leg) const noexcept {
  return leg_io_[static_cast<std::size_t>(leg)].targets(ctx_);
}

}  // namespace hannibal::controller
