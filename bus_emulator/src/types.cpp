#include "hannibal/bus_emulator/types.hpp"

#include <cmath>

namespace hannibal::bus {

namespace {
constexpr std::array<std::string_view, kNodeCount> kNames = {"body", "L1", "L2", "L3",
                                                             "R1",   "R2", "R3"};
}  // namespace

std::string_view node_name(NodeId n) noexcept {
  if (is_node(n)) return kNames[n];
  if (n == kBroadcast) return "all";
  return "";
}

std::optional<NodeId> node_from_name(std::string_view name) noexcept {
  if (name == "all") return kBroadcast;
  if (name.starts_with("leg_")) {
    name.remove_prefix(4);
    if (name == "body") return std::nullopt;
  }
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<NodeId>(i);
  }
  return std::nullopt;
}

std::optional<Nanos> to_nanos(double seconds) noexcept {
  if (!std::isfinite(seconds) || std::fabs(seconds) > 9e9) return std::nullopt;
  return static_cast<Nanos>(std::llround(seconds * 1e9));
}

Nanos bits_to_nanos(int bits, double bitrate_bps) noexcept {
  const Nanos ns = static_cast<Nanos>(std::llround(static_cast<double>(bits) * 1e9 / bitrate_bps));
  return ns < 1 ? 1 : ns;
}

std::string_view to_string(FrameStatus s) noexcept {
  switch (s) {
    case FrameStatus::delivered: return "delivered";
    case FrameStatus::corrupted: return "corrupted";
    case FrameStatus::duplicate: return "duplicate";
    case FrameStatus::corrupt_detected: return "corrupt_detected";
    case FrameStatus::lost: return "lost";
    case FrameStatus::nacked: return "nacked";
    case FrameStatus::dropped_queue: return "dropped_queue";
    case FrameStatus::partitioned: return "partitioned";
    case FrameStatus::sender_absent: return "sender_absent";
    case FrameStatus::rejected: return "rejected";
  }
  return "unknown";
}

}  // namespace hannibal::bus
