#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/launch.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/model/robot_model.hpp"
#include "hannibal/scenario/validate.hpp"

namespace hannibal::launcher {

namespace {

double json_number(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN();
}

// NaN is not JSON; report unknowns as null.
nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json evaluate_checks(const scenario::Scenario& s, const nlohmann::json& summary,
                               const Table* telemetry) {
  nlohmann::json checks = nlohmann::json::array();
  auto add = [&](const std::string& name, bool passed, const std::string& detail) {
    checks.push_back({{"name", name}, {"passed", passed}, {"detail", detail}});
  };
  auto fmt = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return std::string(buf);
  };
  const bool complete = summary.value("complete", false);
  add("run_complete", complete,
      complete ? "ran to " + fmt(json_number(summary["sim_time_s"])) + " s"
               : "incomplete: " + summary.value("incomplete_reason", std::string("unknown")));
  const double distance = json_number(summary["distance_m"]);
  const scenario::Expect& e = s.expect;
  if (e.min_distance_m) {
    add("min_distance_m", distance >= *e.min_distance_m,
        "distance " + fmt(distance) + " m >= " + fmt(*e.min_distance_m));
  }
  if (e.max_distance_m) {
    add("max_distance_m", distance <= *e.max_distance_m,
        "distance " + fmt(distance) + " m <= " + fmt(*e.max_distance_m));
  }
  if (e.no_fall) {
    const bool fell = summary.value("fell", true);
    add("no_fall", !fell,
        std::string(fell ? "fell" : "did not fall") + " (max |roll| " +
            fmt(json_number(summary["max_abs_roll_deg"])) + " deg, max |pitch| " +
            fmt(json_number(summary["max_abs_pitch_deg"])) + " deg)");
  }
  if (e.max_abs_roll_deg) {
    const double v = json_number(summary["max_abs_roll_deg"]);
    add("max_abs_roll_deg", v <= *e.max_abs_roll_deg,
        fmt(v) + " deg <= " + fmt(*e.max_abs_roll_deg));
  }
  if (e.max_abs_pitch_deg) {
    const double v = json_number(summary["max_abs_pitch_deg"]);
    add("max_abs_pitch_deg", v <= *e.max_abs_pitch_deg,
        fmt(v) + " deg <= " + fmt(*e.max_abs_pitch_deg));
  }
  if (e.min_heading_change_deg) {
    const double v = json_number(summary["heading_change_deg"]);
    const double want = *e.min_heading_change_deg;
    const bool ok = want >= 0 ? v >= want : v <= want;
    add("min_heading_change_deg", ok,
        "heading change " + fmt(v) + " deg, wanted " + (want >= 0 ? ">= " : "<= ") + fmt(want));
  }
  if (e.max_bus_utilization) {
    const double v =
        summary.contains("bus") ? json_number(summary["bus"]["utilization"]) : std::nan("");
    add("max_bus_utilization", v <= *e.max_bus_utilization,
        "utilisation " + fmt(v) + " <= " + fmt(*e.max_bus_utilization));
  }
  if (e.duty_factor_tolerance) {
    const int m = scenario::stages_per_period(s.gait);
    const double want = m > 0 ? static_cast<double>(m - 2) / m : 1.0;
    bool ok = telemetry != nullptr && telemetry->size() > 0;
    std::string detail = "expected " + fmt(want) + " +- " + fmt(*e.duty_factor_tolerance) + ":";
    if (ok) {
      const double t_end = telemetry->rows.back()[telemetry->index("t")];
      const auto [from, to] = steady_window(s, t_end);
      for (const std::string& leg : kLegs) {
        const double df = duty_factor(*telemetry, leg, from, to);
        const bool leg_ok = std::isfinite(df) && std::abs(df - want) <= *e.duty_factor_tolerance;
        ok = ok && leg_ok;
        detail += std::string(" ") + leg + "=" + fmt(df);
      }
    } else {
      detail += " no telemetry";
    }
    add("duty_factor", ok, detail);
  }
  return checks;
}

namespace {
// The scenario's wire faults as the hosts apply them (controller::applied_wire_faults).
nlohmann::json wire_faults_json(const scenario::Scenario& s) {
  nlohmann::json out = nlohmann::json::array();
  for (const controller::AppliedWireFault& a : controller::applied_wire_faults(s)) {
    nlohmann::json w = {{"t", a.fault.t},
                        {"applied_t", a.applied_t},
                        {"wire", a.fault.target},
                        {"host", std::string(scenario::wire_host(a.fault.target))},
                        {"kind", std::string(scenario::to_string(a.fault.wire_kind))}};
    if (scenario::wire_value_range(a.fault.wire_kind).takes_value) w["value"] = a.fault.value;
    out.push_back(std::move(w));
  }
  return out;
}

// What the network did, as read from the telemetry after the recognition at `at`: the
// gait's M, the faulty leg's foot and the body's height. `leg` empty: no leg of its own.
std::string observed(const Table& tel, const std::string& leg, double fault_t, double at,
                     nlohmann::json& network) {
  const FaultResponse r = fault_response(tel, leg, fault_t, at);
  const auto opt = [](const std::optional<double>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  network = {{"M_before", opt(r.m_before)},
             {"M_after", opt(r.m_after)},
             {"M_changed_t", opt(r.m_changed_t)},
             {"body_raise_m", opt(r.body_raise_m)}};
  std::vector<std::string> parts;
  if (r.m_before && r.m_after && r.m_changed_t) {
    parts.push_back(
        fmt::format("M {:g} → {:g} at {:.2f} s", *r.m_before, *r.m_after, *r.m_changed_t));
  } else if (r.m_before) {
    parts.push_back(fmt::format("M stays {:g}", *r.m_before));
  }
  if (!leg.empty()) {
    network["off_ground_t"] = opt(r.lifted_clear_t);
    parts.push_back(r.lifted_clear_t ? fmt::format("{}'s foot off the ground from {:.2f} s", leg,
                                                   *r.lifted_clear_t)
                                     : leg + "'s foot stays down");
  }
  // Below 5 mm the body's height is the gait's own bobbing.
  if (r.body_raise_m && std::abs(*r.body_raise_m) >= 0.005)
    parts.push_back(fmt::format("the body {} {:.1f} cm", *r.body_raise_m > 0 ? "raised" : "lowered",
                                std::abs(*r.body_raise_m) * 100.0));
  std::string text;
  for (const std::string& p : parts) text += (text.empty() ? "" : "; ") + p;
  return text;
}

// The behaviour that says a sensor fault's sensor is masked (a contact sensor, the pots);
// `masked`, any of the leg's, for a joint fault or every channel (`all`); none for a sensor
// the network does not check (the horizontal strain gauge, the tachometers).
std::string_view masked_behaviour(const scenario::Fault& fault) {
  if (fault.action != scenario::FaultAction::sensor || fault.channel == "all") return "masked";
  if (fault.channel == "ankle") return "ankle_masked";
  if (fault.channel == "load") return "load_masked";
  if (fault.channel == "joint_angle") return "pots_masked";
  return "";
}

// What the network made of each injected fault (the issue's `faults` section), from the
// behaviours masks: a sensor or joint fault on a leg is recognised when that leg turns
// lame or masks that sensor (a bit already set says nothing of a second fault); a leg process
// killed, paused or cut off the bus, when its peers declare it lost (by whom: the hosts
// whose peer_lost bit rose); a restart, resume or heal, if a leg was lost then, when no
// host has one lost any more; a clear, when the leg is lame no more or believes that sensor
// again. Bus and wire faults are not recognised by the
// network (no agent senses the bus; wire_faults lists the wire faults). `response` says
// what the network then did, as the telemetry shows it (`network` has the figures).
nlohmann::json faults_json(const scenario::Scenario& s, const Table* tel) {
  using scenario::FaultAction;
  const auto bit = [](std::string_view b) {
    return static_cast<unsigned>(controller::behaviour_bit(b));
  };
  std::vector<std::string> hosts(kLegs.begin(), kLegs.end());
  hosts.emplace_back("body");
  nlohmann::json out = nlohmann::json::array();
  for (const scenario::Fault& fault : s.faults) {
    nlohmann::json e = {{"t", fault.t},
                        {"action", std::string(scenario::to_string(fault.action))},
                        {"target", fault.target}};
    if (fault.action == FaultAction::sensor) {
      e["kind"] = std::string(scenario::to_string(fault.sensor_kind));
      e["channel"] = fault.channel;
      if (fault.sensor_joint) e["joint"] = std::string(scenario::to_string(*fault.sensor_joint));
    } else if (fault.action == FaultAction::joint) {
      e["kind"] = std::string(scenario::to_string(fault.joint_kind));
      e["joint"] = std::string(scenario::to_string(fault.joint));
    }
    nlohmann::json by = nlohmann::json::array();
    std::optional<double> at;
    std::string response;
    nlohmann::json network = nullptr;
    const bool leg_process = fault.target.rfind("leg_", 0) == 0;
    const std::string leg = leg_process ? fault.target.substr(4) : fault.target;
    const bool cut_off = fault.action == FaultAction::kill || fault.action == FaultAction::pause ||
                         fault.action == FaultAction::partition;
    const bool back = fault.action == FaultAction::restart || fault.action == FaultAction::resume ||
                      fault.action == FaultAction::heal;
    const bool cleared =
        (fault.action == FaultAction::sensor &&
         fault.sensor_kind == scenario::SensorFaultKind::clear) ||
        (fault.action == FaultAction::joint && fault.joint_kind == scenario::JointFaultKind::clear);
    if (tel != nullptr && cleared && leg != "body") {
      // A fault cleared: recognised when the leg, lame at the clear (its lame bit set in the
      // first row from it), is lame no more, or when a sensor masked at the clear is believed
      // again.
      const auto lame = first_active(*tel, leg, bit("lame"), fault.t);
      const auto rejoined = first_inactive(*tel, leg, bit("lame"), fault.t);
      const std::string_view sensor_bit = masked_behaviour(fault);
      const auto masked =
          sensor_bit.empty() ? std::nullopt : first_active(*tel, leg, bit(sensor_bit), fault.t);
      const auto unmasked =
          sensor_bit.empty() ? std::nullopt : first_inactive(*tel, leg, bit(sensor_bit), fault.t);
      if (lame && rejoined && *lame < *rejoined) {
        at = rejoined;
        response = "rejoined: " + observed(*tel, "", fault.t, *at, network);
      } else if (masked && unmasked && *masked < *unmasked) {
        at = unmasked;
        response =
            "unmasked: the sensor is believed again; " + observed(*tel, "", fault.t, *at, network);
      }
      if (at) by.push_back(leg);
    } else if (tel != nullptr &&
               (fault.action == FaultAction::sensor || fault.action == FaultAction::joint) &&
               leg != "body") {
      // A bit already set when the fault came (a second fault on a leg already lame or with
      // a sensor masked) says nothing about this one: only its next rise does.
      std::vector<std::string_view> already;  // the bits set when the fault came
      const auto rise = [&](std::string_view name) -> std::optional<double> {
        const unsigned b = bit(name);
        const auto on = first_active(*tel, leg, b, fault.t);
        if (!on || *on > fault.t + 1e-9) return on;
        already.push_back(name);
        const auto off = first_inactive(*tel, leg, b, fault.t);
        return off ? first_active(*tel, leg, b, *off) : std::nullopt;
      };
      // A sensor fault is recognised by the masking of that sensor (of a sensor the network
      // does not check, by the leg turning lame only); a joint fault by any masking.
      const std::string_view own = masked_behaviour(fault);
      const auto lame = rise("lame");
      const auto masked = own.empty() ? std::nullopt : rise(own);
      // Another of the leg's sensors masked instead.
      std::optional<double> other;
      if (own != "masked") {
        for (const std::string_view b : {"ankle_masked", "load_masked", "pots_masked"}) {
          if (b == own) continue;
          const auto t = rise(b);
          if (t && (!other || *t < *other)) other = t;
        }
      }
      if (lame && (!masked || *lame <= *masked)) {
        at = lame;
        response = "lame: " + observed(*tel, leg, fault.t, *at, network);
      } else if (masked) {
        at = masked;
        // Both contact sensors masked: no complement left.
        const std::string_view complement = own == "ankle_masked"  ? "load_masked"
                                            : own == "load_masked" ? "ankle_masked"
                                                                   : "";
        const auto both =
            complement.empty() ? std::nullopt : first_active(*tel, leg, bit(complement), *at);
        response = fault.channel == "joint_angle"
                       ? "pots masked: the joints' positions from their commands"
                   : both && *both <= *at + 1e-9
                       ? "both contact sensors masked: the foot placed by position"
                       : "sensor masked: ground contact from its complement";
        response += "; " + observed(*tel, "", fault.t, *at, network);
      } else if (other) {
        response = fmt::format("not recognised: {} masked another of its sensors at {:.2f} s", leg,
                               *other);
      } else if (std::find_if(already.begin(), already.end(), [&](std::string_view b) {
                   return b == "lame" || b == own;
                 }) != already.end()) {
        // Set already: the bits that would have said so.
        std::string set;
        for (const std::string_view b : already)
          if (b == "lame" || b == own) set += (set.empty() ? "" : ", ") + std::string(b);
        response = "not recognised: " + leg + " had " + set +
                   " already when it came (only a new rise counts)";
      }
      if (at) by.push_back(leg);
    } else if (tel != nullptr && leg_process && cut_off) {
      for (const std::string& h : hosts) {
        if (h == leg) continue;
        const auto lost = first_active(*tel, h, bit("peer_lost"), fault.t);
        if (!lost || *lost > fault.t + 10.0) continue;
        by.push_back(h);
        at = at ? std::min(*at, *lost) : *lost;
      }
      if (at) response = "lost: " + observed(*tel, leg, fault.t, *at, network);
    } else if (tel != nullptr && leg_process && back) {
      // Only a leg some host had declared lost when it came back rejoins.
      std::optional<double> lost;
      for (const std::string& h : hosts) {
        const auto t = first_active(*tel, h, bit("peer_lost"), fault.t);
        if (t) lost = lost ? std::min(*lost, *t) : *t;
      }
      const auto rejoined = first_clear(*tel, bit("peer_lost"), fault.t);
      if (lost && rejoined && *lost < *rejoined) {
        at = rejoined;
        response = "rejoined: " + observed(*tel, "", fault.t, *at, network);
      }
    }
    e["recognised_t"] = at ? nlohmann::json(*at) : nlohmann::json(nullptr);
    e["latency_s"] = at ? nlohmann::json(*at - fault.t) : nlohmann::json(nullptr);
    e["recognised_by"] = by;
    e["response"] = response;
    e["network"] = network;
    out.push_back(std::move(e));
  }
  return out;
}
}  // namespace

nlohmann::json build_summary(const RunFacts& f) {
  const scenario::Scenario& s = *f.scenario;
  nlohmann::json j;
  j["scenario"] = s.name;
  j["seed"] = s.seed;
  j["mode"] = std::string(scenario::to_string(s.mode));
  j["hosting"] = std::string(scenario::to_string(s.hosting));
  j["complete"] = f.complete;
  if (!f.complete) j["incomplete_reason"] = f.incomplete_reason;
  j["domain_id"] = f.domain_id;
  j["run_dir"] = f.run_dir.string();
  j["wire_faults"] = wire_faults_json(s);

  // Telemetry: what physics recorded up to the last flushed tick.
  std::optional<Table> tel;
  try {
    tel = read_csv(f.run_dir / "telemetry.csv");
  } catch (const std::exception&) {
  }
  double sim_time = 0.0;
  if (tel && tel->size() > 0) {
    sim_time = tel->rows.back()[tel->index("t")];
    const Motion m = motion(*tel);
    j["distance_m"] = m.distance_m;
    j["lateral_m"] = m.lateral_m;
    j["heading_change_deg"] = m.heading_change_deg;
    j["fell"] = m.fell;
    j["max_abs_roll_deg"] = m.max_abs_roll_deg;
    j["max_abs_pitch_deg"] = m.max_abs_pitch_deg;
    const auto [from, to] = steady_window(s, sim_time);
    nlohmann::json duty = nlohmann::json::object();
    nlohmann::json phase = nlohmann::json::object();
    for (const std::string& leg : kLegs) {
      duty[leg] = number_or_null(duty_factor(*tel, leg, from, to));
      phase[leg] = number_or_null(duty_factor_phase(*tel, leg, from, to));
    }
    j["duty_factor"] = duty;
    j["duty_factor_phase"] = phase;
    j["duty_factor_window_s"] = {from, to};
    nlohmann::json events = nlohmann::json::object();
    for (std::size_t b = 0; b < controller::kBehaviours.size(); ++b) {
      const BehaviourActivity a = behaviour_activity(*tel, static_cast<unsigned>(b));
      events[std::string(controller::kBehaviours[b])] = {{"activations", a.activations},
                                                         {"active_s", a.active_s},
                                                         {"hosts", a.activations_by_host}};
    }
    j["behaviour_events"] = events;
    j["faults"] = faults_json(s, &*tel);
  } else {
    j["faults"] = faults_json(s, nullptr);
    j["distance_m"] = 0.0;
    j["lateral_m"] = 0.0;
    j["heading_change_deg"] = 0.0;
    j["fell"] = false;
    j["max_abs_roll_deg"] = 0.0;
    j["max_abs_pitch_deg"] = 0.0;
    nlohmann::json duty = nlohmann::json::object();
    for (const std::string& leg : kLegs) duty[leg] = nullptr;
    j["duty_factor"] = duty;
    j["duty_factor_phase"] = duty;
    nlohmann::json events = nlohmann::json::object();
    for (std::string_view b : controller::kBehaviours) {
      events[std::string(b)] = {
          {"activations", 0}, {"active_s", 0.0}, {"hosts", nlohmann::json::object()}};
    }
    j["behaviour_events"] = events;
  }
  j["sim_time_s"] = sim_time;
  j["wall_time_s"] = f.wall_time_s;
  if (f.startup_s > 0) j["startup_s"] = f.startup_s;
  if (f.shutdown_s > 0) j["shutdown_s"] = f.shutdown_s;
  j["real_time_factor"] = f.wall_time_s > 0 ? sim_time / f.wall_time_s : 0.0;

  // Bus statistics, written by the bus process at exit.
  nlohmann::json bus = read_json(f.run_dir / "bus_stats.json");
  if (!bus.is_object()) {
    bus = {{"utilization", 0.0},
           {"frames", 0},
           {"dropped", 0},
           {"nacked", 0},
           {"latency_us", {{"p50", nullptr}, {"p99", nullptr}, {"max", nullptr}}},
           {"missing", true}};
  }
  j["bus"] = bus;

  nlohmann::json physics = read_json(f.run_dir / "physics_stats.json");
  j["deadline_misses"] = physics.is_object() ? physics.value("deadline_misses", 0) : 0;
  if (physics.is_object()) j["physics"] = physics;
  // Controllers that left unannounced (physics' view: when and how it stopped waiting).
  j["departures"] = physics.is_object() && physics.contains("departures") ? physics["departures"]
                                                                          : nlohmann::json::array();

  nlohmann::json processes = nlohmann::json::array();
  long processes_rss_kb = 0;
  if (f.supervisor != nullptr) {
    for (const std::string& name : f.supervisor->order()) {
      const ChildRecord& r = f.supervisor->records().at(name);
      processes_rss_kb += r.peak_rss_kb;
      processes.push_back(
          {{"name", name},
           {"exit_code", r.running ? nlohmann::json(nullptr) : nlohmann::json(r.exit_code)},
           {"signal", r.term_signal},
           {"restarts", r.restarts},
           {"killed_by_fault", r.killed_by_fault},
           {"peak_rss_kb", r.peak_rss_kb},
           {"events", r.events}});
    }
  }
  j["processes"] = processes;
  if (!f.hosts.is_null()) j["hosts"] = f.hosts;
  // The sum of peaks bounds what the run held at once (the peaks need not coincide). The
  // launcher is this process: in the in-process mode it is the whole simulation.
  const long launcher_rss_kb = cluster::own_peak_rss_kb();
  j["peak_rss_kb"] = {{"launcher", launcher_rss_kb},
                      {"processes", processes_rss_kb},
                      {"total", launcher_rss_kb + processes_rss_kb}};
  j["afsm_count"] = f.afsm_count;

  j["checks"] = evaluate_checks(s, j, tel ? &*tel : nullptr);
  bool passed = true;
  for (const auto& c : j["checks"]) passed = passed && c["passed"].get<bool>();
  j["passed"] = passed;
  return j;
}

}  // namespace hannibal::launcher
