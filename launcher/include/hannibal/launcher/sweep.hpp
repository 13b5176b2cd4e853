// `hannibal sweep EXPERIMENT.yaml`: an experiment is a base scenario, axes (scenario key
// paths with lists of values or ranges), seeds and metrics. The grid (the product of the
// axes, times the seeds) runs as ordinary `hannibal launch` run directories, and the
// metrics of every run are tabulated (results.csv), aggregated per point (results.md) and
// plotted. Schema and files: docs/contracts.md, "hannibal sweep".
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

// One value of an axis: its text as written into the scenario, and where it came from in
// the experiment file (for errors found when the point is built).
struct AxisValue {
  std::string text;
  int line = 0;
  int column = 0;
};

struct Axis {
  std::string key_path;  // e.g. "bus.latency_ms"
  std::vector<AxisValue> values;
  bool log_scale = false;  // a `range` with scale: log (plots use a log x axis)
  int line = 0;
  int column = 0;
};

// A grid point: one value per axis (indices into Axis::values, in axis order).
struct Point {
  std::string name;  // readable and unique, e.g. "latency_ms-50_gait-tripod"
  std::vector<std::size_t> value_index;
};

// One run of the sweep: a point with a seed, its resolved scenario and where it goes.
struct SweepRun {
  std::size_t point = 0;  // index into Experiment::points
  std::uint64_t seed = 0;
  std::string name;           // "<point>-s<seed>", the run directory's name under runs/
  std::string scenario_yaml;  // the resolved scenario (scenario::to_yaml), seed included
};

struct Experiment {
  std::string name;
  std::filesystem::path file;
  std::vector<Axis> axes;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> metrics;  // as asked for, validated against metric_names()
  std::vector<Point> points;         // the product of the axes, first axis slowest
  std::vector<SweepRun> runs;        // points x seeds, point-major
};

// The metric names the sweep knows (docs/contracts.md lists their meaning), without the
// per-behaviour ones: behaviour_events.<behaviour>.activations / .active_s.
const std::vector<std::string>& metric_names();
bool is_metric(std::string_view name);

// Parses an experiment; relative `base` paths are resolved against `dir`. Builds every
// run's scenario through the scenario parser, so that a bad key path, a value out of range
// or an unknown metric is a scenario::ScenarioError with file:line:column before anything
// runs.
Experiment parse_experiment(std::string_view yaml_text, const std::string& file_name,
                            const std::filesystem::path& dir);
// Reads and parses a file (an unreadable file is a ScenarioError too).
Experiment load_experiment(const std::filesystem::path& path);

// The values of a `range {from, to, steps, scale}`: `steps` values from `from` to `to`
// inclusive, evenly spaced (lin) or evenly spaced in log (log, from and to > 0).
std::vector<double> range_values(double from, double to, int steps, bool log_scale);

// A short content hash (16 hex digits, FNV-1a 64) of a resolved scenario's text.
std::string scenario_hash(std::string_view resolved_yaml);
// A run directory a resumed sweep may keep: its summary says complete, it ran in the mode
// asked for (in-process or on the cluster: their timings and bus statistics differ) and its
// scenario.yaml hashes like `resolved_yaml`.
bool run_dir_is_complete(const std::filesystem::path& run_dir, std::string_view resolved_yaml,
                         bool in_process);

// How long one run may take on the wall before the sweep stops it (counted incomplete):
// `run_timeout_s` when given, else generous for the slowest mode, realtime at its factor.
double run_wall_limit_s(const scenario::Scenario& s, std::optional<double> run_timeout_s);

// Median, min and max of the finite values (NaN when there are none).
struct Aggregate {
  double median = 0.0;
  double min = 0.0;
  double max = 0.0;
  std::size_t n = 0;  // finite values
};
Aggregate aggregate(std::vector<double> values);

// The measurements of one run directory: the verdict and every metric of metric_names()
// plus the behaviour metrics (NaN where the run has no value, e.g. a crashed run).
struct RunMetrics {
  bool present = false;  // summary.json was readable
  bool complete = false;
  bool passed = false;
  std::map<std::string, double> values;
};
RunMetrics read_run_metrics(const std::filesystem::path& run_dir);

// Writes results.csv, results.md and (with gnuplot) plots/<metric>_vs_<axis>.png into
// `out`. Returns the plots drawn.
std::vector<std::filesystem::path> write_results(const Experiment& e,
                                                 const std::vector<RunMetrics>& metrics,
                                                 const std::filesystem::path& out);

struct SweepOptions {
  std::filesystem::path experiment_file;
  std::optional<std::filesystem::path> out;  // default runs/<experiment>-<timestamp>
  std::optional<int> jobs;                   // default: default_jobs(in_process)
  bool in_process = false;
  bool resume = false;
  bool progress = true;
  std::optional<double> run_timeout_s;  // default: run_wall_limit_s's own
  std::filesystem::path hannibal;       // the `hannibal` executable to run for each point
};

// In-process runs are one thread each: one per core. A cluster run keeps about a core
// busy, but its nine processes wake one another every tick; two runs on two cores make
// every wake-up wait for a core and starve each other: one per two cores.
int default_jobs(bool in_process);

// Runs the sweep; returns 0 when every run completed (whatever its verdict), 1 when a run
// did not complete or the sweep was interrupted, 2 for a bad experiment file.
int run_sweep(const SweepOptions& options);

}  // namespace hannibal::launcher
