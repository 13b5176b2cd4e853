#include "hannibal/launcher/supervisor.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace hannibal::launcher {

Supervisor::Supervisor(std::filesystem::path log_dir) : log_dir_(std::move(log_dir)) {
  std::filesystem::create_directories(log_dir_);
}

Supervisor::~Supervisor() {
  if (any_running()) stop_all(std::chrono::milliseconds(2000));
}

pid_t Supervisor::start(const ChildSpec& spec) {
  const std::string log_path = (log_dir_ / (spec.name + ".log")).string();
  std::vector<std::string> argv_storage;
  argv_storage.push_back(spec.program.string());
  argv_storage.insert(argv_storage.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  argv.reserve(argv_storage.size() + 1);
  for (auto& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = getpid();

  // Error pipe: the child writes errno there if exec fails; close-on-exec closes it on success.
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork " + spec.name + ": " + std::strerror(errno));
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);  // the launcher died before prctl took effect
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    execv(argv[0], argv.data());
    const int err = errno;
    (void)!write(pipe_fds[1], &err, sizeof err);
    _exit(127);
  }
  setpgid(pid, pid);  // also from the parent, so the group exists before we signal it
  close(pipe_fds[1]);
  int child_errno = 0;
  const ssize_t n = read(pipe_fds[0], &child_errno, sizeof child_errno);
  close(pipe_fds[0]);
  if (n == static_cast<ssize_t>(sizeof child_errno)) {
    waitpid(pid, nullptr, 0);
    throw std::runtime_error("exec " + spec.program.string() + " for " + spec.name + ": " + std::strerror(child_errno));
  }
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
  it->second.spec.args.resize(it->second.spec.args.size() - extra_args.size());  // keep the base spec
  ++it->second.restarts;
  return pid;
}

bool Supervisor::signal(const std::string& name, int signo, const std::string& why) {
  auto it = records_.find(name);
  if (it == records_.end() || !it->second.running) return false;
  if (::kill(-it->second.pid, signo) != 0) ::kill(it->second.pid, signo);
  it->second.events.push_back("sent signal " + std::to_string(signo) + (why.empty() ? "" : " (" + why + ")"));
  if (signo == SIGKILL && !why.empty()) it->second.killed_by_fault = true;
  return true;
}

std::vector<std::string> Supervisor::reap() {
  std::vector<std::string> exited;
  for (auto& [name, rec] : records_) {
    if (!rec.running) continue;
    int status = 0;
    const pid_t r = waitpid(rec.pid, &status, WNOHANG);
    if (r != rec.pid) continue;
    rec.running = false;
    if (WIFEXITED(status)) {
      rec.exit_code = WEXITSTATUS(status);
      rec.term_signal = 0;
      rec.events.push_back("exited with code " + std::to_string(rec.exit_code));
    } else if (WIFSIGNALED(status)) {
      rec.term_signal = WTERMSIG(status);
      rec.exit_code = 128 + rec.term_signal;
      rec.events.push_back("killed by signal " + std::to_string(rec.term_signal));
    }
    // Anything the child left in its group goes with it.
    ::kill(-rec.pid, SIGKILL);
    exited.push_back(name);
  }
  return exited;
}

void Supervisor::stop_all(std::chrono::milliseconds grace) {
  for (auto& [name, rec] : records_) {
    if (rec.running) {
      ::kill(-rec.pid, SIGCONT);  // a paused child must be able to act on SIGTERM
      ::kill(-rec.pid, SIGTERM);
    }
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (any_running() && std::chrono::steady_clock::now() < deadline) {
    reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (auto& [name, rec] : records_) {
    if (rec.running) {
      rec.events.emplace_back("did not stop within grace period: SIGKILL");
      ::kill(-rec.pid, SIGKILL);
    }
  }
  while (any_running()) {
    reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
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
