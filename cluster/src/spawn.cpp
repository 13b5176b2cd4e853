#include "hannibal/cluster/spawn.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace hannibal::cluster {

namespace {

constexpr std::size_t kChildStackBytes = std::size_t{64} * 1024;

// The step at which the child failed when it cannot exec.
enum class ChildStep : int { parent_gone, stdout_file, stderr_file, working_dir, exec };

const char* describe(ChildStep step) {
  switch (step) {
    case ChildStep::parent_gone: return "the parent died before the child started";
    case ChildStep::stdout_file: return "open stdout file";
    case ChildStep::stderr_file: return "open stderr file";
    case ChildStep::working_dir: return "chdir";
    case ChildStep::exec: return "exec";
  }
  return "?";
}

// What the child needs, prepared by the parent before the clone: the child runs in the
// parent's memory (CLONE_VM) and must not allocate.
struct ChildPlan {
  char* const* argv = nullptr;
  const char* out_path = nullptr;  // nullptr: inherit
  const char* err_path = nullptr;
  const char* dir = nullptr;
  bool shared_file = false;
  int file_flags = 0;
  bool own_process_group = false;
  int parent_death_signal = 0;
  pid_t parent = 0;
  // Written by the child when it cannot exec; read by the parent once it resumes.
  int failed_step = -1;
  int failed_errno = 0;
};

// Child side, after the clone: only async-signal-safe calls until exec.
[[noreturn]] void fail(ChildPlan& plan, ChildStep step) {
  plan.failed_errno = errno;
  plan.failed_step = static_cast<int>(step);
  _exit(127);
}

int run_child(void* arg) {
  ChildPlan& plan = *static_cast<ChildPlan*>(arg);
  // Signals arrive blocked (the parent blocked them all around the clone): no handler of the
  // parent's may run on its memory, so every handler goes back to the default first.
  for (int signo = 1; signo < NSIG; ++signo) {
    struct sigaction action {};
    if (sigaction(signo, nullptr, &action) == 0 && action.sa_handler != SIG_DFL &&
        action.sa_handler != SIG_IGN) {
      action.sa_handler = SIG_DFL;
      action.sa_flags = 0;
      sigaction(signo, &action, nullptr);
    }
  }
  if (plan.own_process_group) setpgid(0, 0);
  if (plan.parent_death_signal != 0) {
    prctl(PR_SET_PDEATHSIG, plan.parent_death_signal);
    if (getppid() != plan.parent) {  // the parent died before prctl took effect
      errno = ESRCH;
      fail(plan, ChildStep::parent_gone);
    }
  }
  if (plan.out_path != nullptr) {
    const int fd = open(plan.out_path, plan.file_flags, 0644);
    if (fd < 0) fail(plan, ChildStep::stdout_file);
    dup2(fd, STDOUT_FILENO);
    if (plan.shared_file) dup2(fd, STDERR_FILENO);
    close(fd);
  }
  if (plan.err_path != nullptr && !plan.shared_file) {
    const int fd = open(plan.err_path, plan.file_flags, 0644);
    if (fd < 0) fail(plan, ChildStep::stderr_file);
    dup2(fd, STDERR_FILENO);
    close(fd);
  }
  const int devnull = open("/dev/null", O_RDONLY);
  if (devnull >= 0) {
    dup2(devnull, STDIN_FILENO);
    close(devnull);
  }
  if (plan.dir != nullptr && chdir(plan.dir) != 0) fail(plan, ChildStep::working_dir);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  execv(plan.argv[0], plan.argv);
  fail(plan, ChildStep::exec);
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
  // Everything the child needs is prepared before the clone: it must not allocate.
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
  ChildPlan plan;
  plan.argv = argv.data();
  plan.out_path = out_path.empty() ? nullptr : out_path.c_str();
  plan.err_path = err_path.empty() ? nullptr : err_path.c_str();
  plan.dir = dir.empty() ? nullptr : dir.c_str();
  plan.shared_file = !out_path.empty() && out_path == err_path;
  plan.file_flags = O_WRONLY | O_CREAT | (options.append ? O_APPEND : O_TRUNC);
  plan.own_process_group = options.own_process_group;
  plan.parent_death_signal = options.parent_death_signal;
  plan.parent = getpid();
  std::vector<std::byte> stack(kChildStackBytes);

  // vfork semantics (as posix_spawn): the child shares the parent's memory until it execs
  // and this thread waits until then, so no page table is copied; fork() of the launcher,
  // with Cyclone's threads and heaps, cost milliseconds per child. All signals are blocked
  // around it so that none is handled on the shared memory.
  sigset_t all;
  sigset_t previous;
  sigfillset(&all);
  pthread_sigmask(SIG_SETMASK, &all, &previous);
  const pid_t pid =
      clone(run_child, stack.data() + stack.size(), CLONE_VM | CLONE_VFORK | SIGCHLD, &plan);
  const int clone_errno = errno;
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  if (pid < 0)
    throw std::runtime_error("clone for " + program.string() + ": " + std::strerror(clone_errno));
  // With CLONE_VFORK the parent resumes only once the child has exec'd or exited, so its own
  // setpgid(0, 0) has run: the group exists before anyone can signal it.
  if (plan.failed_step >= 0) {
    wait_exit(pid);
    throw std::runtime_error(std::string(describe(static_cast<ChildStep>(plan.failed_step))) +
                             " for " + program.string() + ": " + std::strerror(plan.failed_errno));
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

int open_pidfd(pid_t pid) {
  // The syscall itself: glibc 2.36's <sys/pidfd.h> declares pidfd_open without C linkage.
  const auto fd = static_cast<int>(syscall(SYS_pidfd_open, pid, 0));  // always close-on-exec
  if (fd < 0)
    throw std::runtime_error("pidfd_open " + std::to_string(pid) + ": " + std::strerror(errno));
  return fd;
}

bool wait_for_any_exit(std::span<const int> pidfds, std::chrono::milliseconds timeout) {
  std::vector<pollfd> fds;
  fds.reserve(pidfds.size());
  for (const int fd : pidfds) fds.push_back({.fd = fd, .events = POLLIN, .revents = 0});
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left =
        std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    const int n =
        poll(fds.data(), fds.size(), static_cast<int>(std::max<std::int64_t>(left.count(), 0)));
    if (n > 0) return true;
    if (n == 0) return false;
    if (errno != EINTR)
      throw std::runtime_error(std::string("poll on pidfds: ") + std::strerror(errno));
  }
}

std::optional<ExitStatus> wait_exit_for(pid_t pid, std::chrono::milliseconds limit) {
  const int pidfd = open_pidfd(pid);
  const std::array fds{pidfd};
  bool ended = false;
  try {
    ended = wait_for_any_exit(fds, limit);
  } catch (...) {
    close(pidfd);
    throw;
  }
  close(pidfd);
  if (ended) return wait_exit(pid);
  ::kill(pid, SIGKILL);
  wait_exit(pid);
  return std::nullopt;
}

}  // namespace hannibal::cluster
