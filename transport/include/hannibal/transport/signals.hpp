// SIGINT/SIGTERM handling that only triggers waitsets: signals are blocked in every thread
// and one thread sigwait()s for them, then sets the registered guard conditions.
// Construct it first thing in main(), before any other thread (Cyclone's) starts.
#pragma once

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include <dds/dds.h>

namespace hannibal::transport {

class ShutdownSignal {
 public:
  ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;
  ~ShutdownSignal();

  // Guard condition to set when a signal arrives (set at once if one already has).
  void attach(dds_entity_t guard_condition);
  bool requested() const noexcept { return signal_.load() != 0; }
  int signal_number() const noexcept { return signal_.load(); }
  // Trigger as if a signal had arrived (used on fatal conditions and in tests).
  void request(int signo = 15) noexcept;

 private:
  void run() noexcept;
  std::atomic<int> signal_{0};
  std::mutex mutex_;
  std::vector<dds_entity_t> guards_;
  std::thread thread_;
};

// Asks the kernel to send SIGTERM to this process when its parent dies (no orphans).
void die_with_parent() noexcept;

}  // namespace hannibal::transport
