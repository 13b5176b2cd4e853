// The resolved scenario as YAML, every default written out, in the same schema that
// parse_scenario reads (so a run's scenario.yaml can be fed back to `hannibal launch`).
#include <yaml-cpp/yaml.h>

#include "hannibal/scenario/parse.hpp"
#include "hannibal/scenario/validate.hpp"

namespace hannibal::scenario {

namespace {
void flow_map_begin(YAML::Emitter& out) {
  out << YAML::Flow << YAML::BeginMap;
}
void emit_fault(YAML::Emitter& out, const Fault& f) {
  flow_map_begin(out);
  out << YAML::Key << "t" << YAML::Value << f.t;
  switch (f.action) {
    case FaultAction::kill:
    case FaultAction::restart:
    case FaultAction::pause:
    case FaultAction::resume:
    case FaultAction::partition:
    case FaultAction::heal:
      out << YAML::Key << std::string(to_string(f.action)) << YAML::Value << f.target;
      break;
    case FaultAction::sensor:
      out << YAML::Key << "sensor" << YAML::Value;
      flow_map_begin(out);
      out << YAML::Key << "leg" << YAML::Value << f.target << YAML::Key << "kind" << YAML::Value
          << std::string(to_string(f.sensor_kind)) << YAML::Key << "channel" << YAML::Value
          << f.channel;
      if (f.sensor_joint) {
        out << YAML::Key << "joint" << YAML::Value << std::string(to_string(*f.sensor_joint));
      }
      out << YAML::Key << "value" << YAML::Value << f.value << YAML::EndMap;
      break;
    case FaultAction::joint:
      out << YAML::Key << "joint" << YAML::Value;
      flow_map_begin(out);
      out << YAML::Key << "leg" << YAML::Value << f.target << YAML::Key << "joint" << YAML::Value
          << std::string(to_string(f.joint)) << YAML::Key << "kind" << YAML::Value
          << std::string(to_string(f.joint_kind)) << YAML::EndMap;
      break;
    case FaultAction::bus: {
      out << YAML::Key << "bus" << YAML::Value;
      flow_map_begin(out);
      for (const BusKnob& k : kBusKnobs) {
        if (const auto& v = f.*k.fault)
          out << YAML::Key << std::string(k.name) << YAML::Value << *v;
      }
      out << YAML::EndMap;
      break;
    }
    case FaultAction::wire:
      out << YAML::Key << "wire" << YAML::Value;
      flow_map_begin(out);
      out << YAML::Key << "name" << YAML::Value << f.target << YAML::Key << "kind" << YAML::Value
          << std::string(to_string(f.wire_kind));
      if (wire_value_range(f.wire_kind).takes_value)
        out << YAML::Key << "value" << YAML::Value << static_cast<long long>(f.value);
      out << YAML::EndMap;
      break;
  }
  out << YAML::EndMap;
}

}  // namespace

std::string to_yaml(const Fault& f) {
  YAML::Emitter out;
  out.SetDoublePrecision(kYamlDoublePrecision);
  emit_fault(out, f);
  return out.c_str();
}

std::string to_yaml(const Scenario& s) {
  YAML::Emitter out;
  out.SetDoublePrecision(kYamlDoublePrecision);
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << s.name;
  out << YAML::Key << "duration_s" << YAML::Value << s.duration_s;
  out << YAML::Key << "seed" << YAML::Value << s.seed;
  out << YAML::Key << "mode" << YAML::Value << std::string(to_string(s.mode));
  out << YAML::Key << "gait" << YAML::Value << std::string(to_string(s.gait));
  out << YAML::Key << "direction" << YAML::Value << std::string(to_string(s.direction));
  out << YAML::Key << "turn" << YAML::Value << s.turn;
  out << YAML::Key << "hosting" << YAML::Value << std::string(to_string(s.hosting));
  out << YAML::Key << "satellite_period_ms" << YAML::Value << s.satellite_period_ms;

  out << YAML::Key << "commands" << YAML::Value << YAML::BeginSeq;
  for (const Command& c : s.commands) {
    flow_map_begin(out);
    out << YAML::Key << "t" << YAML::Value << c.t;
    if (c.gait) out << YAML::Key << "gait" << YAML::Value << std::string(to_string(*c.gait));
    if (c.turn) out << YAML::Key << "turn" << YAML::Value << *c.turn;
    if (c.direction)
      out << YAML::Key << "direction" << YAML::Value << std::string(to_string(*c.direction));
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  out << YAML::Key << "terrain" << YAML::Value << YAML::BeginSeq;
  for (const TerrainFeature& f : s.terrain) {
    flow_map_begin(out);
    out << YAML::Key << "type" << YAML::Value << std::string(to_string(f.type));
    out << YAML::Key << "x" << YAML::Value << f.x;
    switch (f.type) {
      case TerrainType::box:
        out << YAML::Key << "y" << YAML::Value << f.y << YAML::Key << "length" << YAML::Value
            << f.length << YAML::Key << "width" << YAML::Value << f.width << YAML::Key << "height"
            << YAML::Value << f.height;
        break;
      case TerrainType::gap:
        out << YAML::Key << "width" << YAML::Value << f.width << YAML::Key << "depth" << YAML::Value
            << f.depth;
        break;
      case TerrainType::cliff: out << YAML::Key << "depth" << YAML::Value << f.depth; break;
      case TerrainType::slope:
        out << YAML::Key << "length" << YAML::Value << f.length << YAML::Key << "angle_deg"
            << YAML::Value << f.angle_deg;
        break;
      case TerrainType::rocks:
        out << YAML::Key << "y" << YAML::Value << f.y << YAML::Key << "length" << YAML::Value
            << f.length << YAML::Key << "width" << YAML::Value << f.width << YAML::Key << "density"
            << YAML::Value << f.density << YAML::Key << "max_height" << YAML::Value << f.max_height
            << YAML::Key << "seed" << YAML::Value << f.seed;
        break;
      case TerrainType::hills:
        out << YAML::Key << "y" << YAML::Value << f.y << YAML::Key << "length" << YAML::Value
            << f.length << YAML::Key << "width" << YAML::Value << f.width << YAML::Key
            << "amplitude" << YAML::Value << f.amplitude << YAML::Key << "wavelength" << YAML::Value
            << f.wavelength << YAML::Key << "seed" << YAML::Value << f.seed;
        break;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  const BusConfig& b = s.bus;
  out << YAML::Key << "bus" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "bitrate_bps" << YAML::Value << b.bitrate_bps;
  out << YAML::Key << "duty_cap" << YAML::Value << b.duty_cap;
  out << YAML::Key << "duty_window_ms" << YAML::Value << b.duty_window_ms;
  out << YAML::Key << "latency_ms" << YAML::Value << b.latency_ms;
  out << YAML::Key << "jitter_ms" << YAML::Value << b.jitter_ms;
  out << YAML::Key << "loss" << YAML::Value << b.loss;
  out << YAML::Key << "burst" << YAML::Value;
  flow_map_begin(out);
  out << YAML::Key << "p_enter" << YAML::Value << b.burst.p_enter << YAML::Key << "p_exit"
      << YAML::Value << b.burst.p_exit << YAML::Key << "loss_in_bad" << YAML::Value
      << b.burst.loss_in_bad << YAML::EndMap;
  out << YAML::Key << "corruption" << YAML::Value << b.corruption;
  out << YAML::Key << "duplication" << YAML::Value << b.duplication;
  out << YAML::Key << "partition" << YAML::Value << YAML::Flow << b.partition;
  out << YAML::Key << "queue_limit" << YAML::Value << b.queue_limit;
  out << YAML::Key << "node_duty_share" << YAML::Value << b.node_duty_share;
  out << YAML::EndMap;

  out << YAML::Key << "physics" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "step_ms" << YAML::Value << s.physics.step_ms;
  out << YAML::Key << "solver_iterations" << YAML::Value << s.physics.solver_iterations;
  out << YAML::Key << "friction" << YAML::Value << s.physics.friction;
  out << YAML::Key << "sensor_noise" << YAML::Value << s.physics.sensor_noise;
  out << YAML::Key << "absent_policy" << YAML::Value
      << (s.physics.absent_policy == PhysicsConfig::AbsentPolicy::hold ? "hold" : "limp");
  out << YAML::EndMap;

  out << YAML::Key << "controller" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "tick_ms" << YAML::Value << s.controller.tick_ms;
  out << YAML::Key << "stage_s" << YAML::Value << s.controller.stage_s;
  out << YAML::Key << "stride_m" << YAML::Value << s.controller.stride_m;
  out << YAML::EndMap;

  out << YAML::Key << "lockstep" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "deadline_ms" << YAML::Value << s.lockstep.deadline_ms;
  out << YAML::Key << "realtime_factor" << YAML::Value << s.lockstep.realtime_factor;
  out << YAML::Key << "actuation_delay_ticks" << YAML::Value << s.lockstep.actuation_delay_ticks;
  out << YAML::Key << "realtime_priority" << YAML::Value << s.lockstep.realtime_priority;
  out << YAML::EndMap;

  out << YAML::Key << "faults" << YAML::Value << YAML::BeginSeq;
  for (const Fault& f : s.faults) emit_fault(out, f);
  out << YAML::EndSeq;

  const Expect& e = s.expect;
  out << YAML::Key << "expect" << YAML::Value << YAML::BeginMap;
  auto opt = [&](const char* k, const std::optional<double>& v) {
    if (v) out << YAML::Key << k << YAML::Value << *v;
  };
  opt("min_distance_m", e.min_distance_m);
  opt("max_distance_m", e.max_distance_m);
  out << YAML::Key << "no_fall" << YAML::Value << e.no_fall;
  opt("max_abs_roll_deg", e.max_abs_roll_deg);
  opt("max_abs_pitch_deg", e.max_abs_pitch_deg);
  opt("min_heading_change_deg", e.min_heading_change_deg);
  opt("max_bus_utilization", e.max_bus_utilization);
  opt("duty_factor_tolerance", e.duty_factor_tolerance);
  out << YAML::EndMap;

  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace hannibal::scenario
