#include <cmath>
#include <fstream>
#include <limits>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/controller/wire_faults.hpp"
#include "hannibal/launcher/launch.hpp"
#include "hannibal/launcher/run_dir.hpp"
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
  } else {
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
