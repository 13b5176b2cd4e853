#include "hannibal/cluster/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

namespace hannibal::cluster {

bool enter_realtime(int priority) noexcept {
  bool ok = true;
  // MCL_ONFAULT: lock pages as they are touched; locking every mapping up front would fault
  // in each thread's whole stack and multiply the RSS.
  if (mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) != 0) {
    spdlog::warn(
        "realtime: mlockall failed ({}); memory stays swappable (needs CAP_IPC_LOCK or a larger "
        "RLIMIT_MEMLOCK)",
        std::strerror(errno));
    ok = false;
  }
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    spdlog::warn(
        "realtime: SCHED_FIFO priority {} not permitted ({}); running with the normal scheduler, "
        "so deadlines may be missed under load (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= {})",
        priority, std::strerror(errno), priority);
    ok = false;
  } else {
    spdlog::info("realtime: SCHED_FIFO priority {}, memory locked: {}", priority, ok);
  }
  return ok;
}

}  // namespace hannibal::cluster
