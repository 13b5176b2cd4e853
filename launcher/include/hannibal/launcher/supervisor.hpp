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

// What a cluster run needs of whoever runs its nine processes: the Supervisor below on this
// host, or RemoteSupervisor (remote.hpp) through the agents of a multi-host run.
class ProcessSupervisor {
 public:
  ProcessSupervisor() = default;
  ProcessSupervisor(const ProcessSupervisor&) = delete;
  ProcessSupervisor& operator=(const ProcessSupervisor&) = delete;
  virtual ~ProcessSupervisor() = default;

  virtual pid_t start(const ChildSpec& spec) = 0;
  virtual pid_t restart(const std::string& name, const std::vector<std::string>& extra_args) = 0;
  virtual bool signal(const std::string& name, int signo, const std::string& why) = 0;
  virtual std::vector<std::string> reap() = 0;
  virtual bool wait_for_exit(std::chrono::milliseconds timeout) = 0;
  virtual void stop_all(std::chrono::milliseconds grace) = 0;
  virtual bool any_running() const = 0;
  virtual bool running(const std::string& name) const = 0;
  virtual const std::map<std::string, ChildRecord>& records() const = 0;
  virtual std::vector<std::string> order() const = 0;
  // Why the run cannot go on although no process of it reported an end (a host lost), or
  // empty.
  virtual std::string failure() const { return {}; }
};

class Supervisor final : public ProcessSupervisor {
 public:
  explicit Supervisor(std::filesystem::path log_dir);
  ~Supervisor() override;  // stops whatever is still running

  // Starts a child (or restarts one of the same name). Throws std::runtime_error when
  // fork or exec fails. stdout/stderr go to <log_dir>/<name>.log (appended).
  pid_t start(const ChildSpec& spec) override;
  pid_t restart(const std::string& name, const std::vector<std::string>& extra_args) override;
  // Sends `signo` to the child's process group; false if it is not running.
  bool signal(const std::string& name, int signo, const std::string& why) override;
  bool signal(const std::string& name, int signo) { return signal(name, signo, {}); }
  // Reaps every exited child without blocking; returns the names that exited.
  std::vector<std::string> reap() override;
  // Blocks until a running child has ended (reap() then reaps it) or `timeout` passes; true
  // if one has. Waits on the children's pidfds: no polling.
  bool wait_for_exit(std::chrono::milliseconds timeout) override;
  // SIGTERM to every running child, up to `grace` for them to exit, then SIGKILL; reaps all.
  void stop_all(std::chrono::milliseconds grace) override;
  bool any_running() const override;
  bool running(const std::string& name) const override;
  const std::map<std::string, ChildRecord>& records() const noexcept override { return records_; }
  std::vector<std::string> order() const override { return order_; }

 private:
  std::filesystem::path log_dir_;
  std::map<std::string, ChildRecord> records_;
  std::map<std::string, int> pidfds_;  // of the running children, closed when reaped
  std::vector<std::string> order_;
};

}  // namespace hannibal::launcher
