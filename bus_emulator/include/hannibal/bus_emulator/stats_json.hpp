// JSON for the bus statistics (nlohmann::json ADL hooks): `json j = stats;` gives the
// object that summary.json carries under "bus" (utilization, frames, dropped, nacked,
// latency_us {p50, p99, max}, and more).
#pragma once

#include <nlohmann/json.hpp>

#include "hannibal/bus_emulator/stats.hpp"

namespace hannibal::bus {

void to_json(nlohmann::json& j, const LatencySummary& s);
void to_json(nlohmann::json& j, const NodeStats& s);
void to_json(nlohmann::json& j, const UtilizationSample& s);
void to_json(nlohmann::json& j, const Stats& s);

}  // namespace hannibal::bus
