// Helpers for the integration tests: spawn `hannibal launch` as a child process, wait for it
// with a wall-clock bound, read the run directory (files, JSON, CSV) and find processes by
// their command line.
#pragma once

#include <dirent.h>
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/model/node.hpp"

#ifndef HANNIBAL_BIN
#error "HANNIBAL_BIN must be the path of the hannibal executable"
#endif
#ifndef HANNIBAL_SCENARIOS
#error "HANNIBAL_SCENARIOS must be the scenarios/ directory"
#endif
#ifndef HANNIBAL_TEST_RUNS
#error "HANNIBAL_TEST_RUNS must be a directory under the build tree"
#endif

namespace hannibal::integration {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

inline constexpr const char* kProcesses[] = {"physics", "bus",    "body",   "leg_L1", "leg_L2",
                                             "leg_L3",  "leg_R1", "leg_R2", "leg_R3"};
inline constexpr const auto& kLegs = hannibal::model::kLegNames;  // node identity: model/node.hpp

inline fs::path hannibal_bin() {
  return HANNIBAL_BIN;
}
inline fs::path scenario(const std::string& file) {
  return fs::path(HANNIBAL_SCENARIOS) / file;
}
#ifdef HANNIBAL_TEST_SCENARIOS
inline fs::path test_scenario(const std::string& file) {
  return fs::path(HANNIBAL_TEST_SCENARIOS) / file;
}
#endif

// runs/<Suite>.<Test>, emptied: a place for this test's run directories and console output.
inline fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path dir =
      fs::path(HANNIBAL_TEST_RUNS) / (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Parses a JSON file; a missing or malformed file is a null value (tests assert on it).
inline json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return json::parse(in);
  } catch (const json::exception&) {
    return nullptr;
  }
}

inline std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  std::ptrdiff_t index(const std::string& column) const {
    const auto it = std::find(header.begin(), header.end(), column);
    return it == header.end() ? -1 : it - header.begin();
  }
  // Numeric value of a column in a row (NaN if absent or unparsable).
  double number(std::size_t row, const std::string& column) const {
    const std::ptrdiff_t i = index(column);
    if (i < 0 || row >= rows.size() || static_cast<std::size_t>(i) >= rows[row].size())
      return std::nan("");
    const std::string& s = rows[row][static_cast<std::size_t>(i)];
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    return (end == s.c_str() || *end != '\0') ? std::nan("") : v;
  }
  // Text of a column in a row ("" if absent).
  std::string text(std::size_t row, const std::string& column) const {
    const std::ptrdiff_t i = index(column);
    if (i < 0 || row >= rows.size() || static_cast<std::size_t>(i) >= rows[row].size()) return {};
    return rows[row][static_cast<std::size_t>(i)];
  }
};

inline Csv read_csv(const fs::path& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return csv;
  csv.header = split(line, ',');
  while (std::getline(in, line)) {
    if (!line.empty()) csv.rows.push_back(split(line, ','));
  }
  return csv;
}

// The argv of a running process (empty if it is gone, a zombie or not readable).
inline std::vector<std::string> cmdline_of(pid_t pid) {
  const std::string raw = read_file("/proc/" + std::to_string(pid) + "/cmdline");
  std::vector<std::string> args;
  std::string cur;
  for (char c : raw) {
    if (c == '\0') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) args.push_back(cur);
  return args;
}

// Live processes with an argument that is `dir` or a path inside it (every child of a run
// gets --run-dir DIR and --scenario DIR/scenario.yaml). `except` is left out (the launcher,
// whose --out is the same path).
inline std::vector<pid_t> processes_using(const fs::path& dir, pid_t except = 0) {
  const std::string d = dir.string();
  std::vector<pid_t> found;
  DIR* proc = opendir("/proc");
  if (proc == nullptr) return found;
  while (const dirent* e = readdir(proc)) {
    char* end = nullptr;
    const long pid = std::strtol(e->d_name, &end, 10);
    if (end == e->d_name || *end != '\0' || pid <= 0) continue;
    if (static_cast<pid_t>(pid) == except || static_cast<pid_t>(pid) == getpid()) continue;
    for (const std::string& a : cmdline_of(static_cast<pid_t>(pid))) {
      if (a == d || a.rfind(d + "/", 0) == 0) {
        found.push_back(static_cast<pid_t>(pid));
        break;
      }
    }
  }
  closedir(proc);
  return found;
}

inline std::string describe(const std::vector<pid_t>& pids) {
  std::string s;
  for (pid_t p : pids) {
    const auto args = cmdline_of(p);
    s += "\n  pid " + std::to_string(p) + ": " + (args.empty() ? std::string("?") : args[0]);
  }
  return s;
}

// A launcher started in the background; its stdout and stderr go to files.
struct Child {
  pid_t pid = -1;
  Clock::time_point started;
  fs::path stdout_path;
  fs::path stderr_path;
};

struct Result {
  int exit_code = -1;      // exit status if it exited normally, else -1
  int term_signal = 0;     // the signal that ended it, if any
  bool timed_out = false;  // it exceeded the limit and was killed
  double wall_s = 0.0;
  std::string out;
  std::string err;

  bool exited() const { return exit_code >= 0; }
  // For assertion messages: how it ended, and the tail of its output.
  std::string transcript() const {
    auto tail = [](const std::string& s) {
      return s.size() > 4000 ? "..." + s.substr(s.size() - 4000) : s;
    };
    std::string how = timed_out  ? "TIMED OUT and killed"
                      : exited() ? "exit " + std::to_string(exit_code)
                                 : "signal " + std::to_string(term_signal);
    return how + " after " + std::to_string(wall_s) + " s\n--- stdout ---\n" + tail(out) +
           "\n--- stderr ---\n" + tail(err);
  }
};

// Starts `hannibal ARGS...` with the working directory `cwd` (unchanged if empty).
inline Child spawn_hannibal(const std::vector<std::string>& args, const fs::path& log_prefix,
                            const fs::path& cwd = {}) {
  Child c;
  c.stdout_path = log_prefix.string() + ".stdout";
  c.stderr_path = log_prefix.string() + ".stderr";
  c.started = Clock::now();
  // If the test dies (ctest timeout), the launcher is told to stop and cleans up.
  cluster::SpawnOptions options;
  options.stdout_file = c.stdout_path;
  options.stderr_file = c.stderr_path;
  options.working_dir = cwd;
  options.parent_death_signal = SIGTERM;
  c.pid = cluster::spawn(hannibal_bin(), args, options);
  return c;
}

inline Result finished(Child& c, const cluster::ExitStatus& status) {
  Result res;
  res.wall_s = std::chrono::duration<double>(Clock::now() - c.started).count();
  res.exit_code = status.exit_code;
  res.term_signal = status.term_signal;
  res.out = read_file(c.stdout_path);
  res.err = read_file(c.stderr_path);
  c.pid = -1;
  return res;
}

// Non-blocking: the result if the child has exited.
inline std::optional<Result> poll_child(Child& c) {
  const std::optional<cluster::ExitStatus> status = cluster::poll_exit(c.pid);
  if (!status) return std::nullopt;
  return finished(c, *status);
}

// Waits at most `limit` (from the child's start); past it the launcher is killed (its
// children die with it: parent-death signal) and the result is marked timed out.
inline Result wait_child(Child& c, std::chrono::duration<double> limit) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      c.started + std::chrono::duration_cast<Clock::duration>(limit) - Clock::now());
  if (const auto status =
          cluster::wait_exit_for(c.pid, std::max(left, std::chrono::milliseconds(0)))) {
    return finished(c, *status);
  }
  Result res = finished(c, cluster::ExitStatus{});
  res.timed_out = true;
  return res;
}

inline Result run_hannibal(const std::vector<std::string>& args, const fs::path& log_prefix,
                           std::chrono::duration<double> limit, const fs::path& cwd = {}) {
  Child c = spawn_hannibal(args, log_prefix, cwd);
  return wait_child(c, limit);
}

// Polls `pred` every 20 ms until it holds or `limit` passes; returns whether it held.
template <typename Pred>
bool eventually(Pred pred, std::chrono::duration<double> limit) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(limit);
  for (;;) {
    if (pred()) return true;
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// The summary's entry for a process, or null.
inline json process_entry(const json& summary, const std::string& name) {
  if (!summary.contains("processes") || !summary["processes"].is_array()) return nullptr;
  for (const json& p : summary["processes"]) {
    if (p.value("name", std::string()) == name) return p;
  }
  return nullptr;
}

inline std::string joined_events(const json& entry) {
  std::string s;
  if (entry.is_object() && entry.contains("events") && entry["events"].is_array()) {
    for (const json& e : entry["events"])
      s += (e.is_string() ? e.get<std::string>() : e.dump()) + "; ";
  }
  return s;
}

}  // namespace hannibal::integration
