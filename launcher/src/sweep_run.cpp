// The sweep's runner: every run a `hannibal launch` child (each cluster run leases its own
// DDS domain), `jobs` at a time, a progress line, clean stops on SIGINT/SIGTERM, --resume.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <deque>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hannibal/cluster/spawn.hpp"
#include "hannibal/launcher/cli.hpp"
#include "hannibal/launcher/run_dir.hpp"
#include "hannibal/launcher/sweep.hpp"
#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {

namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signo) {
  g_stop_signal = signo;
}

// Installs the stop handlers for the sweep's lifetime and restores the previous ones.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

std::string duration_text(double s) {
  char buf[32];
  const long total = std::lround(std::max(0.0, s));
  if (total >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", total / 3600, (total / 60) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", total / 60, total % 60);
  }
  return buf;
}

struct Running {
  std::size_t run = 0;
  pid_t pid = -1;
  Clock::time_point started;
  Clock::time_point deadline;   // run_wall_limit_s after the start
  bool timed_out = false;       // stopped at its deadline
  Clock::time_point kill_at{};  // SIGKILL if still there (set with the SIGTERM)
};

}  // namespace

std::string scenario_hash(std::string_view resolved_yaml) {
  std::uint64_t h = 14695981039346656037ULL;
  for (const char c : resolved_yaml) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

bool run_dir_is_complete(const std::filesystem::path& run_dir, std::string_view resolved_yaml,
                         bool in_process) {
  std::ifstream summary_in(run_dir / "summary.json");
  std::ifstream scenario_in(run_dir / "scenario.yaml", std::ios::binary);
  if (!summary_in || !scenario_in) return false;
  try {
    const nlohmann::json summary = nlohmann::json::parse(summary_in);
    if (!summary.value("complete", false)) return false;
    // Only an in-process run's summary has the `in_process` timings.
    if (summary.contains("in_process") != in_process) return false;
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  const std::string text((std::istreambuf_iterator<char>(scenario_in)),
                         std::istreambuf_iterator<char>());
  return scenario_hash(text) == scenario_hash(resolved_yaml);
}

double run_wall_limit_s(const scenario::Scenario& s, std::optional<double> run_timeout_s) {
  if (run_timeout_s) return *run_timeout_s;
  // Lockstep runs take a fraction of their sim time; realtime ones the sim time over the
  // factor. Twice that plus a minute covers start-up, a loaded machine and the 2 s
  // barrier waits of fault runs, and still stops a hung run.
  const double realtime_s = s.mode == scenario::Mode::realtime
                                ? s.duration_s / std::max(s.lockstep.realtime_factor, 1e-3)
                                : s.duration_s;
  return 60.0 + 2.0 * realtime_s;
}

int default_jobs(bool in_process) {
  const auto cores = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  return in_process ? cores : std::max(1, cores / 2);
}

namespace {
int run_sweep_checked(const SweepOptions& o);
}  // namespace

int run_sweep(const SweepOptions& o) {
  try {
    return run_sweep_checked(o);
  } catch (const std::exception& err) {  // e.g. an --out that cannot be written
    std::cerr << "hannibal sweep: " << err.what() << "\n";
    return 1;
  }
}

namespace {
int run_sweep_checked(const SweepOptions& o) {
  Experiment e;
  try {
    e = load_experiment(o.experiment_file);
  } catch (const scenario::ScenarioError& err) {
    std::cerr << "hannibal sweep: " << err.what() << "\n";
    return kExitBadInput;
  }
  const std::filesystem::path out = std::filesystem::absolute(
      o.out ? *o.out : std::filesystem::path("runs") / (e.name + "-" + timestamp()));
  if (!o.resume && std::filesystem::exists(out / "results.csv")) {
    std::cerr << "hannibal sweep: " << out.string()
              << " already holds a sweep; use --resume to complete it or another --out\n";
    return kExitBadInput;
  }
  std::filesystem::create_directories(out / "runs");
  std::filesystem::create_directories(out / "scenarios");
  std::filesystem::create_directories(out / "logs");
  const int jobs = std::max(1, o.jobs.value_or(default_jobs(o.in_process)));

  std::deque<std::size_t> pending;
  std::size_t skipped = 0;
  for (std::size_t i = 0; i < e.runs.size(); ++i) {
    const SweepRun& r = e.runs[i];
    const auto dir = out / "runs" / r.name;
    if (o.resume && run_dir_is_complete(dir, r.scenario_yaml, o.in_process)) {
      ++skipped;
      continue;
    }
    std::filesystem::remove_all(dir);  // a partial or stale run starts afresh
    std::ofstream(out / "scenarios" / (r.name + ".yaml")) << r.scenario_yaml;
    pending.push_back(i);
  }
  std::cout << "[sweep] " << e.name << ": " << e.points.size() << " point(s) x " << e.seeds.size()
            << " seed(s) = " << e.runs.size() << " run(s)"
            << (skipped ? ", " + std::to_string(skipped) + " already complete" : "") << ", " << jobs
            << " at a time" << (o.in_process ? ", in-process" : ", on the cluster")
            << "\n[sweep] output " << out.string() << std::endl;

  const StopSignals stop_signals;
  std::vector<Running> running;
  const std::size_t to_run = pending.size();
  std::size_t done = 0;
  std::size_t failed = 0;      // ran to the end, expectations failed
  std::size_t incomplete = 0;  // did not complete
  double wall_sum = 0.0;
  const auto t0 = Clock::now();
  auto progress = [&](bool final_line) {
    if (!o.progress && !final_line) return;
    std::string eta = "-";
    if (done > 0) {
      const double per_run = wall_sum / static_cast<double>(done);
      eta = duration_text(per_run * static_cast<double>(to_run - done) / jobs);
    }
    std::printf(
        "%s[sweep] %zu/%zu done, %zu failed, %zu incomplete, %zu running, %s elapsed, "
        "ETA %s   %s",
        o.progress ? "\r" : "", done + skipped, e.runs.size(), failed, incomplete, running.size(),
        duration_text(std::chrono::duration<double>(Clock::now() - t0).count()).c_str(),
        eta.c_str(), final_line || !o.progress ? "\n" : "");
    std::fflush(stdout);
  };

  while ((!pending.empty() || !running.empty()) && g_stop_signal == 0) {
    while (static_cast<int>(running.size()) < jobs && !pending.empty()) {
      const std::size_t i = pending.front();
      pending.pop_front();
      const SweepRun& r = e.runs[i];
      std::vector<std::string> args = {
          "launch",        (out / "scenarios" / (r.name + ".yaml")).string(),
          "--out",         (out / "runs" / r.name).string(),
          "--no-progress", "--no-plots"};
      if (o.in_process) args.emplace_back("--in-process");
      const auto log = out / "logs" / (r.name + ".log");
      // Its own process group, so that a stop reaches the cluster it starts; SIGTERM if the
      // sweep dies, and the launcher's own children follow it by their parent-death signal.
      cluster::SpawnOptions spawn_options;
      spawn_options.stdout_file = spawn_options.stderr_file = log;
      spawn_options.own_process_group = true;
      spawn_options.parent_death_signal = SIGTERM;
      try {
        const auto limit = std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(run_wall_limit_s(
                scenario::parse_scenario(r.scenario_yaml, r.name), o.run_timeout_s)));
        const auto now = Clock::now();
        running.push_back(
            {i, cluster::spawn(o.hannibal, args, spawn_options), now, now + limit, false, {}});
      } catch (const std::runtime_error& err) {
        // Counted as an incomplete run; the others go on.
        std::fprintf(stderr, "\n[sweep] %s: %s\n", r.name.c_str(), err.what());
        ++done;
        ++incomplete;
      }
    }
    for (auto it = running.begin(); it != running.end();) {
      const auto status = cluster::poll_exit(it->pid);
      if (!status) {
        // A hung run must not hold the sweep: SIGTERM its group at the deadline (the
        // launcher then stops its cluster and writes what it has), SIGKILL 10 s later.
        const auto now = Clock::now();
        if (!it->timed_out && now >= it->deadline) {
          it->timed_out = true;
          it->kill_at = now + std::chrono::seconds(10);
          kill(-it->pid, SIGTERM);
          std::fprintf(stderr, "\n[sweep] %s: over its wall limit, stopping it\n",
                       e.runs[it->run].name.c_str());
        } else if (it->timed_out && now >= it->kill_at) {
          kill(-it->pid, SIGKILL);
          it->kill_at = Clock::time_point::max();
        }
        ++it;
        continue;
      }
      wall_sum += std::chrono::duration<double>(Clock::now() - it->started).count();
      ++done;
      const RunMetrics m = read_run_metrics(out / "runs" / e.runs[it->run].name);
      if (!m.complete || it->timed_out) {
        ++incomplete;
        if (!o.progress)
          std::printf("[sweep] %s incomplete (exit %d), see logs/%s.log\n",
                      e.runs[it->run].name.c_str(), status->code(), e.runs[it->run].name.c_str());
      } else if (!m.passed) {
        ++failed;
      }
      it = running.erase(it);
      progress(false);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }

  const bool interrupted = g_stop_signal != 0;
  if (interrupted) {
    std::printf("\n[sweep] %s: stopping %zu run(s)\n", strsignal(g_stop_signal), running.size());
    for (const Running& r : running) kill(-r.pid, SIGTERM);
    // One grace for all of them; then every group still there is SIGKILLed (while its leader
    // is unreaped, so the group id cannot have been reused) and reaped.
    const auto grace_end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::vector<bool> reaped(running.size(), false);
    const auto all_reaped = [&] {
      return std::all_of(reaped.begin(), reaped.end(), [](bool b) { return b; });
    };
    while (!all_reaped() && std::chrono::steady_clock::now() < grace_end) {
      for (std::size_t i = 0; i < running.size(); ++i) {
        if (!reaped[i] && cluster::poll_exit(running[i].pid)) reaped[i] = true;
      }
      if (!all_reaped()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    for (std::size_t i = 0; i < running.size(); ++i) {
      if (reaped[i]) continue;
      kill(-running[i].pid, SIGKILL);
      cluster::wait_exit(running[i].pid);
    }
    // The runs stopped here, counted as results.csv will have them (one may have finished
    // within the grace).
    for (const Running& r : running) {
      const RunMetrics m = read_run_metrics(out / "runs" / e.runs[r.run].name);
      ++done;
      if (!m.complete) {
        ++incomplete;
      } else if (!m.passed) {
        ++failed;
      }
    }
    running.clear();
  }
  progress(true);

  std::vector<RunMetrics> metrics;
  metrics.reserve(e.runs.size());
  for (const SweepRun& r : e.runs) metrics.push_back(read_run_metrics(out / "runs" / r.name));
  std::vector<std::filesystem::path> plots;
  try {
    plots = write_results(e, metrics, out);
  } catch (const std::exception& err) {
    std::cout << "[sweep] no plots: " << err.what() << "\n";
  }
  std::cout << "[sweep] results " << (out / "results.csv").string() << "\n[sweep] table   "
            << (out / "results.md").string() << "\n";
  if (!plots.empty())
    std::cout << "[sweep] plots   " << (out / "plots").string() << " (" << plots.size() << ")\n";
  const bool all_complete =
      std::all_of(metrics.begin(), metrics.end(), [](const RunMetrics& m) { return m.complete; });
  if (interrupted)
    std::cout << "[sweep] interrupted: run again with --resume --out " << out.string() << "\n";
  return all_complete && !interrupted ? kExitOk : kExitExpectationsFailed;
}
}  // namespace

}  // namespace hannibal::launcher
