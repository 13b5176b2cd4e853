#include "hannibal/bus_emulator/types.hpp"

#include <cmath>

namespace hannibal::bus {

std::optional<Nanos> to_nanos(double seconds) noexcept {
  if (!std::isfinite(seconds) || std::fabs(seconds) > 9e9) return std::nullopt;
  return static_cast<Nanos>(std::llround(seconds * 1e9));
}

Nanos bits_to_nanos(int bits, double bitrate_bps) noexcept {
  const Nanos ns = static_cast<Nanos>(std::llround(static_cast<double>(bits) * 1e9 / bitrate_bps));
  return ns < 1 ? 1 : ns;
}

}  // namespace hannibal::bus
