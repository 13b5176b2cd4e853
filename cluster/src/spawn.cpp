#include "hannibal/cluster/spawn.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace hannibal::cluster {

namespace {

// What the child reports through the error pipe when it cannot exec: the step and errno.
enum class ChildStep : int { stdout_file, stderr_file, working_dir, exec };

const char* describe(ChildStep step) {
  switch (step) {
    case ChildStep::stdout_file: return "open stdout file";
    case ChildStep::stderr_file: return "open stderr file";
    case ChildStep::working_dir: return "chdir";
    case ChildStep::exec: return "exec";
  }
  return "?";
}

// Child side, after fork: only async-signal-safe calls until exec.
[[noreturn]] void fail(int pipe_fd, ChildStep step) {
  const std::array<int, 2> report{static_cast<int>(step), errno};
  (void)!write(pipe_fd, report.data(), sizeof report);
  _exit(127);
}

ExitStatus decode(int status, const rusage& usage) {
  ExitStatus s;
  s.peak_rss_kb = usage.ru_maxrss;  // KiB on Linux
  if (WIFEXITED(status)) s.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) s.term_signal = WTERMSIG(status);
  return s;
}

}  // namespace

pid_t spawn(const std::filesystem::path& program, const std::vector<std::string>& args,
            const SpawnOptions& options) {
  // Everything the child needs is prepared before fork: it must not allocate.
  std::vector<std::string> argv_storage;
  argv_storage.reserve(args.size() + 1);
  argv_storage.push_back(program.string());
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(argv_storage.size() + 1);
  for (auto& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_path = options.stdout_file.string();
  const std::string err_path = options.stderr_file.string();
  const std::string dir = options.working_dir.string();
  const bool shared_file = !out_path.empty() && out_path == err_path;
  const int file_flags = O_WRONLY | O_CREAT | (options.append ? O_APPEND : O_TRUNC);
  const pid_t parent = getpid();

  // Error pipe: the child reports there why it could not exec; close-on-exec closes it on success.
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
  const pid_t pid = fork();
  if (pid < 0) {
    const int err = errno;
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    throw std::runtime_error("fork for " + program.string() + ": " + std::strerror(err));
  }
  if (pid == 0) {
    if (options.own_process_group) setpgid(0, 0);
    if (options.parent_death_signal != 0) {
      prctl(PR_SET_PDEATHSIG, options.parent_death_signal);
      if (getppid() != parent) _exit(127);  // the parent died before prctl took effect
    }
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    if (!out_path.empty()) {
      const int fd = open(out_path.c_str(), file_flags, 0644);
      if (fd < 0) fail(pipe_fds[1], ChildStep::stdout_file);
      dup2(fd, STDOUT_FILENO);
      if (shared_file) dup2(fd, STDERR_FILENO);
      close(fd);
    }
    if (!err_path.empty() && !shared_file) {
      const int fd = open(err_path.c_str(), file_flags, 0644);
      if (fd < 0) fail(pipe_fds[1], ChildStep::stderr_file);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, STDIN_FILENO);
      close(devnull);
    }
    if (!dir.empty() && chdir(dir.c_str()) != 0) fail(pipe_fds[1], ChildStep::working_dir);
    execv(argv[0], argv.data());
    fail(pipe_fds[1], ChildStep::exec);
  }
  if (options.own_process_group)
    setpgid(pid, pid);  // also from the parent, so the group exists before it is signalled
  close(pipe_fds[1]);
  std::array<int, 2> report{};
  ssize_t n = 0;
  do {
    n = read(pipe_fds[0], report.data(), sizeof report);
  } while (n < 0 && errno == EINTR);
  close(pipe_fds[0]);
  if (n == static_cast<ssize_t>(sizeof report)) {
    wait_exit(pid);
    throw std::runtime_error(std::string(describe(static_cast<ChildStep>(report[0]))) + " for " +
                             program.string() + ": " + std::strerror(report[1]));
  }
  return pid;
}

std::optional<ExitStatus> poll_exit(pid_t pid) {
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, WNOHANG, &usage) != pid) return std::nullopt;
  return decode(status, usage);
}

ExitStatus wait_exit(pid_t pid) {
  int status = 0;
  rusage usage{};
  pid_t r = 0;
  do {
    r = wait4(pid, &status, 0, &usage);
  } while (r < 0 && errno == EINTR);
  if (r != pid)
    throw std::runtime_error("wait4 " + std::to_string(pid) + ": " + std::strerror(errno));
  return decode(status, usage);
}

long own_peak_rss_kb() noexcept {
  rusage usage{};
  return getrusage(RUSAGE_SELF, &usage) == 0 ? usage.ru_maxrss : 0;
}

std::optional<ExitStatus> wait_exit_for(pid_t pid, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  for (;;) {
    if (std::optional<ExitStatus> status = poll_exit(pid)) return status;
    if (std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  wait_exit(pid);
  return std::nullopt;
}

}  // namespace hannibal::cluster
