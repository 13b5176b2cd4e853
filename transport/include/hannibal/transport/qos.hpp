// QoS presets. Owned by a small RAII type so that a preset can be tweaked before use.
#pragma once

#include <cstdint>

#include <dds/dds.h>

namespace hannibal::transport {

class Qos {
 public:
  Qos();
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&&) = delete;
  ~Qos();
  dds_qos_t* get() const noexcept { return qos_; }

 private:
  dds_qos_t* qos_;
};

namespace qos {
// Per-tick streams of the lockstep barrier: reliable, keep-last `depth` (deep enough that a
// slow reader never loses a tick), volatile.
Qos lockstep(std::int32_t depth = 64);
// Heartbeats and progress: keep-last 1, best effort is not enough for the final state, so
// reliable with transient-local durability.
Qos status();
// A reader of status samples that other writers may write under the same key (the agents'
// heartbeats, keyed by name): keep-all, so that a sample of one writer cannot push out
// another's before it is taken (a forged heartbeat must not hide the real one), reliable and
// transient-local to match status() writers. Bounded: at the limit the reader refuses new
// samples (a status() writer keeps only its newest one until the reader has room) instead
// of growing.
Qos status_every_sample();
// Run control from the launcher: reliable, keep-all, transient-local so that a process
// that starts (or restarts) late still sees the commands already issued.
Qos control();
// Bulk transfer where nothing may be lost: reliable keep-all (the writer blocks up to
// `max_blocking` when the reader falls behind).
Qos reliable_keep_all();
}  // namespace qos

}  // namespace hannibal::transport
