#include "hannibal/model/bus_frame.hpp"

namespace hannibal::model {

std::string_view to_string(FrameStatus s) noexcept {
  switch (s) {
    case FrameStatus::queued: return "queued";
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

}  // namespace hannibal::model
