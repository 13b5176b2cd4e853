#include "hannibal/launcher/supervisor.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/spawn.hpp"

namespace hannibal::launcher {

using cluster::ExitStatus;
using cluster::open_pidfd;
using cluster::poll_exit;
using cluster::spawn;
using cluster::SpawnOptions;
using cluster::wait_exit;
using cluster::wait_for_any_exit;

Supervisor::Supervisor(std::filesystem::path log_dir) : log_dir_(std::move(log_dir)) {
  std::filesystem::create_directories(log_dir_);
}

Supervisor::~Supervisor() {
  try {
    if (any_running()) stop_all(std::chrono::milliseconds(2000));
  } catch (const std::exception& e) {
    // A destructor must not throw: SIGKILL every group left and reap them blocking.
    spdlog::error("stopping the children: {}; killing them", e.what());
    for (auto& [name, rec] : records_) {
      if (!rec.running) continue;
      ::kill(-rec.pid, SIGKILL);
      ::waitpid(rec.pid, nullptr, 0);
      rec.running = false;
    }
  }
  for (const auto& [name, fd] : pidfds_) ::close(fd);
}

pid_t Supervisor::start(const ChildSpec& spec) {
  const std::filesystem::path log = log_dir_ / (spec.name + ".log");
  // Its own group, so a signal reaches anything it spawns; killed with the launcher, even
  // when the launcher is SIGKILLed.
  SpawnOptions options;
  options.stdout_file = options.stderr_file = log;
  options.append = true;
  options.own_process_group = true;
  options.parent_death_signal = SIGKILL;
  pid_t pid = -1;
  try {
    pid = spawn(spec.program, spec.args, options);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(spec.name + ": " + e.what());
  }
  int pidfd = -1;
  try {
    pidfd = open_pidfd(pid);
  } catch (const std::runtime_error& e) {
    ::kill(-pid, SIGKILL);
    wait_exit(pid);
    throw std::runtime_error(spec.name + ": " + e.what());
  }
  if (auto old = pidfds_.find(spec.name); old != pidfds_.end()) ::close(old->second);
  pidfds_[spec.name] = pidfd;
  auto [it, inserted] = records_.try_emplace(spec.name);
  ChildRecord& rec = it->second;
  if (inserted) order_.push_back(spec.name);
  rec.spec = spec;
  rec.pid = pid;
  rec.running = true;
  rec.killed_by_fault = false;
  ++rec.starts;
  rec.events.push_back("started pid " + std::to_string(pid));
  return pid;
}

pid_t Supervisor::restart(const std::string& name, const std::vector<std::string>& extra_args) {
  auto it = records_.find(name);
  if (it == records_.end()) throw std::runtime_error("restart: unknown process '" + name + "'");
  if (it->second.running) throw std::runtime_error("restart: '" + name + "' is still running");
  ChildSpec spec = it->second.spec;
  spec.args.insert(spec.args.end(), extra_args.begin(), extra_args.end());
  const pid_t pid = start(spec);
  it->second.spec.args.resize(it->second.spec.args.size() -
                              extra_args.size());  // keep the base spec
  ++it->second.restarts;
  return pid;
}

bool Supervisor::signal(const std::string& name, int signo, const std::string& why) {
  auto it = records_.find(name);
  if (it == records_.end() || !it->second.running) return false;
  if (::kill(-it->second.pid, signo) != 0) ::kill(it->second.pid, signo);
  it->second.events.push_back("sent signal " + std::to_string(signo) +
                              (why.empty() ? "" : " (" + why + ")"));
  if (signo == SIGKILL && !why.empty()) it->second.killed_by_fault = true;
  return true;
}

std::vector<std::string> Supervisor::reap() {
  std::vector<std::string> exited;
  for (auto& [name, rec] : records_) {
    if (!rec.running) continue;
    const std::optional<ExitStatus> status = poll_exit(rec.pid);
    if (!status) continue;
    rec.running = false;
    rec.exit_code = status->code();
    rec.term_signal = status->term_signal;
    rec.peak_rss_kb = std::max(rec.peak_rss_kb, status->peak_rss_kb);
    rec.events.push_back(status->term_signal != 0
                             ? "killed by signal " + std::to_string(status->term_signal)
                             : "exited with code " + std::to_string(status->exit_code));
    // Anything the child left in its group goes with it.
    ::kill(-rec.pid, SIGKILL);
    if (auto fd = pidfds_.find(name); fd != pidfds_.end()) {
      ::close(fd->second);
      pidfds_.erase(fd);
    }
    exited.push_back(name);
  }
  return exited;
}

bool Supervisor::wait_for_exit(std::chrono::milliseconds timeout) {
  std::vector<int> fds;
  for (const auto& [name, rec] : records_) {
    if (!rec.running) continue;
    if (auto fd = pidfds_.find(name); fd != pidfds_.end()) fds.push_back(fd->second);
  }
  return !fds.empty() && wait_for_any_exit(fds, timeout);
}

void Supervisor::stop_all(std::chrono::milliseconds grace) {
  for (auto& [name, rec] : records_) {
    if (rec.running) {
      ::kill(-rec.pid, SIGCONT);  // a paused child must be able to act on SIGTERM
      ::kill(-rec.pid, SIGTERM);
    }
  }
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + grace;
  for (reap(); any_running() && Clock::now() < deadline; reap()) {
    wait_for_exit(std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()));
  }
  for (auto& [name, rec] : records_) {
    if (rec.running) {
      rec.events.emplace_back("did not stop within grace period: SIGKILL");
      ::kill(-rec.pid, SIGKILL);
    }
  }
  // SIGKILL cannot be refused: each wait ends with a child's end.
  for (reap(); any_running(); reap()) wait_for_exit(std::chrono::seconds(1));
}

bool Supervisor::any_running() const {
  for (const auto& [name, rec] : records_) {
    if (rec.running) return true;
  }
  return false;
}

bool Supervisor::running(const std::string& name) const {
  auto it = records_.find(name);
  return it != records_.end() && it->second.running;
}

}  // namespace hannibal::launcher
