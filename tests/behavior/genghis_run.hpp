// Runs the Genghis network (one network or one per host) against the test plant and
// records every register and actuator by name, tick by tick.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "genghis.hpp"

namespace genghis {

/// One tick of recorded state: name -> (value, received).
using Snapshot = std::map<std::string, std::pair<hb::Value, bool>>;

struct Recorder {
  std::vector<Snapshot> ticks;
  void add(const hb::Network& net, const hb::Context& ctx, Snapshot& snap) const {
    const auto names = net.register_names();
    for (std::uint32_t i = 0; i < names.size(); ++i) {
      const hb::RegisterId r{i};
      snap[names[i]] = {ctx.value(r), ctx.received(r)};
    }
  }
};

/// Sensor inputs of one tick for the hosts of `net` (sensors of other hosts are skipped).
inline std::vector<hb::SensorInput> sensor_inputs(const hb::Network& net, const Plant& plant,
                                                  std::uint32_t tick) {
  std::vector<hb::SensorInput> in;
  if (tick == 1)
    if (auto s = net.find_sensor("walk_enable"); s && net.find_register("walk.enable"))
      in.push_back({*s, 1});
  for (const auto& leg : kLegs)
    if (net.find_register(leg + "/alpha_advance.beta"))
      in.push_back({net.sensor(leg + "/beta_sensor"), plant.beta.at(leg)});
  return in;
}

/// Whole robot in one network.
inline std::vector<Snapshot> run_central(const hb::Network& net, int ticks,
                                         hb::Context* final_ctx = nullptr) {
  auto ctx = net.make_context();
  Plant plant;
  std::vector<Snapshot> out;
  Recorder rec;
  for (int k = 1; k <= ticks; ++k) {
    const auto in = sensor_inputs(net, plant, static_cast<std::uint32_t>(k));
    net.step(ctx, 0.01, {{}, in});
    Snapshot s;
    rec.add(net, ctx, s);
    std::map<std::string, hb::Value> cmd;
    for (const auto& leg : kLegs) cmd[leg] = ctx.value(net.reg(leg + "/beta_motor"));
    plant.update(cmd);
    out.push_back(std::move(s));
  }
  if (final_ctx != nullptr) *final_ctx = ctx;
  return out;
}

/// One network per host; the caller carries every tick's transmit lists to the receivers
/// at the next tick.
inline std::vector<Snapshot> run_distributed(const std::vector<hb::Network>& nets, int ticks,
                                             std::uint64_t* bus_messages = nullptr) {
  std::vector<hb::Context> ctxs;
  ctxs.reserve(nets.size());
  for (const auto& n : nets) ctxs.push_back(n.make_context());
  Plant plant;
  std::vector<Snapshot> out;
  Recorder rec;
  std::vector<std::vector<hb::BusMessage>> inbox(nets.size());
  std::uint64_t total = 0;
  for (int k = 1; k <= ticks; ++k) {
    Snapshot s;
    std::map<std::string, hb::Value> cmd;
    for (std::size_t i = 0; i < nets.size(); ++i) {
      const auto in = sensor_inputs(nets[i], plant, static_cast<std::uint32_t>(k));
      nets[i].step(ctxs[i], 0.01, {inbox[i], in});
      rec.add(nets[i], ctxs[i], s);
      for (const auto& leg : kLegs)
        if (auto r = nets[i].find_register(leg + "/beta_motor")) cmd[leg] = ctxs[i].value(*r);
    }
    for (auto& box : inbox) box.clear();
    for (std::size_t i = 0; i < nets.size(); ++i)
      for (const hb::BusMessage& m : ctxs[i].transmit()) {
        ++total;
        for (std::size_t j = 0; j < nets.size(); ++j) {
          if (j == i) continue;
          const auto lh = nets[j].local_hosts();
          if (m.dst == hb::kBroadcast || std::find(lh.begin(), lh.end(), m.dst) != lh.end())
            inbox[j].push_back(m);
        }
      }
    plant.update(cmd);
    out.push_back(std::move(s));
  }
  if (bus_messages != nullptr) *bus_messages = total;
  return out;
}

}  // namespace genghis
