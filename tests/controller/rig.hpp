// A test rig around one built controller network: it injects sensor values (held from
// tick to tick, as physics sends every sensor every tick, or once) and bus messages the
// way HostNode does, steps the network on the control tick (the first tick at t = 0) and
// reads registers, variables and the transmit list by name.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/behavior/behavior.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/model/kinematics.hpp"

namespace ctl_test {

namespace hb = hannibal::behavior;
namespace hc = hannibal::controller;

// The parameters of a rig: the rigs hold the joint pots by hand and often run one leg
// alone, so failure recognition and the peer watch's verdicts are off (they are tested
// with them on, tests/controller/test_fault_agents.cpp).
inline hc::ControllerParams rig_params() {
  hc::ControllerParams p;
  p.fault_tolerance = false;
  return p;
}

class Rig {
 public:
  explicit Rig(hb::Network net, const hc::ControllerParams& params = rig_params())
      : params_(params), net_(std::move(net)), ctx_(net_.make_context()) {}

  const hb::Network& net() const { return net_; }
  const hb::Context& ctx() const { return ctx_; }
  const hc::ControllerParams& params() const { return params_; }

  // A sensor value sent on every following tick.
  void hold_sensor(std::string_view name, hb::Value v) { held_[std::string(name)] = v; }
  // A sensor value sent on the next tick only.
  void sensor_once(std::string_view name, hb::Value v) { once_.push_back({net_.sensor(name), v}); }
  // A bus message from the host owning `wire` ("body.speed.M"), delivered on the next tick.
  void bus(std::string_view wire, hb::Value v) {
    const auto port = net_.find_bus_port(wire);
    if (!port) throw std::out_of_range("no bus port for wire " + std::string(wire));
    const std::string host(wire.substr(0, wire.find('.')));
    const auto src = net_.find_host(host);
    if (!src) throw std::out_of_range("no host " + host);
    inbox_.push_back(hb::BusMessage{*port, v, *src, hb::kBroadcast});
  }

  // One control tick.
  void step() {
    std::vector<hb::SensorInput> in;
    for (const auto& [name, v] : held_) in.push_back({net_.sensor(name), v});
    in.insert(in.end(), once_.begin(), once_.end());
    const hb::Duration dt = started_ ? hb::seconds(params_.tick_s) : hb::Duration::zero();
    const hb::StepReport rep = net_.step(ctx_, dt, {.bus = inbox_, .sensors = in});
    ASSERT_EQ(rep.counters.faults, 0u) << "at t=" << t();
    ASSERT_EQ(rep.counters.ignored_bus, 0u) << "at t=" << t();
    started_ = true;
    once_.clear();
    inbox_.clear();
  }
  // One tick `gap_s` after the last one: a controller that stalled (realtime) and steps the
  // newest tick.
  void step_after(double gap_s) {
    std::vector<hb::SensorInput> in;
    for (const auto& [name, v] : held_) in.push_back({net_.sensor(name), v});
    in.insert(in.end(), once_.begin(), once_.end());
    const hb::StepReport rep = net_.step(ctx_, hb::seconds(gap_s), {.bus = inbox_, .sensors = in});
    ASSERT_EQ(rep.counters.faults, 0u) << "at t=" << t();
    started_ = true;
    once_.clear();
    inbox_.clear();
  }
  // Steps until the last executed tick is at `until_s` (the tick grid is exact).
  void run_to(double until_s) {
    while (!started_ || ctx_.time() < hb::seconds(until_s)) {
      step();
      if (::testing::Test::HasFatalFailure()) return;
    }
  }
  double t() const { return static_cast<double>(ctx_.time().count()) * 1e-9; }

  hb::Value value(std::string_view reg) const { return ctx_.value(net_.reg(reg)); }
  bool received(std::string_view reg) const { return ctx_.received(net_.reg(reg)); }
  // An AFSM variable ("L1.oscillator.clock"), read from the context's text dump.
  std::int32_t var(std::string_view name) const {
    std::istringstream is(net_.to_text(ctx_));
    const std::string key = "var " + std::string(name) + " ";
    for (std::string line; std::getline(is, line);) {
      if (line.rfind(key, 0) == 0) return std::stoi(line.substr(key.size()));
    }
    throw std::out_of_range("no variable " + std::string(name));
  }
  // Value of the message the last tick transmitted on `wire`, if any (at most one).
  std::optional<hb::Value> sent(std::string_view wire) const {
    const auto port = net_.find_bus_port(wire);
    if (!port) throw std::out_of_range("no bus port for wire " + std::string(wire));
    std::optional<hb::Value> v;
    int n = 0;
    for (const hb::BusMessage& m : ctx_.transmit()) {
      if (m.port == *port) {
        v = m.value;
        ++n;
      }
    }
    EXPECT_LE(n, 1) << wire << " sent " << n << " times at t=" << t();
    return v;
  }
  // Destination host of the message the last tick transmitted on `wire`.
  std::optional<hb::HostId> sent_to(std::string_view wire) const {
    const auto port = net_.find_bus_port(wire);
    for (const hb::BusMessage& m : ctx_.transmit()) {
      if (port && m.port == *port) return m.dst;
    }
    return std::nullopt;
  }

 private:
  hc::ControllerParams params_;
  hb::Network net_;
  hb::Context ctx_;
  std::map<std::string, hb::Value> held_;
  std::vector<hb::SensorInput> once_;
  std::vector<hb::BusMessage> inbox_;
  bool started_ = false;
};

// The oscillators change on the tick after a boundary of the common clock: the wire
// stage_clock.advance -> oscillator.advance closes the loop advance -> clock -> step.hold ->
// hold inhibitor on advance, so the builder delays it by one tick (see Wiring.*).
inline double after_boundary(double boundary_s, const hc::ControllerParams& p = rig_params()) {
  return boundary_s + p.tick_s;
}

// Message counts of physical values (the scales of the network's messages).
inline hb::Value pos(double m) {
  return hc::to_value(m, hc::units::kPosition);
}
inline hb::Value load(double n) {
  return hc::to_value(n, hc::units::kLoad);
}
inline hb::Value ankle(double m) {
  return hc::to_value(m, hc::units::kAnkle);
}
inline hb::Value angle(double rad) {
  return hc::to_value(rad, hc::units::kAngle);
}

inline std::size_t leg_index(std::string_view leg) {
  for (std::size_t i = 0; i < hc::kLegHosts.size(); ++i) {
    if (hc::kLegHosts[i] == leg) return i;
  }
  throw std::out_of_range("no leg " + std::string(leg));
}

// Holds a leg's lift and extension pots where they are with the foot `height` above its
// nominal stance (the foot's height depends on those two joints only).
inline void hold_foot_height(Rig& r, std::string_view leg, double height) {
  const auto& m = r.params().model;
  const hannibal::model::LegJoints q =
      hannibal::model::lifted_joints(m, static_cast<int>(leg_index(leg)), 0.0, m.clearance, height);
  r.hold_sensor(hc::names::leg_sensor(leg, "lift_pos"), angle(q.lift));
  r.hold_sensor(hc::names::leg_sensor(leg, "ext_pos"),
                hc::to_value(q.extension, hc::units::kExtension));
}

// One leg's network with its foot on the ground (a load well above the contact threshold).
inline Rig leg_rig(std::string_view leg, const hc::ControllerParams& p = rig_params()) {
  Rig r(hc::build_for_host(p, leg), p);
  r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(10.0));
  hold_foot_height(r, leg, 0.0);
  return r;
}

// The whole robot on one processor, every foot on the ground.
inline Rig robot_rig(const hc::ControllerParams& p = rig_params()) {
  Rig r(hc::build_centralised(p), p);
  for (std::string_view leg : hc::kLegHosts) {
    r.hold_sensor(hc::names::leg_sensor(leg, "load"), load(10.0));
    hold_foot_height(r, leg, 0.0);
  }
  return r;
}

}  // namespace ctl_test
