// The run directory (docs/contracts.md, "The run directory"), shared by the cluster run and
// the in-process mode: where it goes, the resolved scenario, runs/latest, the files the
// contract promises, and the closing summary, plots and console report.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "hannibal/launcher/launch.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::launcher {

// Creates the directory (`--out`, or runs/<scenario>-<timestamp>[-N]) with logs/, writes
// scenario.yaml and, for runs under runs/, points runs/latest at it. Returns its absolute path.
std::filesystem::path open_run_dir(const LaunchOptions& options, const scenario::Scenario& s);

// Writes summary.json (after `amend` had its say), draws the plots if asked, prints the
// closing table and returns the exit code (0 passed, 1 failed or incomplete). Files the
// contract promises exist afterwards even if a process died before writing them.
int close_run_dir(const LaunchOptions& options, const RunFacts& facts,
                  const std::function<void(nlohmann::json&)>& amend = {});

// A run file read back: null if it is missing or not JSON (a process died before writing it).
nlohmann::json read_json(const std::filesystem::path& path);

// Local time as YYYYmmdd-HHMMSS, for default run and sweep directory names.
std::string timestamp();

}  // namespace hannibal::launcher
