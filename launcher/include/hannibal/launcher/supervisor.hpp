// Starts, signals, reaps and records the cluster's child processes. Each child gets its
// own process group (so a signal reaches anything it spawns) and a parent-death signal
// (so nothing outlives the launcher, even when the launcher is SIGKILLed).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace hannibal::launcher {

struct ChildSpec {
  std::string name;  // process name of the contract: physics, bus, leg_L1 ...
  std::filesystem::path program;
  std::vector<std::string> args;  // without argv[0]
  bool required = false;          // the run cannot go on without it
};

struct ChildRecord {
  ChildSpec spec;
  pid_t pid = -1;
  bool running = false;
  int exit_code = 0;    // last exit: code, or 128 + signal
  int term_signal = 0;  // signal that ended it, 0 if it exited
  int restarts = 0;
  int starts = 0;
  bool killed_by_fault = false;
  long peak_rss_kb = 0;  // peak resident set in KiB, the largest of its starts (0 until reaped)
  std::vector<std::string> events;  // "started pid 123", "killed by signal 9 (fault)", ...
};

class Supervisor {
 public:
  explicit Supervisor(std::filesystem::path log_dir);
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;
  ~Supervisor();  // stops whatever is still running

  // Starts a child (or restarts one of the same name). Throws std::runtime_error when
  // fork or exec fails. stdout/stderr go to <log_dir>/<name>.log (appended).
  pid_t start(const ChildSpec& spec);
  pid_t restart(const std::string& name, const std::vector<std::string>& extra_args);
  // Sends `signo` to the child's process group; false if it is not running.
  bool signal(const std::string& name, int signo, const std::string& why = {});
  // Reaps every exited child without blocking; returns the names that exited.
  std::vector<std::string> reap();
  // Blocks until a running child has ended (reap() then reaps it) or `timeout` passes; true
  // if one has. Waits on the children's pidfds: no polling.
  bool wait_for_exit(std::chrono::milliseconds timeout) const;
  // SIGTERM to every running child, up to `grace` for them to exit, then SIGKILL; reaps all.
  void stop_all(std::chrono::milliseconds grace);
  bool any_running() const;
  bool running(const std::string& name) const;
  const std::map<std::string, ChildRecord>& records() const noexcept { return records_; }
  std::vector<std::string> order() const { return order_; }

 private:
  std::filesystem::path log_dir_;
  std::map<std::string, ChildRecord> records_;
  std::map<std::string, int> pidfds_;  // of the running children, closed when reaped
  std::vector<std::string> order_;
};

}  // namespace hannibal::launcher
