#include "hannibal/launcher/run_dir.hpp"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hannibal/cluster/control.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/model/node.hpp"
#include "hannibal/scenario/commands_csv.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {

namespace {

// runs/latest points at the newest run made under runs/ (relative link, so the tree can move).
void update_latest(const std::filesystem::path& run_dir) {
  const std::filesystem::path link = run_dir.parent_path() / "latest";
  std::error_code ec;
  std::filesystem::remove(link, ec);
  std::filesystem::create_directory_symlink(run_dir.filename(), link, ec);
}

void print_report(const nlohmann::json& summary, const RunFacts& facts,
                  const std::vector<std::filesystem::path>& plots) {
  std::printf("\n%-22s %s\n", "scenario", summary["scenario"].get<std::string>().c_str());
  std::printf("%-22s %.2f s sim, %.2f s wall, %.2fx real time%s\n", "time",
              summary["sim_time_s"].get<double>(), summary["wall_time_s"].get<double>(),
              summary["real_time_factor"].get<double>(), facts.complete ? "" : "  (INCOMPLETE)");
  if (summary.contains("in_process")) {
    const auto& ip = summary["in_process"];
    std::printf("%-22s %s: physics %.2f s, controllers %.2f s, bus %.2f s\n", "in-process",
                ip["hosting"].get<std::string>().c_str(), ip["physics_s"].get<double>(),
                ip["controller_s"].get<double>(), ip["bus_s"].get<double>());
  }
  std::printf("%-22s %.3f m, heading %+.1f deg, %s\n", "distance",
              summary["distance_m"].get<double>(), summary["heading_change_deg"].get<double>(),
              summary["fell"].get<bool>() ? "FELL" : "no fall");
  std::printf("%-22s roll %.2f deg, pitch %.2f deg\n", "max tilt",
              summary["max_abs_roll_deg"].get<double>(),
              summary["max_abs_pitch_deg"].get<double>());
  std::string duty;
  for (const std::string& leg : kLegs) {
    const auto& d = summary["duty_factor"][leg];
    char buf[32];
    std::snprintf(buf, sizeof buf, " %s %.2f", leg.c_str(),
                  d.is_number() ? d.get<double>() : std::nan(""));
    duty += buf;
  }
  std::printf("%-22s%s\n", "duty factor", duty.c_str());
  const auto& bus = summary["bus"];
  std::printf("%-22s %.2f %% used, %s frames, %s dropped, %s NACKed\n", "bus",
              100.0 * bus.value("utilization", 0.0),
              bus.value("frames", nlohmann::json(0)).dump().c_str(),
              bus.value("dropped", nlohmann::json(0)).dump().c_str(),
              bus.value("nacked", nlohmann::json(0)).dump().c_str());
  std::printf("%-22s %s\n", "deadline misses", summary["deadline_misses"].dump().c_str());
  for (const char* key : {"tick_lateness_us", "wake_lateness_us"}) {
    if (!summary.contains("physics") || !summary["physics"].contains(key)) continue;
    const auto& l = summary["physics"][key];
    std::printf("%-22s p50 %s us, p99 %s us, max %s us\n",
                key[0] == 't' ? "tick start lateness" : "wake-up lateness", l["p50"].dump().c_str(),
                l["p99"].dump().c_str(), l["max"].dump().c_str());
  }
  const auto& rss = summary["peak_rss_kb"];
  std::printf("%-22s %.1f MiB total (launcher %.1f, processes %.1f)\n", "peak RSS",
              rss["total"].get<double>() / 1024.0, rss["launcher"].get<double>() / 1024.0,
              rss["processes"].get<double>() / 1024.0);
  for (const auto& c : summary["checks"]) {
    std::printf("  [%s] %-20s %s\n", c["passed"].get<bool>() ? "pass" : "FAIL",
                c["name"].get<std::string>().c_str(), c["detail"].get<std::string>().c_str());
  }
  std::printf("%-22s %s\n", "verdict", summary["passed"].get<bool>() ? "PASSED" : "FAILED");
  std::printf("%-22s %s\n", "run directory", facts.run_dir.string().c_str());
  for (const auto& p : plots) std::printf("%-22s %s\n", "plot", p.string().c_str());
  std::fflush(stdout);
}

}  // namespace

std::filesystem::path open_run_dir(const LaunchOptions& o, const scenario::Scenario& s) {
  std::filesystem::path dir;
  if (o.out) {
    dir = *o.out;
  } else {
    const std::filesystem::path base = std::filesystem::path("runs") / (s.name + "-" + timestamp());
    dir = base;
    for (int i = 2; std::filesystem::exists(dir); ++i)
      dir = base.string() + "-" + std::to_string(i);
  }
  std::filesystem::create_directories(dir / "logs");
  dir = std::filesystem::absolute(dir);
  // A directory given again (--out) keeps nothing of its last run: the summary and the
  // replay are made from what the processes write, and a file this run does not write
  // (commands.csv, a controller's stats) would otherwise be taken for this run's.
  std::vector<std::filesystem::path> stale = {"telemetry.csv",
                                              "bus.csv",
                                              "bus_stats.json",
                                              "bus_utilization.csv",
                                              "physics_stats.json",
                                              "summary.json",
                                              std::string(scenario::kCommandsCsvFile)};
  for (const std::string_view process : model::kProcessNames) {
    stale.push_back(std::filesystem::path("logs") / (std::string(process) + ".log"));
    stale.push_back(cluster::controller_stats_path({}, process));
  }
  for (const std::filesystem::path& file : stale) {
    std::error_code ec;
    std::filesystem::remove(dir / file, ec);  // absent: nothing to do
  }
  std::ofstream(dir / "scenario.yaml") << scenario::to_yaml(s);
  if (!o.out) update_latest(dir);
  if (o.on_run_dir) o.on_run_dir(dir);
  return dir;
}

namespace {

struct InjectedRecord {
  std::vector<scenario::RecordedFault> replayable;  // applied, in a form the parser accepts
  nlohmann::json json = nlohmann::json::array();    // all, with the stage that took them
};

// The `injected_faults` of physics_stats.json, bus_stats.json and the controllers'
// <process>_stats.json (their wire faults; a missing or torn file has none; an entry that
// does not parse is reported and left out of the replay).
InjectedRecord read_injected_faults(const std::filesystem::path& run_dir) {
  InjectedRecord out;
  std::vector<std::pair<std::string, std::string>> files = {{"physics_stats.json", "physics"},
                                                            {"bus_stats.json", "bus"}};
  for (model::NodeId n = 0; n < model::kNodeCount; ++n) {
    const std::string process(model::process_name(n));
    files.emplace_back(cluster::controller_stats_path({}, process).string(), process);
  }
  for (const auto& [file, stage] : files) {
    nlohmann::json stats;
    try {
      std::ifstream in(run_dir / file);
      if (!in) continue;
      stats = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
      continue;
    }
    const nlohmann::json list = stats.value("injected_faults", nlohmann::json::array());
    if (!list.is_array()) continue;
    for (const nlohmann::json& entry : list) {
      if (!entry.is_object()) continue;
      nlohmann::json row = entry;
      row["stage"] = stage;
      out.json.push_back(row);
      try {
        if (!entry.value("applied", false)) continue;
        scenario::RecordedFault r;
        r.fault = scenario::parse_fault_text(entry.value("fault", std::string()),
                                             file + " injected_faults");
        r.tick = entry.value("tick", 0U);
        out.replayable.push_back(r);
      } catch (const std::exception& e) {  // ScenarioError, or a mistyped entry
        std::cout << "[hannibal] an injected fault left out of scenario.yaml: " << e.what() << "\n";
      }
    }
  }
  return out;
}

}  // namespace

int close_run_dir(const LaunchOptions& options, const RunFacts& run_facts,
                  const std::function<void(nlohmann::json&)>& amend) {
  // A driven run: scenario.yaml gets the drive commands at the ticks the body applied them,
  // so that it replays the run; the summary is the replay's too (its steady window ends at
  // the first gait or direction command).
  RunFacts facts = run_facts;
  std::optional<scenario::Scenario> driven;
  const std::filesystem::path record = facts.run_dir / std::string(scenario::kCommandsCsvFile);
  std::size_t skipped = 0;
  const std::vector<scenario::RecordedCommand> rows = scenario::read_commands_csv(record, &skipped);
  if (skipped > 0)
    std::cout << "[hannibal] " << record.string() << ": " << skipped
              << " row(s) not understood, left out of scenario.yaml\n";
  if (!rows.empty() && facts.scenario) {
    driven = scenario::with_recorded_commands(*facts.scenario, rows);
    facts.scenario = &*driven;
    std::ofstream(facts.run_dir / "scenario.yaml") << scenario::to_yaml(*driven);
    std::cout << "[hannibal] " << rows.size()
              << " drive command(s) recorded: scenario.yaml replays them\n";
  }
  if (!std::filesystem::exists(record)) std::ofstream(record) << scenario::kCommandsCsvHeader;
  // Faults injected at run time (`hannibal inject`): physics and the bus say which they
  // applied at which tick; scenario.yaml gets them there, so that it replays the run.
  const InjectedRecord injected = read_injected_faults(facts.run_dir);
  std::optional<scenario::Scenario> with_faults;
  if (!injected.replayable.empty() && facts.scenario) {
    with_faults = scenario::with_injected_faults(*facts.scenario, injected.replayable);
    facts.scenario = &*with_faults;
    std::ofstream(facts.run_dir / "scenario.yaml") << scenario::to_yaml(*with_faults);
    std::cout << "[hannibal] " << injected.replayable.size()
              << " injected fault(s) recorded: scenario.yaml replays them\n";
  }
  nlohmann::json summary = build_summary(facts);
  summary["injected_faults"] = injected.json;
  if (amend) amend(summary);
  std::ofstream(facts.run_dir / "summary.json") << summary.dump(2) << "\n";
  for (const char* file : {"telemetry.csv", "bus.csv"}) {
    if (!std::filesystem::exists(facts.run_dir / file)) std::ofstream(facts.run_dir / file).flush();
  }
  std::vector<std::filesystem::path> plots;
  if (options.plots) {
    try {
      plots = draw_report(facts.run_dir);
    } catch (const std::exception& e) {
      std::cout << "[hannibal] no plots: " << e.what() << "\n";
    }
  }
  print_report(summary, facts, plots);
  return summary["passed"].get<bool>() ? kExitOk : kExitExpectationsFailed;
}

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

nlohmann::json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

}  // namespace hannibal::launcher
