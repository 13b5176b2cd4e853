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

// A joint's target register value in rad, rad, m (io.hpp joint_targets, one joint).
double joint_target(std::size_t joint, bl::Value v) noexcept {
  LegTargetValues values{};
  values[joint] = v;  // joint < 3: the wire's message class says so
  return joint_targets(values)[joint];
}

}  // namespace

SatelliteSchedule satellite_schedule(const ControllerParams& params, double satellite_period_s,
                                     double bitrate_bps, double duty_cap,
                                     double duty_window_s) noexcept {
  SatelliteSchedule s;
  s.period_ticks = std::max<std::uint32_t>(
      1, static_cast<std::uint32_t>(std::llround(satellite_period_s / params.tick_s)));
  const double readings_s =
      static_cast<double>(md::kNumLegs * md::kSensorChannels * kSatelliteFrameBits) / bitrate_bps;
  const auto offset = static_cast<std::uint32_t>(std::ceil(readings_s / params.tick_s - 1e-9));
  s.target_offset_ticks = std::min(offset, s.period_ticks - 1);
  const double period_s = static_cast<double>(s.period_ticks) * params.tick_s;
  const double exchange_frames =
      static_cast<double>(md::kNumLegs * (md::kSensorChannels + md::kTargetJoints)) *
      std::max(1.0, duty_window_s / period_s);
  // A tripod's three feet land together.
  constexpr int kLandingAtOnce = md::kNumLegs / 2;
  const double touchdown_frames = static_cast<double>(kLandingAtOnce) *
                                  static_cast<double>(LegSatellite::kContactChannels.size());
  s.touchdown_frames = (exchange_frames + touchdown_frames) * kSatelliteFrameBits / bitrate_bps <=
                       duty_cap * duty_window_s;
  return s;
}

SatelliteSchedule satellite_schedule(const ControllerParams& params,
                                     const scenario::Scenario& s) noexcept {
  return satellite_schedule(params, s.satellite_period_ms / 1000.0, s.bus.bitrate_bps,
                            s.bus.duty_cap, s.bus.duty_window_ms / 1000.0);
}

LegSatellite::LegSatellite(const ControllerParams& params, std::string_view leg,
                           SatelliteSchedule schedule)
    : params_(params),
      node_(md::node_from_name(leg).value_or(kBroadcastNode)),
      schedule_(schedule),
      ankle_on_(to_value(params.contact_ankle_m, units::kAnkle)),
      ankle_off_(to_value(params.contact_ankle_m * ControllerParams::kContactReleaseFraction,
                          units::kAnkle)) {}

void LegSatellite::reset() noexcept {
  have_target_ = {};
  target_ = {};
  sampled_tick_ = {};
  step_ = {};
  command_ = {};
  stopped_ = {};
  touching_ = false;
  lifted_at_ = kNever;
  event_sent_ = false;
}

LegCommandOut LegSatellite::step(std::uint32_t tick, const LegReadings& r,
                                 std::span<const BusFrame> delivered) noexcept {
  // Local touch-down detection: the ankle, on the ground-contact sensor's threshold and
  // hysteresis (the touch-down's frames carry the ankle, so the master's sensor sees it too),
  // after the foot was off the ground for at least a period (a swing: a supporting foot's
  // ankle that flickers as the load shifts is no touch-down).
  const LegSensorValues v = sensor_values(r);
  const bool was_touching = touching_;
  const bl::Value ankle = v[kAnkleChannel];
  touching_ = ankle > (was_touching ? ankle_off_ : ankle_on_);
  if (was_touching && !touching_) lifted_at_ = tick;
  const bool touched_down = touching_ && !was_touching && lifted_at_ != kNever &&
                            tick - lifted_at_ >= schedule_.period_ticks;

  const std::array<double, 3> here{r.lift, r.swing, r.extension};
  for (std::size_t j = 0; j < 3; ++j) {
    if (!have_target_[j]) command_[j] = here[j];
  }
  for (const BusFrame& f : delivered) {
    if (!md::carries_data(f.status)) {
      nacks_ += f.status == md::FrameStatus::nacked ? 1 : 0;
      continue;
    }
    if (f.src != md::kBodyNode || md::message_class(f.wire) != md::MessageClass::command) continue;
    const std::size_t j = f.wire - md::kTargetWire;
    const double value = joint_target(j, static_cast<bl::Value>(f.value));
    // The master computed it at the last tick its targets were due; along its last step, it
    // expects the joint one period later at `goal`. The satellite ramps there from where it
    // commands the joint now (no jump back when the last step was carried on too far).
    const std::uint32_t sampled = schedule_.last_targets_tick(tick);
    // Per period: after a lost target frame the last one is two periods old.
    const double step = have_target_[j] && sampled > sampled_tick_[j]
                            ? (value - target_[j]) * static_cast<double>(schedule_.period_ticks) /
                                  static_cast<double>(sampled - sampled_tick_[j])
                            : 0.0;
    target_[j] = value;
    sampled_tick_[j] = sampled;
    step_[j] = step;
    from_[j] = command_[j];
    from_tick_[j] = tick;
    goal_tick_[j] = sampled + schedule_.period_ticks;
    have_target_[j] = true;
    stopped_[j] = false;
  }
  LegCommandOut out;
  // The local servo loop (§2.4): every tick towards the master's trajectory, ramped to where
  // its last step leads a period after it was computed and carried on along it until the next
  // targets come (at most kMaxCarryPeriods); a joint with no target yet holds where it is. A
  // foot that touches down stops where it is until the next targets: the master had not seen
  // the touch-down when it sent them, and carrying them on would push the foot into the ground.
  const double period = static_cast<double>(schedule_.period_ticks);
  for (std::size_t j = 0; j < 3; ++j) {
    if (touched_down) stopped_[j] = true;
    if (have_target_[j] && !stopped_[j]) {
      const double goal = target_[j] + step_[j];
      if (tick < goal_tick_[j]) {
        const double u = static_cast<double>(tick - from_tick_[j]) /
                         static_cast<double>(goal_tick_[j] - from_tick_[j]);
        command_[j] = from_[j] + (goal - from_[j]) * u;
      } else {
        const double beyond =
            std::min(kMaxCarryPeriods - 1.0, static_cast<double>(tick - goal_tick_[j]) / period);
        command_[j] = goal + step_[j] * beyond;
      }
    }
    out.target[j] = command_[j];
    out.max_velocity[j] = params_.model.limits(j).max_velocity;
    out.max_force[j] = params_.model.limits(j).max_force;
  }

  tx_count_ = 0;
  const auto send_reading = [&](std::size_t i) {
    tx_[tx_count_++] =
        BusFrame{node_, md::kBodyNode, static_cast<std::uint16_t>(md::kSensorWire + i),
                 static_cast<std::uint16_t>(v[i]), md::FrameStatus::queued};
  };
  if (schedule_.sensors_due(tick)) {
    event_sent_ = false;
    for (std::size_t i = 0; i < v.size(); ++i) send_reading(i);
  } else if (touched_down && !event_sent_ && schedule_.touchdown_frames) {
    // A touch-down between the periodic readings: the contact channels go at once (at most
    // once a period), so that the master's step agent knows before the stage ends.
    event_sent_ = true;
    for (const std::size_t i : kContactChannels) send_reading(i);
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
