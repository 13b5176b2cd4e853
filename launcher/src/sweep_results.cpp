// The sweep's measurements: each run directory's metrics, results.csv, results.md and the
// plots of every metric against every axis.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>

#include <nlohmann/json.hpp>

#include "hannibal/controller/hannibal_network.hpp"
#include "hannibal/launcher/analysis.hpp"
#include "hannibal/launcher/gnuplot.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/launcher/sweep.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The number at a JSON pointer (a bool reads 0/1), NaN if absent or null.
double at(const nlohmann::json& j, const std::string& pointer) {
  try {
    const nlohmann::json& v = j.at(nlohmann::json::json_pointer(pointer));
    if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
    return v.is_number() ? v.get<double>() : kNaN;
  } catch (const nlohmann::json::exception&) {
    return kNaN;
  }
}

std::string fmt(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string csv_cell(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// The columns every results.csv has, then the requested metrics not among them.
std::vector<std::string> metric_columns(const Experiment& e) {
  std::vector<std::string> cols = {"distance_m", "distance_ratio", "fell"};
  for (const std::string& m : e.metrics) {
    if (std::find(cols.begin(), cols.end(), m) == cols.end()) cols.push_back(m);
  }
  return cols;
}

bool numeric(const Axis& a) {
  return std::all_of(a.values.begin(), a.values.end(), [](const AxisValue& v) {
    char* end = nullptr;
    (void)std::strtod(v.text.c_str(), &end);
    return !v.text.empty() && end != nullptr && *end == '\0';
  });
}

std::string aggregate_cell(const Aggregate& a) {
  if (a.n == 0) return "–";
  if (a.n == 1 || a.min == a.max) return fmt(a.median);
  return fmt(a.median) + " (" + fmt(a.min) + "–" + fmt(a.max) + ")";
}

void write_csv(const Experiment& e, const std::vector<RunMetrics>& metrics,
               const std::filesystem::path& path) {
  std::ofstream out(path);
  out << "run";
  for (const Axis& a : e.axes) out << "," << csv_cell(a.key_path);
  out << ",seed,complete,passed";
  const auto cols = metric_columns(e);
  for (const std::string& c : cols) out << "," << c;
  out << "\n";
  for (std::size_t i = 0; i < e.runs.size(); ++i) {
    const SweepRun& r = e.runs[i];
    const Point& p = e.points[r.point];
    out << r.name;
    for (std::size_t k = 0; k < e.axes.size(); ++k)
      out << "," << csv_cell(e.axes[k].values[p.value_index[k]].text);
    out << "," << r.seed << "," << (metrics[i].complete ? 1 : 0) << ","
        << (metrics[i].passed ? 1 : 0);
    for (const std::string& c : cols) {
      const auto v = metrics[i].values.find(c);
      out << "," << fmt(v == metrics[i].values.end() ? kNaN : v->second);
    }
    out << "\n";
  }
}

std::vector<double> values_of(const Experiment& e, const std::vector<RunMetrics>& metrics,
                              const std::string& metric,
                              const std::function<bool(const SweepRun&)>& select) {
  std::vector<double> out;
  for (std::size_t i = 0; i < e.runs.size(); ++i) {
    // An incomplete run (crashed, stopped) has partial figures: never in a median or a plot.
    if (!select(e.runs[i]) || !metrics[i].complete) continue;
    const auto v = metrics[i].values.find(metric);
    out.push_back(v == metrics[i].values.end() ? kNaN : v->second);
  }
  return out;
}

void write_markdown(const Experiment& e, const std::vector<RunMetrics>& metrics,
                    const std::filesystem::path& path) {
  std::ofstream out(path);
  const auto cols = metric_columns(e);
  out << "# " << e.name << "\n\nPer point: median over " << e.seeds.size()
      << " seed(s), (min–max) when they differ, of the complete runs only (an incomplete run "
         "is in results.csv, not here). `passed`: runs whose expectations held.\n\n|";
  for (const Axis& a : e.axes) out << " " << a.key_path << " |";
  out << " runs | passed |";
  for (const std::string& c : cols) out << " " << c << " |";
  out << "\n|";
  for (std::size_t i = 0; i < e.axes.size() + 2 + cols.size(); ++i) out << "---|";
  out << "\n";
  for (std::size_t pi = 0; pi < e.points.size(); ++pi) {
    const Point& p = e.points[pi];
    out << "|";
    for (std::size_t k = 0; k < e.axes.size(); ++k)
      out << " " << e.axes[k].values[p.value_index[k]].text << " |";
    int runs = 0;
    int passed = 0;
    for (std::size_t i = 0; i < e.runs.size(); ++i) {
      if (e.runs[i].point != pi) continue;
      ++runs;
      passed += metrics[i].passed ? 1 : 0;
    }
    out << " " << runs << " | " << passed << " |";
    for (const std::string& c : cols) {
      out << " " << aggregate_cell(aggregate(values_of(e, metrics, c, [pi](const SweepRun& r) {
        return r.point == pi;
      }))) << " |";
    }
    out << "\n";
  }
}

// plots/<metric>_vs_<axis>.png: the metric's median over everything else against the axis,
// one line per value of the next axis.
std::vector<std::filesystem::path> draw_plots(const Experiment& e,
                                              const std::vector<RunMetrics>& metrics,
                                              const std::filesystem::path& out) {
  std::vector<std::filesystem::path> written;
  const std::filesystem::path dir = out / "plots";
  std::filesystem::create_directories(dir);
  std::vector<std::string> cols = metric_columns(e);
  // Against the numeric axes when there are any (a gait axis makes the lines instead).
  const bool any_numeric = std::any_of(e.axes.begin(), e.axes.end(), [](const Axis& a) {
    return a.values.size() >= 2 && numeric(a);
  });
  for (const std::string& metric : cols) {
    if (aggregate(values_of(e, metrics, metric, [](const SweepRun&) { return true; })).n == 0)
      continue;  // nothing to draw (gnuplot refuses an empty plot)
    for (std::size_t ax = 0; ax < e.axes.size(); ++ax) {
      const Axis& x = e.axes[ax];
      if (x.values.size() < 2 || (any_numeric && !numeric(x))) continue;
      // One line per combination of the other axes' values (per value of the second axis
      // when there are two), each a mixed-radix index over those axes.
      std::vector<std::size_t> others;
      std::size_t lines = 1;
      for (std::size_t k = 0; k < e.axes.size(); ++k) {
        if (k == ax) continue;
        others.push_back(k);
        lines *= e.axes[k].values.size();
      }
      auto combination = [&](std::size_t l) {
        std::vector<std::size_t> idx(e.axes.size(), 0);
        for (std::size_t j = others.size(); j-- > 0;) {
          idx[others[j]] = l % e.axes[others[j]].values.size();
          l /= e.axes[others[j]].values.size();
        }
        return idx;
      };
      auto line_title = [&](std::size_t l) {
        const auto idx = combination(l);
        std::string t;
        for (std::size_t k : others)
          t += (t.empty() ? "" : ", ") + e.axes[k].key_path + "=" + e.axes[k].values[idx[k]].text;
        return t.empty() ? metric : t;
      };
      const bool x_numeric = numeric(x);
      const std::string stem = metric + "_vs_" + x.key_path;
      const auto data = dir / (stem + ".dat");
      {
        std::ofstream d(data);
        for (std::size_t l = 0; l < lines; ++l) {
          d << "# " << line_title(l) << "\n";
          const auto idx = combination(l);
          for (std::size_t v = 0; v < x.values.size(); ++v) {
            const Aggregate a = aggregate(values_of(e, metrics, metric, [&](const SweepRun& r) {
              const Point& p = e.points[r.point];
              if (p.value_index[ax] != v) return false;
              return std::all_of(others.begin(), others.end(),
                                 [&](std::size_t k) { return p.value_index[k] == idx[k]; });
            }));
            d << (x_numeric ? x.values[v].text : "\"" + x.values[v].text + "\"") << " "
              << (a.n > 0 ? fmt(a.median) : "NaN") << "\n";
          }
          d << "\n\n";
        }
      }
      const auto png = dir / (stem + ".png");
      std::ofstream gp(dir / (stem + ".gp"));
      gp << "set terminal pngcairo size 800,500 font 'sans,10' noenhanced\nset output "
         << gnuplot_quote(png) << "\nset key below\nset grid\nset xlabel '" << x.key_path
         << "'\nset ylabel '" << metric << " (median over seeds)'\nset title '" << e.name << ": "
         << metric << " vs " << x.key_path << "'\n";
      if (x.log_scale) gp << "set logscale x\n";
      if (!x_numeric) gp << "set offsets 0.3, 0.3, 0, 0\n";
      gp << "plot ";
      for (std::size_t l = 0; l < lines; ++l) {
        const std::string title = line_title(l);
        gp << (l ? ", \\\n     " : "") << gnuplot_quote(data) << " index " << l << " using "
           << (x_numeric ? "1:2" : "0:2:xtic(1)") << " with linespoints lw 1.5 pt 7 title '"
           << title << "'";
      }
      gp << "\n";
      gp.close();
      run_gnuplot(dir / (stem + ".gp"));
      written.push_back(png);
    }
  }
  return written;
}

}  // namespace

Aggregate aggregate(std::vector<double> values) {
  std::erase_if(values, [](double v) { return !std::isfinite(v); });
  Aggregate a;
  a.n = values.size();
  if (values.empty()) return {kNaN, kNaN, kNaN, 0};
  std::sort(values.begin(), values.end());
  const std::size_t mid = values.size() / 2;
  a.median = values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
  a.min = values.front();
  a.max = values.back();
  return a;
}

RunMetrics read_run_metrics(const std::filesystem::path& run_dir) {
  RunMetrics m;
  for (const std::string& name : metric_names()) m.values[name] = kNaN;
  const nlohmann::json summary = read_json(run_dir / "summary.json");
  if (!summary.is_object()) return m;
  m.present = true;
  // A flag that is not a boolean (a hand-edited or truncated summary) counts as false.
  const auto flag = [&](const char* key) {
    const auto it = summary.find(key);
    return it != summary.end() && it->is_boolean() && it->get<bool>();
  };
  m.complete = flag("complete");
  m.passed = flag("passed");
  for (const char* key : {"distance_m", "fell", "max_abs_roll_deg", "max_abs_pitch_deg",
                          "heading_change_deg", "deadline_misses", "real_time_factor"}) {
    m.values[key] = at(summary, std::string("/") + key);
  }
  m.values["bus_utilization"] = at(summary, "/bus/utilization");
  // How long the network took to recognise the first fault (missing: never, or no fault).
  m.values["fault_latency_s"] = at(summary, "/faults/0/latency_s");
  m.values["duty_deferrals"] = at(summary, "/bus/duty_deferrals");
  m.values["dropped"] = at(summary, "/bus/dropped");
  m.values["lost"] = at(summary, "/bus/lost");
  // Latency from submission to delivery where the bus records it, else on the wire.
  for (const char* q : {"p50", "p99"}) {
    double v = at(summary, std::string("/bus/delivery_latency_us/") + q);
    if (!std::isfinite(v)) v = at(summary, std::string("/bus/latency_us/") + q);
    m.values[std::string("latency_") + q + "_us"] = v;
  }
  for (std::string_view b : controller::kBehaviours) {
    const std::string name(b);
    m.values["behaviour_events." + name + ".activations"] =
        at(summary, "/behaviour_events/" + name + "/activations");
    m.values["behaviour_events." + name + ".active_s"] =
        at(summary, "/behaviour_events/" + name + "/active_s");
  }
  m.values["bus_utilization_peak"] = at(summary, "/bus/max_window_duty");
  try {
    const Table u = read_csv(run_dir / "bus_utilization.csv");
    if (u.size() > 0) {
      auto col = u.column("utilization");
      // The last row is the run's tail, often one tick long: its busy share says nothing of
      // a second's load (one centralised burst made it 1). Whole seconds only.
      const double sim_end = at(summary, "/sim_time_s");
      const double tail_s = sim_end - u.column("t").back();
      if (col.size() > 1 && !(tail_s >= 1.0 - 1e-9)) col.pop_back();
      m.values["bus_utilization_peak"] = *std::max_element(col.begin(), col.end());
    }
  } catch (const std::exception&) {
    // No per-window file: keep the bus's own peak window.
  }
  try {
    const scenario::Scenario s = scenario::load_scenario(run_dir / "scenario.yaml");
    const Table tel = read_csv(run_dir / "telemetry.csv");
    if (tel.size() > 0) {
      const double t_end = tel.rows.back()[tel.index("t")];
      auto [from, to] = steady_window(s, t_end);
      if (to - from < scenario::stages_per_period(s.gait) * s.controller.stage_s) {
        // Too short for a steady window (short test runs): the whole run, start-up included.
        from = 0.0;
        to = t_end;
      }
      // The prediction holds for the initial turn only: stop at the first turn command.
      double ratio_to = to;
      for (const scenario::Command& c : s.commands) {
        if (c.turn && c.t > from) {
          ratio_to = std::min(ratio_to, c.t);
          break;
        }
      }
      // Progress along the commanded path: the start heading when walking straight (a
      // robot that veers makes less of it), the arc of a turn (travel along the heading).
      const double predicted = predicted_distance_m(s, from, ratio_to);
      const double sense = s.direction == scenario::Direction::backward ? -1.0 : 1.0;
      const Motion mo = motion(tel, from, ratio_to);
      const double progress = s.turn == 0.0 ? mo.distance_m : mo.travel_m;
      m.values["distance_ratio"] = predicted > 0 ? sense * progress / predicted : kNaN;
      m.values["stall_s"] = stall_s(tel, s.controller.stage_s, from, to);
    }
  } catch (const std::exception&) {
    // A run without a readable scenario or telemetry has no ratio and no stall time.
  }
  return m;
}

std::vector<std::filesystem::path> write_results(const Experiment& e,
                                                 const std::vector<RunMetrics>& metrics,
                                                 const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  write_csv(e, metrics, out / "results.csv");
  write_markdown(e, metrics, out / "results.md");
  if (!gnuplot_available()) return {};
  return draw_plots(e, metrics, out);
}

}  // namespace hannibal::launcher
