// Discovery waits: polling until a DDS condition holds (not on the tick path).
#pragma once

#include <chrono>
#include <functional>

namespace hannibal::transport {

// Polls `ready` until it holds or `timeout` passes; false also when `abort` holds.
bool wait_until(
    const std::function<bool()>& ready, std::chrono::milliseconds timeout,
    const std::function<bool()>& abort = [] { return false; });

}  // namespace hannibal::transport
