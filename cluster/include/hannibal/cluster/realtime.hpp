// Realtime scheduling for a cluster process (scenario key lockstep.realtime_priority):
// SCHED_FIFO so that a build or another run on the same cores cannot delay a tick, and
// locked memory so that no page fault waits on the disk. Called before the DDS participant
// exists, so Cyclone's threads inherit the policy.
#pragma once

namespace hannibal::cluster {

// Locks the pages the process touches (not ahead of use, so the RSS stays what it was) and
// makes the calling thread SCHED_FIFO at `priority` (1..99). What the system does not permit
// is logged as a warning and the process goes on with the normal scheduler. Returns true if
// both took effect.
bool enter_realtime(int priority) noexcept;

}  // namespace hannibal::cluster
