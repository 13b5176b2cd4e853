#include "hannibal/model/node.hpp"

namespace hannibal::model {

std::optional<NodeId> node_from_name(std::string_view name) noexcept {
  if (name == "all") return kBroadcastNode;
  if (name.starts_with("leg_")) {
    name.remove_prefix(4);
    if (name == "body") return std::nullopt;
  }
  for (std::size_t i = 0; i < kNodeNames.size(); ++i) {
    if (kNodeNames[i] == name) return static_cast<NodeId>(i);
  }
  return std::nullopt;
}

}  // namespace hannibal::model
