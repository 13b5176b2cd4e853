#include "hannibal/scenario/scenario.hpp"

#include <algorithm>

namespace hannibal::scenario {

std::string_view to_string(Mode m) noexcept {
  return m == Mode::lockstep ? "lockstep" : "realtime";
}
std::string_view to_string(Gait g) noexcept {
  switch (g) {
    case Gait::stand: return "stand";
    case Gait::slow_wave: return "slow_wave";
    case Gait::ripple: return "ripple";
    case Gait::tripod: return "tripod";
  }
  return "?";
}
std::string_view to_string(Direction d) noexcept {
  return d == Direction::forward ? "forward" : "backward";
}

std::string_view to_string(Hosting h) noexcept {
  return h == Hosting::distributed ? "distributed" : "centralised";
}
std::optional<Hosting> hosting_from_string(std::string_view s) noexcept {
  if (s == "distributed") return Hosting::distributed;
  if (s == "centralised") return Hosting::centralised;
  return std::nullopt;
}

std::optional<Mode> mode_from_string(std::string_view s) noexcept {
  if (s == "lockstep") return Mode::lockstep;
  if (s == "realtime") return Mode::realtime;
  return std::nullopt;
}
std::optional<Gait> gait_from_string(std::string_view s) noexcept {
  for (Gait g : {Gait::stand, Gait::slow_wave, Gait::ripple, Gait::tripod}) {
    if (s == to_string(g)) return g;
  }
  return std::nullopt;
}
std::optional<Direction> direction_from_string(std::string_view s) noexcept {
  if (s == "forward") return Direction::forward;
  if (s == "backward") return Direction::backward;
  return std::nullopt;
}

int stages_per_period(Gait g) noexcept {
  switch (g) {
    case Gait::stand: return 0;
    case Gait::slow_wave: return 12;
    case Gait::ripple: return 6;
    case Gait::tripod: return 4;
  }
  return 0;
}

bool is_process_name(std::string_view s) noexcept {
  return std::find(kProcessNames.begin(), kProcessNames.end(), s) != kProcessNames.end();
}

std::string_view to_string(TerrainType t) noexcept {
  switch (t) {
    case TerrainType::box: return "box";
    case TerrainType::gap: return "gap";
    case TerrainType::cliff: return "cliff";
    case TerrainType::slope: return "slope";
    case TerrainType::rocks: return "rocks";
    case TerrainType::hills: return "hills";
  }
  return "?";
}

std::string_view to_string(FaultAction a) noexcept {
  switch (a) {
    case FaultAction::kill: return "kill";
    case FaultAction::restart: return "restart";
    case FaultAction::pause: return "pause";
    case FaultAction::resume: return "resume";
    case FaultAction::sensor: return "sensor";
    case FaultAction::joint: return "joint";
    case FaultAction::bus: return "bus";
    case FaultAction::partition: return "partition";
    case FaultAction::heal: return "heal";
    case FaultAction::wire: return "wire";
  }
  return "?";
}
std::string_view to_string(SensorFaultKind k) noexcept {
  switch (k) {
    case SensorFaultKind::stuck: return "stuck";
    case SensorFaultKind::noise: return "noise";
    case SensorFaultKind::bias: return "bias";
    case SensorFaultKind::dead: return "dead";
    case SensorFaultKind::clear: return "clear";
  }
  return "?";
}
std::string_view to_string(JointFaultKind k) noexcept {
  switch (k) {
    case JointFaultKind::locked: return "locked";
    case JointFaultKind::limp: return "limp";
    case JointFaultKind::clear: return "clear";
  }
  return "?";
}
std::string_view to_string(WireFaultKind k) noexcept {
  switch (k) {
    case WireFaultKind::cut: return "cut";
    case WireFaultKind::stuck: return "stuck";
    case WireFaultKind::noise: return "noise";
    case WireFaultKind::delay: return "delay";
    case WireFaultKind::clear: return "clear";
  }
  return "?";
}
std::string_view to_string(SensorChannel c) noexcept {
  switch (c) {
    case SensorChannel::joint_angle: return "joint_angle";
    case SensorChannel::joint_velocity: return "joint_velocity";
    case SensorChannel::load: return "load";
    case SensorChannel::horizontal_force: return "horizontal_force";
    case SensorChannel::ankle: return "ankle";
    case SensorChannel::inclinometer: return "inclinometer";
    case SensorChannel::spine: return "spine";
    case SensorChannel::all: return "all";
  }
  return "?";
}
std::optional<SensorChannel> sensor_channel_from_string(std::string_view s) noexcept {
  for (SensorChannel c : kSensorChannels) {
    if (to_string(c) == s) return c;
  }
  return std::nullopt;
}
bool sensor_channel_on(SensorChannel c, bool body_node) noexcept {
  if (c == SensorChannel::all) return true;
  const bool body_channel = c == SensorChannel::inclinometer || c == SensorChannel::spine;
  return body_channel == body_node;
}
std::string_view to_string(JointId j) noexcept {
  switch (j) {
    case JointId::lift: return "lift";
    case JointId::swing: return "swing";
    case JointId::extension: return "extension";
    case JointId::spine: return "spine";
  }
  return "?";
}

TimelineStep CommandTimeline::advance_to(double sim_time) {
  TimelineStep step;
  if (!initial_sent_) {
    step.stages = stages_per_period(scenario_->gait);
    step.direction = scenario_->direction == Direction::forward ? 1 : -1;
    step.turn = scenario_->turn;
    initial_sent_ = true;
  }
  const auto& cmds = scenario_->commands;
  while (next_ < cmds.size() && cmds[next_].t <= sim_time + 1e-9) {
    const Command& c = cmds[next_++];
    if (c.gait) step.stages = stages_per_period(*c.gait);
    if (c.direction) step.direction = *c.direction == Direction::forward ? 1 : -1;
    if (c.turn) step.turn = *c.turn;
  }
  return step;
}

std::vector<AbsenceWindow> absence_windows(const Scenario& s) {
  std::vector<AbsenceWindow> out;
  for (const Fault& f : s.faults) {
    if (f.action != FaultAction::kill && f.action != FaultAction::pause) continue;
    const FaultAction back =
        f.action == FaultAction::kill ? FaultAction::restart : FaultAction::resume;
    AbsenceWindow w{f.target, f.t, 1e300, f.action == FaultAction::kill};
    for (const Fault& g : s.faults) {
      if (g.action == back && g.target == f.target && g.t >= f.t) {
        w.to = g.t;
        break;
      }
    }
    out.push_back(w);
  }
  return out;
}

const AbsenceWindow* away_window(const std::vector<AbsenceWindow>& windows,
                                 std::string_view process, double t) noexcept {
  constexpr double kEps = 1e-9;  // fault times are compared at tick times
  for (const AbsenceWindow& w : windows) {
    if (w.process == process && t + kEps >= w.from && t + kEps < w.to) return &w;
  }
  return nullptr;
}

bool is_away(const std::vector<AbsenceWindow>& windows, std::string_view process,
             double t) noexcept {
  return away_window(windows, process, t) != nullptr;
}

}  // namespace hannibal::scenario
