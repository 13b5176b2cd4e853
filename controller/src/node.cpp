#include "hannibal/controller/node.hpp"

namespace hannibal::controller {

namespace bl = hannibal::behavior;

HostNode::HostNode(const ControllerParams& params, std::string host)
    : params_(params),
      host_(std::move(host)),
      node_(model::node_from_name(host_).value_or(kBroadcastNode)),
      net_(build_for_host(params, host_)),
      ctx_(net_.make_context()),
      hosts_(net_),
      wire_faults_(net_, params_.wire_faults, params_.seed) {
  if (net_.bus_port_count() > model::kFirstSatelliteWire) {
    throw bl::WiringError("the network has " + std::to_string(net_.bus_port_count()) +
                          " bus ports; an I2C frame carries a one-byte wire id, and ids from " +
                          std::to_string(model::kFirstSatelliteWire) +
                          " are the satellites' (at most " +
                          std::to_string(model::kFirstSatelliteWire) + ")");
  }
  resends_.fill(kMaxResends);  // nothing sent yet, so nothing to resend
}

void HostNode::step(double sim_time, std::span<const BusFrame> delivered,
                    std::span<const bl::SensorInput> sensors) noexcept {
  std::size_t n = 0;
  unacknowledged_count_ = 0;
  for (const BusFrame& m : delivered) {
    if (n == inbox_.size()) break;
    if (!model::carries_data(m.status)) {
      if (m.status != model::FrameStatus::nacked) continue;
      ++nacks_;
      if (m.src == node_ && net_.resends_unacknowledged(m.wire) &&
          unacknowledged_count_ < unacknowledged_.size())
        unacknowledged_[unacknowledged_count_++] = m;
      continue;
    }
    inbox_[n++] = bl::BusMessage{m.wire, static_cast<bl::Value>(m.value), hosts_.host(m.src),
                                 hosts_.host(m.dst)};
  }
  if (wire_faults_.apply_due(net_, ctx_, sim_time) > 0) {
    // A fault governs every message of its wire from its onset: what the wire sent before
    // (a cut wire sends nothing, a stuck one another value) is not sent again past it.
    for (std::size_t p = 0; p < resends_.size() && p < net_.bus_port_count(); ++p)
      if (net_.bus_port_faulted(ctx_, static_cast<bl::BusPortId>(p))) resends_[p] = kMaxResends;
  }
  const bl::Duration dt = bl::seconds(sim_time) - ctx_.time();
  const bl::StepReport rep = net_.step(ctx_, dt.count() > 0 ? dt : bl::Duration::zero(),
                                       {.bus = {inbox_.data(), n}, .sensors = sensors});
  faults_ += rep.counters.faults;
  tx_count_ = 0;
  for (const bl::BusMessage& m : ctx_.transmit()) {
    if (tx_count_ == tx_.size()) break;
    tx_[tx_count_++] = BusFrame{node_, hosts_.node(m.dst), m.port,
                                static_cast<std::uint16_t>(m.value), model::FrameStatus::queued};
    if (m.port < resends_.size()) {
      resends_[m.port] = 0;
      last_sent_[m.port] = tx_[tx_count_ - 1];
    }
  }
  // After the network's own messages; a wire it sent anew this step has superseded the
  // unacknowledged message (its count was reset just now, and the old value is stale).
  for (std::size_t i = 0; i < unacknowledged_count_ && tx_count_ < tx_.size(); ++i) {
    const BusFrame& m = unacknowledged_[i];
    if (m.wire >= resends_.size() || resends_[m.wire] >= kMaxResends) continue;
    const BusFrame& last = last_sent_[m.wire];
    if (last.value != m.value || last.dst != m.dst || sent_anew(m.wire)) continue;
    ++resends_[m.wire];
    ++resent_;
    tx_[tx_count_++] = BusFrame{node_, m.dst, m.wire, m.value, model::FrameStatus::queued};
  }
}

bool HostNode::sent_anew(std::uint16_t wire) const noexcept {
  for (std::size_t i = 0; i < tx_count_; ++i)
    if (tx_[i].wire == wire) return true;
  return false;
}

LegNode::LegNode(const ControllerParams& params, const std::string& leg)
    : HostNode(params, leg), io_(net_, leg) {}

LegCommandOut LegNode::step(double sim_time, const LegReadings& r,
                            std::span<const BusFrame> delivered) noexcept {
  HostNode::step(sim_time, delivered, io_.sensors(r));
  LegCommandOut out;
  const LegTargets t = io_.targets(ctx_);
  if (io_.has_targets(ctx_)) {
    out.target = {t.lift, t.swing, t.extension};
  } else {
    out.target = {r.lift, r.swing, r.extension};  // before the servo has spoken: hold
  }
  for (std::size_t j = 0; j < 3; ++j) {
    out.max_velocity[j] = params_.model.limits(j).max_velocity;
    out.max_force[j] = params_.model.limits(j).max_force;
  }
  out.clock = t.clock;
  out.recovery = t.recovery;
  out.behaviours = t.behaviours;
  return out;
}

BodyNode::BodyNode(const ControllerParams& params)
    : HostNode(params, std::string(kBodyHost)), io_(net_) {}

BodyCommandOut BodyNode::step(double sim_time, const BodyReadings& r, const BodyCommands& c,
                              std::span<const BusFrame> delivered) noexcept {
  HostNode::step(sim_time, delivered, io_.with_commands(r, c.m, c.direction, c.turn));
  BodyCommandOut out;
  out.spine_target = io_.spine_target(ctx_);
  out.spine_max_velocity = params_.model.spine.max_velocity;
  out.spine_max_force = params_.model.spine.max_force;
  out.stages = io_.stages(ctx_);
  out.behaviours = io_.behaviours(ctx_);
  return out;
}

}  // namespace hannibal::controller
