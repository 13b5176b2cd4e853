#include "hannibal/transport/signals.hpp"

#include <pthread.h>
#include <sys/prctl.h>

#include <csignal>

namespace hannibal::transport {

namespace {
sigset_t waited_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  sigaddset(&set, SIGUSR2);  // internal: wakes the thread at destruction
  return set;
}
}  // namespace

ShutdownSignal::ShutdownSignal() {
  const sigset_t set = waited_signals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  thread_ = std::thread([this] { run(); });
}

ShutdownSignal::~ShutdownSignal() {
  pthread_kill(thread_.native_handle(), SIGUSR2);
  thread_.join();
}

void ShutdownSignal::run() noexcept {
  const sigset_t set = waited_signals();
  for (;;) {
    int signo = 0;
    if (sigwait(&set, &signo) != 0) continue;
    if (signo == SIGUSR2) return;
    request(signo);
  }
}

void ShutdownSignal::request(int signo) noexcept {
  int expected = 0;
  signal_.compare_exchange_strong(expected, signo);
  std::lock_guard lock(mutex_);
  for (dds_entity_t g : guards_) dds_set_guardcondition(g, true);
}

void ShutdownSignal::attach(dds_entity_t guard_condition) {
  std::lock_guard lock(mutex_);
  guards_.push_back(guard_condition);
  if (requested()) dds_set_guardcondition(guard_condition, true);
}

void die_with_parent() noexcept {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
}

}  // namespace hannibal::transport
