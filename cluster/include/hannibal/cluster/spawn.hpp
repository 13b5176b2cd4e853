// The project's one way to start a child process (fork + exec) and to reap it: used by the
// launcher's Supervisor for the cluster and by every test that starts processes.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace hannibal::cluster {

struct SpawnOptions {
  std::filesystem::path stdout_file;  // empty: inherit the parent's
  std::filesystem::path
      stderr_file;      // empty: inherit; the same path as stdout_file: one shared file
  bool append = false;  // append to the files instead of truncating them
  std::filesystem::path working_dir;  // empty: the parent's
  bool own_process_group =
      false;                    // a group of its own, so a signal to -pid reaches its children too
  int parent_death_signal = 0;  // sent to the child when the parent dies; 0: none
};

// Starts `program` with `args` (without argv[0]); stdin is /dev/null and the signal mask
// is cleared. Throws std::runtime_error naming the program when fork or exec fails.
pid_t spawn(const std::filesystem::path& program, const std::vector<std::string>& args,
            const SpawnOptions& options = {});

struct ExitStatus {
  int exit_code = -1;   // its exit code, or -1 if a signal ended it
  int term_signal = 0;  // the signal that ended it, 0 if it exited
  // Its peak resident set in KiB (wait4's ru_maxrss). Linux counts in it the memory the
  // child had before exec, the spawning process's (shared until exec): a few MiB.
  long peak_rss_kb = 0;
  // The shell's convention: the exit code, or 128 + signal.
  int code() const noexcept { return term_signal != 0 ? 128 + term_signal : exit_code; }
};

// Reaps the child if it has ended (non-blocking).
std::optional<ExitStatus> poll_exit(pid_t pid);
// A pidfd for the child `pid` (close-on-exec; readable once the child has ended, until it is
// reaped), so that its end is waited for without polling. Throws std::runtime_error.
int open_pidfd(pid_t pid);
// Blocks until one of `pidfds` is readable (its child has ended) or `timeout` passes; true if
// one is. Reaps nothing (poll_exit does). Throws std::runtime_error when poll() fails.
bool wait_for_any_exit(std::span<const int> pidfds, std::chrono::milliseconds timeout);
// Waits for the child to end and reaps it.
ExitStatus wait_exit(pid_t pid);
// Waits at most `limit` for the child to end; past it the child is SIGKILLed, reaped, and
// nullopt returned (for tests, which must be bounded in time).
std::optional<ExitStatus> wait_exit_for(pid_t pid, std::chrono::milliseconds limit);

// This process's own peak resident set in KiB (getrusage's ru_maxrss).
long own_peak_rss_kb() noexcept;

}  // namespace hannibal::cluster
