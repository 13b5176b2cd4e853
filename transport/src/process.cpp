#include "hannibal/transport/process.hpp"

#include <thread>

namespace hannibal::transport {

bool wait_until(const std::function<bool()>& ready, std::chrono::milliseconds timeout,
                const std::function<bool()>& abort) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!ready()) {
    if (abort() || std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace hannibal::transport
