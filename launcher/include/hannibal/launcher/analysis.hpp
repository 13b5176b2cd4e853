// Reading a run's CSV files and measuring the gait properties the paper states (§6.3).
// Used by the summary, `hannibal report` and the integration tests.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "hannibal/model/node.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

// A numeric CSV with a header row. Non-numeric cells read as NaN.
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;

  std::optional<std::size_t> find(const std::string& name) const;
  // Throws std::runtime_error naming the column when it is missing.
  std::size_t index(const std::string& name) const;
  std::vector<double> column(const std::string& name) const;
  std::size_t size() const noexcept { return rows.size(); }
};

// Throws std::runtime_error with the file name when the file cannot be read.
Table read_csv(const std::filesystem::path& path);

// The leg names of model/node.hpp, as strings for the CSV column lookups.
inline const std::array<std::string, model::kNumLegs> kLegs = [] {
  std::array<std::string, model::kNumLegs> legs;
  for (std::size_t i = 0; i < legs.size(); ++i) legs[i] = std::string(model::kLegNames[i]);
  return legs;
}();

// The duty factor measured from foot contact (the paper's): fraction of rows with t in
// [t_from, t_to) where `<leg>_contact` is 1.
double duty_factor(const Table& telemetry, const std::string& leg, double t_from, double t_to);
// The duty factor of the oscillator's phase flag: fraction of rows where `<leg>_recovery`
// is 0 (the controller's support phase, whatever the foot does).
double duty_factor_phase(const Table& telemetry, const std::string& leg, double t_from,
                         double t_to);
// For each recovery onset in [t_from, t_to) whose two recovery stages end before t_to: when
// the foot left the ground relative to the onset, and when it touched down relative to the
// end of the recovery (onset + 2 stages), in s. The contact-free stretch is the one around
// the middle of the recovery; NaN if the foot touched the ground there.
struct SwingContact {
  double lift_off_s;
  double touch_down_s;
};
std::vector<SwingContact> swing_contacts(const Table& telemetry, const std::string& leg,
                                         double t_from, double t_to, double stage_s);
// Times at which `<leg>_recovery` rises from 0 to 1 (lift-off commands), within [t_from, t_to).
std::vector<double> recovery_onsets(const Table& telemetry, const std::string& leg, double t_from,
                                    double t_to);
// Mean phase of b's onsets after a's onsets, as a fraction of `period` in [0, 1):
// 0.5 means 180 degrees out of phase. NaN when there are too few onsets.
double mean_phase_lag(const std::vector<double>& a, const std::vector<double>& b, double period);

// How often and how long a behaviour was active, from the telemetry's behaviours masks
// (`<leg>_behaviours`, `body_behaviours`; bit `bit`): activations count each host's
// rising edges, active_s sums each host's active rows (one tick each).
struct BehaviourActivity {
  int activations = 0;
  double active_s = 0.0;
  std::map<std::string, int> activations_by_host;
};
BehaviourActivity behaviour_activity(const Table& telemetry, unsigned bit);
// The first sim time at or after `from` when `host`'s behaviour bit `bit` is set ("L1" ..
// "R3", "body"); nullopt if it never is (or the column is missing).
std::optional<double> first_active(const Table& telemetry, const std::string& host, unsigned bit,
                                   double from);
// The first sim time at or after `from` when `host`'s bit `bit` is clear; nullopt if never.
std::optional<double> first_inactive(const Table& telemetry, const std::string& host, unsigned bit,
                                     double from);
// The first sim time at or after `from` when no host has bit `bit` set.
std::optional<double> first_clear(const Table& telemetry, unsigned bit, double from);

// What the network did once a fault was recognised at `at` (summary.json's faults), read
// from the telemetry: the gait's M just before the recognition and the first different M
// within kFaultResponseWindowS from it (a command before the recognition is not the
// response);
// when `leg`'s foot left the ground for good (off it for kLiftedClearS, or from then to the
// run's end, at least a second); the body's height change (median z over [at + 1, at + 3] s
// against [fault_t - 1, fault_t]; none for a fault in the first second).
inline constexpr double kFaultResponseWindowS = 10.0;
inline constexpr double kLiftedClearS = 2.0;
struct FaultResponse {
  std::optional<double> m_before;
  std::optional<double> m_after;
  std::optional<double> m_changed_t;
  std::optional<double> lifted_clear_t;
  std::optional<double> body_raise_m;
};
FaultResponse fault_response(const Table& telemetry, const std::string& leg, double fault_t,
                             double at);

struct Motion {
  double distance_m = 0.0;  // displacement along the start heading (+x)
  // Travel along the body's own heading, summed row by row (forward positive): the arc
  // length of a turn, negative walking backwards.
  double travel_m = 0.0;
  double lateral_m = 0.0;
  double heading_change_deg = 0.0;  // unwrapped, positive = left (counter-clockwise)
  double max_abs_roll_deg = 0.0;
  double max_abs_pitch_deg = 0.0;
  double min_z = 0.0;
  bool fell = false;
};
// Body motion over the rows with t in [t_from, t_to].
Motion motion(const Table& telemetry, double t_from = 0.0, double t_to = 1e300);

// The steady part of the initial gait: from two periods after the start to the first
// command that changes the gait or the direction (or `sim_end`), in whole periods.
std::pair<double, double> steady_window(const scenario::Scenario& s, double sim_end);

// How far the stride moves the body over [t_from, t_to] in the scenario's initial gait: one
// stride S every M-2 stages (each supporting leg moves S backwards over its M-2 support
// stages, all together), times the centre's share of it under the initial turn (the inner
// side's stride shrinks by 2|turn|: 1 - |turn|). NaN for a gait without a period (stand).
double predicted_distance_m(const scenario::Scenario& s, double t_from, double t_to);

// The longest stretch within [t_from, t_to) in which every leg's `<leg>_recovery` flag is 0
// (all legs in support), in s, when it is longer than `stage_s` (by more than half a row
// interval); 0 otherwise. A walking
// gait always has a leg in recovery, so such a stretch is the oscillator stalling.
double stall_s(const Table& telemetry, double stage_s, double t_from, double t_to);

}  // namespace hannibal::launcher
