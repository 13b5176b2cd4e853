// `hannibal launch`: start the cluster on a fresh domain, run the scenario, supervise,
// record the run directory and judge the expectations.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "hannibal/launcher/analysis.hpp"
#include "hannibal/launcher/inprocess.hpp"
#include "hannibal/launcher/supervisor.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

struct LaunchOptions {
  std::filesystem::path scenario_file;
  std::optional<std::filesystem::path> out;  // default runs/<scenario>-<timestamp>
  std::optional<std::uint64_t> seed;
  std::optional<scenario::Mode> mode;
  std::optional<double> duration_s;
  std::optional<int> actuation_delay_ticks;  // overrides lockstep.actuation_delay_ticks
  std::optional<std::uint32_t> domain;       // default: a free one
  std::filesystem::path bin_dir;             // where the process executables are
  bool progress = true;                      // the once-a-second progress line
  bool plots = true;                         // draw the report plots at the end
  double startup_timeout_s = 60.0;           // all processes ready and matched
  // Run everything in this process (no DDS): the performance baseline and a fast path.
  bool in_process = false;
  std::optional<scenario::Hosting> hosting;  // overrides the scenario's hosting
  // Overrides the scenario's lockstep.realtime_priority.
  std::optional<int> realtime_priority;
  // --view: serve the web viewer of the run directory while the run goes (viewer/).
  struct View {
    int port = 0;  // 0: a free one
    std::string bind = "127.0.0.1";
    std::filesystem::path web_root;  // the page (viewer::default_web_root)
    // Where the page's drive requests go (viewer::ControlSink: "" accepted, else why not);
    // none: the page's controls are off and requests get 409.
    std::function<std::string(std::string_view request)> control;
  };
  std::optional<View> view;
  // Called by open_run_dir once the directory and its scenario.yaml exist.
  std::function<void(const std::filesystem::path&)> on_run_dir;
  // Appended to every progress line when it returns text (--view: the viewer's URL).
  std::function<std::string()> progress_note;
  // Called by a cluster run once it has its DDS domain, before any process starts.
  std::function<void(std::uint32_t domain)> on_domain;
  // A multi-host run: the placement file (hosts.hpp); without it every process runs here.
  std::optional<std::filesystem::path> hosts_file;
};

// Runs everything; returns the contract's exit code (0 passed, 1 failed/incomplete, 2 bad input).
int launch(const LaunchOptions& options);

// What a finished (or interrupted) run measured, merged into summary.json.
struct RunFacts {
  const scenario::Scenario* scenario = nullptr;
  std::filesystem::path run_dir;
  std::uint32_t domain_id = 0;
  double wall_time_s = 0.0;
  double startup_s = 0.0;   // cluster: first spawn to START (every process ready and matched)
  double shutdown_s = 0.0;  // cluster: end of the run to the last child reaped
  bool complete = false;
  std::string incomplete_reason;
  const ProcessSupervisor* supervisor = nullptr;
  nlohmann::json hosts;  // multi-host runs: the agents, their processes, a host lost
  nlohmann::json afsm_count = nlohmann::json::object();
};

// Builds summary.json from the run directory's files and the facts; never throws on a
// missing or truncated file (a crashed run still gets a summary, marked incomplete).
nlohmann::json build_summary(const RunFacts& facts);

// The expectations of the scenario as checks against a summary (the summary's own
// measurements must already be in it).
nlohmann::json evaluate_checks(const scenario::Scenario& s, const nlohmann::json& summary,
                               const Table* telemetry);

// `hannibal report RUN_DIR`: gait diagram and bus utilisation plots (PNG via gnuplot).
// Returns the files written; throws std::runtime_error if it cannot.
std::vector<std::filesystem::path> draw_report(const std::filesystem::path& run_dir);

}  // namespace hannibal::launcher
