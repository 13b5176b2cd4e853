// The scenario: what a run is. Parsed and validated from YAML by parse.hpp; every field
// here has its default filled in after parsing, so consumers never see "unset" values
// except where std::optional says so.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/model/node.hpp"

namespace hannibal::scenario {

enum class Mode { lockstep, realtime };
enum class Gait { stand, slow_wave, ripple, tripod };
enum class Direction { forward, backward };
// Where the behaviour network runs (paper §2.4): distributed, one part per leg and body
// process, talking over the bus; or centralised, the whole network on the master (the body
// process, 0x10) with each leg process a satellite that exchanges its sensor readings and
// servo targets with the master over the bus every satellite period.
enum class Hosting { distributed, centralised };

std::string_view to_string(Mode m) noexcept;
std::string_view to_string(Gait g) noexcept;
std::string_view to_string(Direction d) noexcept;
std::string_view to_string(Hosting h) noexcept;
std::optional<Hosting> hosting_from_string(std::string_view s) noexcept;
std::optional<Mode> mode_from_string(std::string_view s) noexcept;
std::optional<Gait> gait_from_string(std::string_view s) noexcept;
std::optional<Direction> direction_from_string(std::string_view s) noexcept;

// Oscillator stages per period for a gait (paper figure 9); 0 for stand.
int stages_per_period(Gait g) noexcept;

// The longest run a scenario may ask for (duration_s), and so the latest fault time.
inline constexpr double kMaxDurationS = 3600.0;

// The legs, in the order used everywhere (arrays, telemetry columns, IDL node ids 1..6).
using model::kLegNames;  // node identity: model/node.hpp
// Process names (docs/contracts.md §4).
using model::kProcessNames;
bool is_process_name(std::string_view s) noexcept;

// A timeline entry of `commands`: any subset of gait, turn and direction at sim time t.
struct Command {
  double t = 0.0;
  std::optional<Gait> gait;
  std::optional<double> turn;  // -1..1, positive turns left
  std::optional<Direction> direction;
  int line = 0;  // where it came from, for messages
};

enum class TerrainType { box, gap, cliff, slope, rocks, hills };
std::string_view to_string(TerrainType t) noexcept;

// One terrain feature. x is metres ahead of the start (the robot starts at the origin
// facing +x). Only the fields of its type are meaningful; the others keep defaults.
struct TerrainFeature {
  TerrainType type = TerrainType::box;
  double x = 0.0;
  double y = 0.0;           // box, rocks, hills: lateral centre
  double length = 0.0;      // box, slope, rocks, hills: extent along x
  double width = 0.0;       // box, rocks, hills: extent along y; gap: extent along x
  double height = 0.0;      // box
  double depth = 0.0;       // cliff: drop; gap: trench depth (default 0.2 m)
  double angle_deg = 0.0;   // slope: positive = incline (uphill), negative = decline
  double density = 0.0;     // rocks: rocks per square metre
  double max_height = 0.0;  // rocks: tallest rock
  double amplitude = 0.0;   // hills: highest rise above the ground (the troughs touch it)
  double wavelength = 0.0;  // hills: the main distance between crests
  std::uint32_t seed = 0;   // rocks, hills: 0 = derive from the scenario seed
  int line = 0;
};
// hills: the width when the file gives none (filled in by the parser).
inline constexpr double kHillsDefaultWidth = 1.0;  // m

// Gilbert–Elliott burst loss: a two-state Markov chain evaluated per frame.
struct BurstLoss {
  double p_enter = 0.0;      // P(good -> bad) per frame
  double p_exit = 1.0;       // P(bad -> good) per frame; mean burst length = 1/p_exit
  double loss_in_bad = 1.0;  // loss probability while bad
};

struct BusConfig {
  double bitrate_bps = 100000.0;       // paper §2.4
  double duty_cap = 0.30;              // fraction of bus time transactions may use (paper §2.4)
  double duty_window_ms = 100.0;       // the cap holds over every window of this length
  double latency_ms = 0.0;             // added to every delivery
  double jitter_ms = 0.0;              // uniform 0..jitter added to every delivery
  double loss = 0.0;                   // independent per-frame loss probability
  BurstLoss burst;                     // off unless p_enter > 0
  double corruption = 0.0;             // per-frame probability of one flipped payload bit
  double duplication = 0.0;            // per-frame probability of a second delivery
  std::vector<std::string> partition;  // process names cut off from the bus
  int queue_limit = 64;                // frames per node transmit queue
  // Bus guardian: while the duty cap is on (< 1), one node may use at most this share of
  // the duty budget in any duty window (the rest of its frames wait), so that a babbling
  // node cannot use up the budget the others need. 0 turns it off.
  double node_duty_share = 0.0;
};

struct PhysicsConfig {
  // Physics step; the control tick is split into substeps. 2 ms reproduces 1 ms within 1 %
  // on the shipped gaits at half the cost (physics_server/README.md, step-size study); a
  // scenario whose tick 2 ms does not divide gets 1 ms (parse_scenario).
  double step_ms = 2.0;
  int solver_iterations = 10;
  double friction = 1.0;
  bool sensor_noise = false;  // Gaussian noise and bias per sensor type
  enum class AbsentPolicy { hold, limp } absent_policy = AbsentPolicy::hold;
};

struct ControllerConfig {
  double tick_ms = 10.0;   // control tick T
  double stage_s = 0.6;    // oscillator clock stage (paper §6.1)
  double stride_m = 0.10;  // |PEP - AEP|
};

struct LockstepConfig {
  double deadline_ms = 2000.0;   // wall-clock wait before a silent node is declared absent
  double realtime_factor = 1.0;  // realtime mode: sim seconds per wall second
  // Ticks between a command's tick and the physics step it drives: 0 = command k drives the
  // step from t(k) (physics waits for it); 1 = from t(k+1), so physics steps tick k while
  // the controllers compute command k (sense, compute, then actuate, as on the robot).
  int actuation_delay_ticks = 1;
  // Realtime mode: the processes run SCHED_FIFO at this priority with their memory locked
  // (when the system permits it); 0 = the normal scheduler.
  int realtime_priority = 0;
};

inline constexpr int kMaxRealtimePriority = 99;  // SCHED_FIFO's range is 1..99

enum class FaultAction {
  kill,       // SIGKILL the process
  restart,    // start it again
  pause,      // SIGSTOP
  resume,     // SIGCONT
  sensor,     // sensor fault on a leg or the body (physics)
  joint,      // joint fault: locked or limp (physics)
  bus,        // change bus knobs at run time
  partition,  // cut a node off the bus
  heal,       // end a partition
  wire,       // a fault on a behaviour wire (the controller that runs the wire's source)
};
std::string_view to_string(FaultAction a) noexcept;

enum class SensorFaultKind { stuck, noise, bias, dead, clear };
enum class JointFaultKind { locked, limp, clear };
enum class WireFaultKind { cut, stuck, noise, delay, clear };
enum class JointId { lift, swing, extension, spine };
std::string_view to_string(SensorFaultKind k) noexcept;
std::string_view to_string(JointFaultKind k) noexcept;
std::string_view to_string(WireFaultKind k) noexcept;
std::string_view to_string(JointId j) noexcept;

// The sensor channels a sensor fault names (Fault::channel). joint_angle and
// joint_velocity cover the three joints of a leg; inclinometer (pitch and roll) and spine
// (angle and velocity) are the body's; `all` is every channel of the node.
enum class SensorChannel {
  joint_angle,
  joint_velocity,
  load,
  horizontal_force,
  ankle,
  inclinometer,
  spine,
  all
};
inline constexpr std::array<SensorChannel, 8> kSensorChannels = {
    SensorChannel::joint_angle, SensorChannel::joint_velocity,
    SensorChannel::load,        SensorChannel::horizontal_force,
    SensorChannel::ankle,       SensorChannel::inclinometer,
    SensorChannel::spine,       SensorChannel::all};
std::string_view to_string(SensorChannel c) noexcept;
std::optional<SensorChannel> sensor_channel_from_string(std::string_view s) noexcept;
// Whether the body (body_node) or a leg has the channel; `all` is on both.
bool sensor_channel_on(SensorChannel c, bool body_node) noexcept;

struct Fault {
  double t = 0.0;
  FaultAction action = FaultAction::kill;
  std::string target;  // process name (kill/restart/pause/resume/partition/heal),
                       // leg name "L1".."R3" or "body" (sensor/joint),
                       // wire name "<host>.<afsm>.<port>" (wire)
  // sensor faults
  SensorFaultKind sensor_kind = SensorFaultKind::stuck;
  std::string channel = "all";  // a SensorChannel name (sensor_channel_from_string)
  // joint_angle and joint_velocity: only this joint's reading (one pot); nullopt: all three
  std::optional<JointId> sensor_joint;
  double value = 0.0;  // stuck value, bias, or noise sigma; wire: the stuck value,
                       // the noise amplitude or the delay in ticks (0 for cut, clear)
  // wire faults
  WireFaultKind wire_kind = WireFaultKind::cut;
  // joint faults
  JointFaultKind joint_kind = JointFaultKind::locked;
  JointId joint = JointId::lift;
  // bus faults: only the fields present in the file are changed
  std::optional<double> bus_loss, bus_latency_ms, bus_jitter_ms, bus_corruption, bus_duplication,
      bus_bitrate_bps, bus_duty_cap;
  int line = 0;
};

// The bus knobs a `bus` fault may change, with where each lives in a Fault and in the
// BusConfig and the values a scenario may give it ([lo, hi], or (lo, hi] if lo_open):
// one table for the parser, the writers, the control topic and the bus.
struct BusKnob {
  std::string_view name;
  std::optional<double> Fault::*fault;
  double BusConfig::*config;
  double lo;
  double hi;
  bool lo_open = false;
};
inline constexpr std::array<BusKnob, 7> kBusKnobs = {{
    {"loss", &Fault::bus_loss, &BusConfig::loss, 0.0, 1.0},
    {"latency_ms", &Fault::bus_latency_ms, &BusConfig::latency_ms, 0.0, 10000.0},
    {"jitter_ms", &Fault::bus_jitter_ms, &BusConfig::jitter_ms, 0.0, 10000.0},
    {"corruption", &Fault::bus_corruption, &BusConfig::corruption, 0.0, 1.0},
    {"duplication", &Fault::bus_duplication, &BusConfig::duplication, 0.0, 1.0},
    {"bitrate_bps", &Fault::bus_bitrate_bps, &BusConfig::bitrate_bps, 1000.0, 10e6},
    {"duty_cap", &Fault::bus_duty_cap, &BusConfig::duty_cap, 0.0, 1.0, true},
}};

struct Expect {
  std::optional<double> min_distance_m;
  std::optional<double> max_distance_m;
  bool no_fall = false;
  std::optional<double> max_abs_roll_deg;
  std::optional<double> max_abs_pitch_deg;
  std::optional<double> min_heading_change_deg;  // signed: positive = left
  std::optional<double> max_bus_utilization;
  std::optional<double> duty_factor_tolerance;  // check duty factor = (M-2)/M within this
};

struct Scenario {
  std::string name;
  std::string source_file;  // where it was read from ("" if built in code)
  double duration_s = 20.0;
  std::uint64_t seed = 1;
  Mode mode = Mode::lockstep;
  Gait gait = Gait::tripod;
  Direction direction = Direction::forward;
  double turn = 0.0;
  Hosting hosting = Hosting::distributed;
  double satellite_period_ms = 100.0;  // centralised: sensor/target exchange period (§2.4)
  std::vector<Command> commands;
  std::vector<TerrainFeature> terrain;
  BusConfig bus;
  PhysicsConfig physics;
  ControllerConfig controller;
  LockstepConfig lockstep;
  std::vector<Fault> faults;
  Expect expect;
};

// The run's last tick: ticks 0..last_tick(s) of controller.tick_ms each.
inline std::uint32_t last_tick(const Scenario& s) noexcept {
  return static_cast<std::uint32_t>(std::llround(s.duration_s / (s.controller.tick_ms / 1000.0)));
}

// Centralised hosting: control ticks per satellite period (a whole number, checked by the
// parser).
inline std::uint32_t satellite_period_ticks(const Scenario& s) noexcept {
  return static_cast<std::uint32_t>(std::llround(s.satellite_period_ms / s.controller.tick_ms));
}

// The command timeline as the body plays it: the initial gait, direction and turn at the
// first step, then every command whose time has come. Each call returns what changed.
struct TimelineStep {
  std::optional<int> stages;     // M (0 = stand)
  std::optional<int> direction;  // +1 forward, -1 backward
  std::optional<double> turn;
};
class CommandTimeline {
 public:
  explicit CommandTimeline(const Scenario& s) : scenario_(&s) {}
  TimelineStep advance_to(double sim_time);

 private:
  const Scenario* scenario_;
  bool initial_sent_ = false;
  std::size_t next_ = 0;
};

// When the scenario takes a controller process away: killed until restarted, paused until
// resumed. Physics and the bus use this to treat the node as absent at exact ticks,
// whatever the wall clock says, so fault runs stay deterministic.
struct AbsenceWindow {
  std::string process;  // body, leg_L1 .. leg_R3
  double from = 0.0;
  double to = 1e300;     // restart/resume time, or never
  bool restart = false;  // ends with a new process (kill .. restart), not a resume
};
std::vector<AbsenceWindow> absence_windows(const Scenario& s);
bool is_away(const std::vector<AbsenceWindow>& windows, std::string_view process,
             double t) noexcept;
// The window that has `process` away at t, or nullptr.
const AbsenceWindow* away_window(const std::vector<AbsenceWindow>& windows,
                                 std::string_view process, double t) noexcept;

}  // namespace hannibal::scenario
