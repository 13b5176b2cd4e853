#include "hannibal/bus_emulator/stats_json.hpp"

#include <string>

namespace hannibal::bus {

void to_json(nlohmann::json& j, const LatencySummary& s) {
  j = nlohmann::json{{"count", s.count},
                     {"mean", s.mean_us},
                     {"p50", s.p50_us},
                     {"p99", s.p99_us},
                     {"max", s.max_us}};
}

void to_json(nlohmann::json& j, const NodeStats& s) {
  j = nlohmann::json{{"submitted", s.submitted},
                     {"frames", s.frames},
                     {"bits", s.bits},
                     {"busy_s", s.busy_s},
                     {"utilization", s.utilization},
                     {"received", s.received},
                     {"nacked", s.nacked},
                     {"dropped_queue", s.dropped_queue},
                     {"dropped_partition", s.dropped_partition},
                     {"dropped_absent", s.dropped_absent},
                     {"rejected", s.rejected},
                     {"arbitration_losses", s.arbitration_losses},
                     {"queue_depth", s.queue_depth},
                     {"max_queue_depth", s.max_queue_depth}};
}

void to_json(nlohmann::json& j, const ClassStats& s) {
  j = nlohmann::json{{"submitted", s.submitted},
                     {"frames", s.frames},
                     {"bits", s.bits},
                     {"busy_s", s.busy_s},
                     {"utilization", s.utilization},
                     {"duty_deferrals", s.duty_deferrals},
                     {"guardian_deferrals", s.guardian_deferrals},
                     {"guardian_deferrals", s.guardian_deferrals},
                     {"dropped", s.dropped}};
}

void to_json(nlohmann::json& j, const UtilizationSample& s) {
  nlohmann::json nodes = nlohmann::json::object();
  for (std::size_t i = 0; i < s.per_node.size(); ++i) {
    nodes[std::string(node_name(static_cast<NodeId>(i)))] = s.per_node[i];
  }
  j = nlohmann::json{{"t", s.t_s}, {"utilization", s.total}, {"nodes", std::move(nodes)}};
}

void to_json(nlohmann::json& j, const Stats& s) {
  nlohmann::json nodes = nlohmann::json::object();
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    nodes[std::string(node_name(static_cast<NodeId>(i)))] = s.nodes[i];
  }
  nlohmann::json classes = nlohmann::json::object();
  for (std::size_t i = 0; i < s.classes.size(); ++i) {
    classes[std::string(model::to_string(static_cast<model::MessageClass>(i)))] = s.classes[i];
  }
  j = nlohmann::json{{"sim_time_s", s.sim_time_s},
                     {"busy_s", s.busy_s},
                     {"utilization", s.utilization},
                     {"max_window_duty", s.max_window_duty},
                     {"bits", s.bits},
                     {"frames", s.frames},
                     {"submitted", s.submitted},
                     {"delivered", s.delivered},
                     {"deliveries", s.deliveries},
                     {"dropped", s.dropped},
                     {"nacked", s.nacked},
                     {"lost", s.lost},
                     {"lost_burst", s.lost_burst},
                     {"corrupted", s.corrupted},
                     {"corrupt_detected", s.corrupt_detected},
                     {"duplicated", s.duplicated},
                     {"dropped_queue", s.dropped_queue},
                     {"dropped_partition", s.dropped_partition},
                     {"dropped_absent", s.dropped_absent},
                     {"rejected", s.rejected},
                     {"arbitration_losses", s.arbitration_losses},
                     {"duty_deferrals", s.duty_deferrals},
                     {"late_submissions", s.late_submissions},
                     {"bad_times", s.bad_times},
                     {"rejected_configs", s.rejected_configs},
                     {"trace_truncated", s.trace_truncated},
                     {"max_queue_depth", s.max_queue_depth},
                     {"latency_us", s.latency},
                     {"delivery_latency_us", s.delivery_latency},
                     {"nodes", std::move(nodes)},
                     {"classes", std::move(classes)},
                     {"per_second", s.per_second}};
}

}  // namespace hannibal::bus
