// Multi-host runs on one machine (issue 16): three network namespaces joined by a hub with a
// delay on every link, an agent in each, `hannibal launch --hosts` from the first. Checks
// byte-identical telemetry against one host, the run files returned by the agents, a lost
// host (agent killed, link down) ending the run with its name, and no process left in any
// namespace. Skipped (not passed) where namespaces cannot be created.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <functional>
#include <map>
#include <memory>

#include "../integration/integration_util.hpp"
#include "hannibal/transport/config.hpp"

#ifndef HANNIBAL_DELAY_HUB
#error "HANNIBAL_DELAY_HUB must be the path of the delay_hub test tool"
#endif

namespace hannibal::integration {
namespace {

constexpr const char* kNamespacePrefix = "hmt";  // + pid + host: unique to the test process
constexpr std::array<char, 3> kHosts = {'a', 'b', 'c'};
constexpr double kLinkDelayMs = 2.0;

std::string address_of(char host) {
  return "10.213.0." + std::to_string(host - 'a' + 1);
}
std::string all_peers() {
  return "10.213.0.1,10.213.0.2,10.213.0.3";
}

fs::path ip_bin() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return {};
}
fs::path tc_bin() {
  for (const char* p : {"/usr/sbin/tc", "/sbin/tc", "/usr/bin/tc", "/bin/tc"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return {};
}

// Runs a tool to its end (bounded), with its output in `output`; returns its exit code.
int run_tool(const fs::path& program, const std::vector<std::string>& args,
             std::string* output = nullptr) {
  const fs::path out =
      fs::temp_directory_path() / ("hannibal-multihost-" + std::to_string(getpid()) + ".out");
  cluster::SpawnOptions options;
  options.stdout_file = options.stderr_file = out;
  options.parent_death_signal = SIGKILL;
  const pid_t pid = cluster::spawn(program, args, options);
  const auto status = cluster::wait_exit_for(pid, std::chrono::seconds(20));
  if (output != nullptr) *output = read_file(out);
  fs::remove(out);
  return status ? status->code() : -1;
}

// The namespaces, links and hub of one test, removed whatever happens (destructor; the
// ctest cleanup fixture removes those of a test process that died).
class NetnsLab {
 public:
  explicit NetnsLab(fs::path dir) : dir_(std::move(dir)) {
    prefix_ = kNamespacePrefix + std::to_string(getpid());
  }
  NetnsLab(const NetnsLab&) = delete;
  NetnsLab& operator=(const NetnsLab&) = delete;
  ~NetnsLab() {
    if (hub_ > 0) {
      ::kill(hub_, SIGTERM);
      cluster::wait_exit_for(hub_, std::chrono::seconds(5));
    }
    for (const std::string& ns : created_) run_tool(ip_, {"netns", "delete", ns});
  }

  std::string ns(char host) const { return prefix_ + host; }
  std::string hub_ns() const { return prefix_ + "hub"; }

  // Creates the namespaces, the links and the delay; false with the reason if it cannot.
  bool create(double delay_ms, std::string* why) {
    ip_ = ip_bin();
    if (ip_.empty()) {
      *why = "no ip command (iproute2)";
      return false;
    }
    std::string out;
    if (run_tool(ip_, {"netns", "add", hub_ns()}, &out) != 0) {
      *why = "ip netns add: " + out;
      return false;
    }
    created_.push_back(hub_ns());
    std::vector<std::string> ports;
    for (const char host : kHosts) {
      const std::string n = ns(host);
      const std::string port = std::string("v") + host;
      if (run_tool(ip_, {"netns", "add", n}, &out) != 0) {
        *why = "ip netns add: " + out;
        return false;
      }
      created_.push_back(n);
      const std::vector<std::vector<std::string>> steps = {
          {"-n", hub_ns(), "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", n},
          {"-n", hub_ns(), "link", "set", port, "up"},
          {"-n", n, "addr", "add", address_of(host) + "/24", "dev", "eth0"},
          {"-n", n, "link", "set", "eth0", "up"},
          {"-n", n, "link", "set", "lo", "up"}};
      for (const auto& step : steps) {
        if (run_tool(ip_, step, &out) != 0) {
          *why = "ip " + step[2] + " " + step[3] + ": " + out;
          return false;
        }
      }
      ports.push_back(port);
    }
    if (run_tool(ip_, {"-n", hub_ns(), "link", "set", "lo", "up"}, &out) != 0) {
      *why = "ip link set lo up: " + out;
      return false;
    }
    // The delay: tc netem on each host's egress where the kernel has it, else the hub's.
    double hub_delay_ms = delay_ms;
    if (delay_ms > 0 && !tc_bin().empty()) {
      bool netem = true;
      for (const char host : kHosts) {
        netem =
            netem && run_tool(ip_,
                              {"netns", "exec", ns(host), tc_bin().string(), "qdisc", "add", "dev",
                               "eth0", "root", "netem", "delay", std::to_string(delay_ms) + "ms"},
                              &out) == 0;
      }
      if (netem) hub_delay_ms = 0;
      delay_by_ = netem ? "tc netem" : "the hub (no tc netem in this kernel: " + out + ")";
    }
    std::vector<std::string> args = {"netns", "exec", hub_ns(), HANNIBAL_DELAY_HUB,
                                     std::to_string(hub_delay_ms)};
    args.insert(args.end(), ports.begin(), ports.end());
    cluster::SpawnOptions options;
    options.stdout_file = options.stderr_file = dir_ / "hub.log";
    options.parent_death_signal = SIGKILL;
    hub_ = cluster::spawn(ip_, args, options);
    return true;
  }

  // The pids in the namespace of `host` (ip netns pids).
  std::vector<pid_t> pids(char host) const {
    std::string out;
    run_tool(ip_, {"netns", "pids", ns(host)}, &out);
    std::vector<pid_t> found;
    std::istringstream in(out);
    for (long p = 0; in >> p;) found.push_back(static_cast<pid_t>(p));
    return found;
  }

  void link_down(char host) const {
    run_tool(ip_, {"-n", ns(host), "link", "set", "eth0", "down"});
  }
  const fs::path& ip() const { return ip_; }
  const std::string& delay_by() const { return delay_by_; }

 private:
  fs::path dir_;
  fs::path ip_;
  std::string prefix_;
  std::vector<std::string> created_;
  std::string delay_by_ = "none";
  pid_t hub_ = -1;
};

fs::path write_token(const fs::path& dir) {
  fs::path token = dir / "token";
  write_file(token, "multihost-test-token-0123456789abcdef\n");
  ::chmod(token.c_str(), 0600);
  return token;
}

void write_hosts(const fs::path& file, std::uint32_t agent_domain, const fs::path& token) {
  write_file(file,
             "agents:\n"
             "  a: {address: 10.213.0.1}\n"
             "  b: {address: 10.213.0.2}\n"
             "  c: {address: 10.213.0.3}\n"
             "launcher: {address: 10.213.0.1}\n"
             "agent_domain: " +
                 std::to_string(agent_domain) +
                 "\n"
                 "placement: {physics: a, bus: a, body: b, leg_L1: b, leg_L2: b, leg_L3: b,\n"
                 "            leg_R1: c, leg_R2: c, leg_R3: c}\n"
                 "token_file: " +
                 token.string() + "\n");
}

// One agent per namespace, stopped (SIGTERM, then SIGKILL) when the test ends.
class Agents {
 public:
  Agents(const NetnsLab& lab, const fs::path& dir, std::uint32_t domain, const fs::path& token) {
    for (const char host : kHosts) {
      cluster::SpawnOptions options;
      options.stdout_file = options.stderr_file = dir / (std::string("agent_") + host + ".log");
      options.parent_death_signal = SIGTERM;
      pids_[host] = cluster::spawn(
          lab.ip(),
          {"netns", "exec", lab.ns(host), hannibal_bin().string(), "agent", "--name",
           std::string(1, host), "--interface", address_of(host), "--peers", all_peers(),
           "--token-file", token.string(), "--domain", std::to_string(domain), "--work-dir",
           (dir / (std::string("agent_") + host)).string()},
          options);
    }
  }
  Agents(const Agents&) = delete;
  Agents& operator=(const Agents&) = delete;
  ~Agents() {
    for (const auto& [host, pid] : pids_) stop(host);
  }
  void kill(char host) const { ::kill(pids_.at(host), SIGKILL); }
  std::optional<cluster::ExitStatus> stop(char host) {
    const pid_t pid = pids_[host];
    if (pid <= 0) return std::nullopt;
    pids_[host] = -1;
    ::kill(pid, SIGTERM);
    return cluster::wait_exit_for(pid, std::chrono::seconds(10));
  }

 private:
  std::map<char, pid_t> pids_;
};

Child launch_in(const NetnsLab& lab, char host, const std::vector<std::string>& args,
                const fs::path& log_prefix) {
  Child c;
  c.stdout_path = log_prefix.string() + ".stdout";
  c.stderr_path = log_prefix.string() + ".stderr";
  c.started = Clock::now();
  cluster::SpawnOptions options;
  options.stdout_file = c.stdout_path;
  options.stderr_file = c.stderr_path;
  options.parent_death_signal = SIGTERM;
  std::vector<std::string> full = {"netns", "exec", lab.ns(host), hannibal_bin().string()};
  full.insert(full.end(), args.begin(), args.end());
  c.pid = cluster::spawn(lab.ip(), full, options);
  return c;
}

constexpr const char* kSkipMessage = "network namespaces cannot be created here";

// Whether this process may create a network namespace: one is added and deleted again.
bool namespaces_available(std::string* why) {
  const fs::path ip = ip_bin();
  if (ip.empty()) {
    *why = "no ip command (iproute2)";
    return false;
  }
  const std::string probe = kNamespacePrefix + std::to_string(getpid()) + "probe";
  std::string out;
  if (run_tool(ip, {"netns", "add", probe}, &out) != 0) {
    *why = "ip netns add: " + out;
    return false;
  }
  run_tool(ip, {"netns", "delete", probe});
  return true;
}

class Multihost : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    // Before anything else (the run directory too): a user without CAP_NET_ADMIN skips here.
    if (!namespaces_available(&why)) GTEST_SKIP() << kSkipMessage << " (" << why << ")";
    dir_ = test_dir();
    lab_ = std::make_unique<NetnsLab>(dir_);
    if (!lab_->create(kLinkDelayMs, &why)) GTEST_SKIP() << kSkipMessage << " (" << why << ")";
    std::cout << "link delay " << kLinkDelayMs << " ms by " << lab_->delay_by() << std::endl;
    agent_lease_ = std::make_unique<transport::DomainLease>(static_cast<std::uint64_t>(getpid()));
    token_ = write_token(dir_);
    write_hosts(dir_ / "hosts.yaml", agent_lease_->id(), token_);
    agents_ = std::make_unique<Agents>(*lab_, dir_, agent_lease_->id(), token_);
  }
  void TearDown() override {
    agents_.reset();
    if (lab_ && !HasFatalFailure() && !IsSkipped()) {
      for (const char host : kHosts) {
        const auto left = lab_->pids(host);
        EXPECT_TRUE(left.empty()) << "processes left in namespace " << lab_->ns(host) << ":"
                                  << describe(left);
      }
    }
    lab_.reset();
  }

  fs::path dir_;
  std::unique_ptr<NetnsLab> lab_;
  std::unique_ptr<transport::DomainLease> agent_lease_;
  fs::path token_;
  std::unique_ptr<Agents> agents_;
};

TEST_F(Multihost, ThreeHostsMatchOneHost) {
  const std::vector<std::string> common = {"launch",     scenario("default.yaml").string(),
                                           "--duration", "5",
                                           "--no-plots", "--no-progress"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = common;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const Result single = run_hannibal(with({"--out", (dir_ / "single").string()}), dir_ / "single",
                                     std::chrono::seconds(120));
  ASSERT_TRUE(single.exited()) << single.transcript();
  Child c = launch_in(
      *lab_, 'a',
      with({"--out", (dir_ / "multi").string(), "--hosts", (dir_ / "hosts.yaml").string()}),
      dir_ / "multi");
  const Result multi = wait_child(c, std::chrono::seconds(180));
  ASSERT_FALSE(multi.timed_out) << multi.transcript();
  EXPECT_EQ(multi.exit_code, single.exit_code) << multi.transcript();
  const json summary = read_json(dir_ / "multi" / "summary.json");
  EXPECT_TRUE(summary.value("complete", false)) << summary.dump(2);
  const std::string telemetry = read_file(dir_ / "multi" / "telemetry.csv");
  EXPECT_GT(telemetry.size(), 10000U);
  EXPECT_TRUE(telemetry == read_file(dir_ / "single" / "telemetry.csv"))
      << "telemetry differs from the single-host run";
  EXPECT_TRUE(read_file(dir_ / "multi" / "bus.csv") == read_file(dir_ / "single" / "bus.csv"));
  // Every process's log came back from its agent: it names the process in each line.
  for (const char* process : kProcesses) {
    const std::string log = read_file(dir_ / "multi" / "logs" / (std::string(process) + ".log"));
    EXPECT_NE(log.find(std::string("[") + process + "]"), std::string::npos)
        << process << ".log: '" << log << "'";
  }
  for (const char* file : {"physics_stats.json", "bus_stats.json", "bus_utilization.csv"})
    EXPECT_TRUE(fs::exists(dir_ / "multi" / file)) << file;
  ASSERT_TRUE(summary.contains("hosts")) << summary.dump(2);
  EXPECT_TRUE(summary["hosts"]["lost"].is_null());
  for (const char host : kHosts) {
    const json a = summary["hosts"]["agents"][std::string(1, host)];
    EXPECT_TRUE(a.value("files_complete", false)) << a.dump();
    EXPECT_EQ(a.value("address", ""), address_of(host));
  }
  // The agents kept nothing: their session directories are gone.
  for (const char host : kHosts) {
    const fs::path work = dir_ / (std::string("agent_") + host);
    EXPECT_TRUE(fs::is_empty(work)) << work;
  }
}

// The scenario's process faults go through the agents (a SIGKILL request, a restart with
// --start-tick): leg_R2 killed at 5 s and restarted at 10 s on host c, the same bytes as
// on one host.
TEST_F(Multihost, ProcessFaultsOnARemoteHostMatchOneHost) {
  const std::vector<std::string> common = {"launch", scenario("kill_leg.yaml").string(),
                                           "--no-plots", "--no-progress"};
  std::vector<std::string> single_args = common;
  single_args.insert(single_args.end(), {"--out", (dir_ / "single").string()});
  const Result single = run_hannibal(single_args, dir_ / "single", std::chrono::seconds(120));
  ASSERT_TRUE(single.exited()) << single.transcript();
  std::vector<std::string> multi_args = common;
  multi_args.insert(multi_args.end(), {"--out", (dir_ / "multi").string(), "--hosts",
                                       (dir_ / "hosts.yaml").string()});
  Child c = launch_in(*lab_, 'a', multi_args, dir_ / "multi");
  const Result multi = wait_child(c, std::chrono::seconds(180));
  ASSERT_FALSE(multi.timed_out) << multi.transcript();
  EXPECT_EQ(multi.exit_code, single.exit_code) << multi.transcript();
  const json summary = read_json(dir_ / "multi" / "summary.json");
  EXPECT_TRUE(summary.value("complete", false)) << summary.dump(2);
  const json r2 = process_entry(summary, "leg_R2");
  EXPECT_EQ(r2.value("restarts", 0), 1) << r2.dump();
  EXPECT_TRUE(r2.value("killed_by_fault", false) ||
              joined_events(r2).find("fault") != std::string::npos)
      << r2.dump();
  EXPECT_TRUE(read_file(dir_ / "multi" / "telemetry.csv") ==
              read_file(dir_ / "single" / "telemetry.csv"))
      << "telemetry differs from the single-host run";
  // Both starts of leg_R2 wrote to its log (appended on host c, returned once).
  const std::string log = read_file(dir_ / "multi" / "logs" / "leg_R2.log");
  EXPECT_NE(log.find("start tick 1000"), std::string::npos) << log;
}

// Whether the launcher `c` got its processes ready and started the run within 60 s.
::testing::AssertionResult started(const Child& c) {
  if (eventually(
          [&] {
            return read_file(c.stdout_path).find("processes ready; starting") != std::string::npos;
          },
          std::chrono::seconds(60)))
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "not started in 60 s:\n"
                                       << read_file(c.stdout_path) << read_file(c.stderr_path);
}

// The third host goes away mid-run (its agent killed, or its link down): the run ends,
// incomplete, with the host named, and nothing is left running in any namespace.
void expect_lost_host_ends_run(const fs::path& dir, const NetnsLab& lab,
                               const std::function<void()>& lose_c) {
  Child c = launch_in(lab, 'a',
                      {"launch", scenario("default.yaml").string(), "--mode", "realtime",
                       "--duration", "30", "--no-plots", "--no-progress", "--out",
                       (dir / "multi").string(), "--hosts", (dir / "hosts.yaml").string()},
                      dir / "multi");
  ASSERT_TRUE(started(c));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  lose_c();
  const auto lost_at = Clock::now();
  const Result r = wait_child(c, std::chrono::seconds(90));
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(r.exit_code, 1) << r.transcript();
  // Noticed after the agents' 2 s of silence, plus the stop and the files of the others.
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - lost_at).count(), 20.0);
  const json summary = read_json(dir / "multi" / "summary.json");
  EXPECT_FALSE(summary.value("complete", true));
  EXPECT_NE(summary.value("incomplete_reason", "").find("host c (10.213.0.3) lost"),
            std::string::npos)
      << summary.value("incomplete_reason", "");
  ASSERT_TRUE(summary.contains("hosts"));
  EXPECT_EQ(summary["hosts"]["lost"], "c") << summary["hosts"].dump(2);
  EXPECT_TRUE(summary["hosts"]["agents"]["a"].value("files_complete", false));
  EXPECT_TRUE(summary["hosts"]["agents"]["b"].value("files_complete", false));
  // Realtime: the ticks each host's commands came late, the lost host's for 2 s at least
  // (every tick from the loss until it was declared lost, three controllers).
  const json& agents = summary["hosts"]["agents"];
  EXPECT_GT(agents["c"].value("late_ticks", 0), 3 * 100) << agents.dump(2);
  EXPECT_TRUE(agents["a"].contains("late_ticks")) << agents.dump(2);
  // And how long the round trip to each host's controllers took: at least the link delay
  // there and back (physics is on a, which has no controller).
  EXPECT_FALSE(agents["a"].contains("response_us")) << agents.dump(2);
  EXPECT_GE(agents["b"].value("response_us", json::object()).value("p50", 0),
            static_cast<int>(2 * 1000 * kLinkDelayMs))
      << agents.dump(2);
  EXPECT_LE(agents["b"].value("response_us", json::object()).value("p50", 0),
            agents["b"].value("response_us", json::object()).value("max", -1))
      << agents.dump(2);
  // The hosts still there returned their processes' logs.
  for (const char* process : {"physics", "bus", "body", "leg_L1"}) {
    EXPECT_NE(read_file(dir / "multi" / "logs" / (std::string(process) + ".log")).size(), 0U)
        << process;
  }
}

TEST_F(Multihost, AgentKilledEndsTheRunNamingTheHost) {
  expect_lost_host_ends_run(dir_, *lab_, [&] { agents_->kill('c'); });
  // Its processes died with it (parent-death signal).
  EXPECT_TRUE(eventually([&] { return lab_->pids('c').empty(); }, std::chrono::seconds(5)))
      << describe(lab_->pids('c'));
}

TEST_F(Multihost, LinkDownEndsTheRunNamingTheHost) {
  expect_lost_host_ends_run(dir_, *lab_, [&] { lab_->link_down('c'); });
  // The agent cut off hears its launcher no more and stops its processes; only it is left.
  EXPECT_TRUE(eventually([&] { return lab_->pids('c').size() == 1; }, std::chrono::seconds(10)))
      << describe(lab_->pids('c'));
}

// `hannibal drive` and `hannibal inject` from a host that has neither physics nor the body
// reach a multi-host run with that host's --interface and --peers (without them they
// look on its loopback and find no run). The turn is applied by the body on host b and
// recorded, the injected bus fault by the bus on host a.
TEST_F(Multihost, DriveAndInjectFromAnotherHostReachTheRun) {
  const transport::DomainLease run_lease(static_cast<std::uint64_t>(getpid()) + 5);
  const std::string domain = std::to_string(run_lease.id());
  const fs::path run = dir_ / "multi";
  Child c = launch_in(*lab_, 'a',
                      {"launch", scenario("default.yaml").string(), "--mode", "realtime",
                       "--duration", "14", "--domain", domain, "--no-plots", "--no-progress",
                       "--out", run.string(), "--hosts", (dir_ / "hosts.yaml").string()},
                      dir_ / "multi");
  ASSERT_TRUE(started(c));
  // Tick 0 comes 0.5 s after START (the realtime origin's lead); the turn must come after
  // the robot has walked a second, so the drive waits that long on top of the lonely try.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const auto from_c = [&](std::vector<std::string> args, std::string* out) {
    args.insert(args.begin(), {"netns", "exec", lab_->ns('c'), hannibal_bin().string()});
    return run_tool(lab_->ip(), args, out);
  };
  const std::vector<std::string> network = {"--interface", address_of('c'), "--peers", all_peers()};
  std::string lonely;
  const int lonely_rc =
      from_c({"drive", "--domain", domain, "--wait", "1", "--send", "turn=0.5"}, &lonely);
  std::vector<std::string> drive = {"drive", "--domain", domain, "--send", "turn=0.5"};
  drive.insert(drive.end(), network.begin(), network.end());
  std::string drove;
  const int drive_rc = from_c(drive, &drove);
  std::vector<std::string> inject = {"inject", "--domain", domain, "{t: 0, bus: {loss: 0.05}}"};
  inject.insert(inject.end(), network.begin(), network.end());
  std::string injected;
  const int inject_rc = from_c(inject, &injected);
  const Result r = wait_child(c, std::chrono::seconds(120));
  ASSERT_FALSE(r.timed_out) << r.transcript();
  EXPECT_EQ(lonely_rc, 1) << lonely;
  EXPECT_NE(lonely.find("no run on DDS domain"), std::string::npos) << lonely;
  ASSERT_EQ(drive_rc, 0) << drove;
  ASSERT_EQ(inject_rc, 0) << injected;
  const json summary = read_json(run / "summary.json");
  EXPECT_TRUE(summary.value("complete", false)) << summary.dump(2);

  // The turn: in commands.csv (written on host b, returned), and the robot turned left.
  const Csv commands = read_csv(run / "commands.csv");
  ASSERT_EQ(commands.rows.size(), 1U) << read_file(run / "commands.csv");
  EXPECT_EQ(commands.text(0, "source"), "drive");
  const double t_turn = commands.number(0, "t");
  const Csv tel = read_csv(run / "telemetry.csv");
  ASSERT_EQ(tel.rows.size(), 1401U);
  const auto row = static_cast<std::size_t>(std::llround(t_turn / 0.01));
  ASSERT_GE(row, 100U) << "a turn before the robot walked: t = " << t_turn;
  ASSERT_LT(row + 300, tel.rows.size()) << "the turn came too late to be seen: t = " << t_turn;
  // The bus fault: applied by the bus, at a tick of the run, and in scenario.yaml.
  const json& faults = summary["injected_faults"];
  ASSERT_TRUE(faults.is_array()) << summary.dump(2);
  ASSERT_EQ(faults.size(), 1U) << faults.dump(2);
  EXPECT_EQ(faults[0].value("stage", ""), "bus") << faults.dump(2);
  EXPECT_TRUE(faults[0].value("applied", false)) << faults.dump(2);
  EXPECT_NE(read_file(run / "scenario.yaml").find("bus: {loss: 0.05}"), std::string::npos);
  // The body's network took it: its turn agent broadcast 0.5 (500 in the bus's units) from
  // then on, and the bus delivered it (a body late for that tick is still on the bus).
  const Csv bus = read_csv(run / "bus.csv");
  std::string turn_status;
  for (std::size_t i = 0; i < bus.rows.size() && turn_status.empty(); ++i) {
    if (bus.text(i, "src") == "body" && bus.text(i, "dst") == "all" &&
        bus.number(i, "value") == 500 && bus.number(i, "t_queued") >= t_turn - 1e-9)
      turn_status = bus.text(i, "status");
  }
  EXPECT_EQ(turn_status, "delivered")
      << "no turn broadcast by the body after t = " << t_turn << ": '" << turn_status << "'";
  // Every leg walked: in realtime a process late for a tick is late, not absent, and gets
  // the frames of the ticks it skipped (before 2026-12-17, 4 runs of 11 here lost a one-shot
  // message that way: L1 and R3, late for tick 0, missed the gait broadcast and stood).
  for (const char* leg : {"L1", "L2", "L3", "R1", "R2", "R3"}) {
    bool walked = false;
    for (std::size_t i = 0; i < tel.rows.size() && !walked; ++i)
      walked = tel.number(i, std::string(leg) + "_phase") != 0;
    EXPECT_TRUE(walked) << leg << " never walked";
  }
  // Straight before the turn (the second before it), turning after it. Realtime under a
  // loaded CI machine misses deadlines (53 in one run), and the robot then wobbles by up to
  // 0.025 rad in a second; the turn of 0.5 takes it 0.7 rad round in the 13 s after.
  EXPECT_LT(std::abs(tel.number(row, "yaw") - tel.number(row - 100, "yaw")), 0.06)
      << "turning before t = " << t_turn;
  EXPECT_GT(tel.number(tel.rows.size() - 1, "yaw") - tel.number(row, "yaw"), 0.3)
      << "turned from t = " << t_turn;
}

// Not a namespace test: an agent on loopback refuses a launcher with the wrong token, and
// says so in its log.
TEST(MultihostLoopback, WrongTokenIsRefusedAndLogged) {
  const fs::path dir = test_dir();
  const transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) + 7);
  const fs::path good = write_token(dir);
  const fs::path bad = dir / "bad_token";
  write_file(bad, "not-the-agents-token-at-all\n");
  ::chmod(bad.c_str(), 0600);
  write_file(dir / "hosts.yaml",
             "agents: {a: {address: 127.0.0.1}}\nlauncher: {address: 127.0.0.1}\n"
             "agent_domain: " +
                 std::to_string(lease.id()) +
                 "\nplacement: {physics: a, bus: a, body: a, leg_L1: a, leg_L2: a, leg_L3: a, "
                 "leg_R1: a, leg_R2: a, leg_R3: a}\ntoken_file: " +
                 bad.string() + "\n");
  Child agent = spawn_hannibal({"agent", "--name", "a", "--token-file", good.string(), "--domain",
                                std::to_string(lease.id()), "--work-dir", (dir / "agent").string()},
                               dir / "agent");
  const Result r = run_hannibal(
      {"launch", scenario("default.yaml").string(), "--duration", "1", "--no-plots",
       "--no-progress", "--out", (dir / "run").string(), "--hosts", (dir / "hosts.yaml").string()},
      dir / "run", std::chrono::seconds(60));
  ::kill(agent.pid, SIGTERM);
  const Result agent_result = wait_child(agent, std::chrono::seconds(10));
  EXPECT_EQ(r.exit_code, 1) << r.transcript();
  const json summary = read_json(dir / "run" / "summary.json");
  EXPECT_NE(summary.value("incomplete_reason", "").find("wrong or missing token"),
            std::string::npos)
      << summary.dump(2);
  EXPECT_NE(agent_result.out.find("rejected: wrong or missing token"), std::string::npos)
      << agent_result.transcript();
  EXPECT_TRUE(processes_using(dir / "agent").empty());
}

// The agent refuses to start with a token file others may read.
TEST(MultihostLoopback, AgentRefusesAnOpenTokenFile) {
  const fs::path dir = test_dir();
  const fs::path token = write_token(dir);
  ::chmod(token.c_str(), 0644);
  const Result r = run_hannibal({"agent", "--name", "a", "--token-file", token.string(),
                                 "--work-dir", (dir / "agent").string()},
                                dir / "agent", std::chrono::seconds(20));
  EXPECT_EQ(r.exit_code, 2) << r.transcript();
  EXPECT_NE(r.err.find("mode 0644"), std::string::npos) << r.err;
}

// The slowdown of a multi-host run (README, Multi-host): wall time of the default scenario
// on one host and on three namespaces at each link delay, the median of a few runs. Not a
// ctest entry (minutes): multihost_test --gtest_also_run_disabled_tests
// --gtest_filter=*Slowdown*; HANNIBAL_SLOWDOWN_RUNS sets the runs per point (default 3).
TEST(MultihostMeasure, DISABLED_Slowdown) {
  const fs::path dir = test_dir();
  const char* runs_env = std::getenv("HANNIBAL_SLOWDOWN_RUNS");
  const int runs = runs_env != nullptr ? std::atoi(runs_env) : 3;
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto wall_of = [](const fs::path& run) {
    return read_json(run / "summary.json").value("wall_time_s", 0.0);
  };
  const std::vector<std::string> common = {"launch", scenario("default.yaml").string(),
                                           "--no-plots", "--no-progress"};
  std::vector<double> single;
  for (int i = 0; i < runs; ++i) {
    std::vector<std::string> a = common;
    const fs::path out = dir / ("single_" + std::to_string(i));
    a.insert(a.end(), {"--out", out.string()});
    ASSERT_TRUE(run_hannibal(a, out, std::chrono::seconds(300)).exited());
    single.push_back(wall_of(out));
  }
  std::ostringstream table;
  table << "| link delay | wall time (median of " << runs << ") | vs one host |\n|---|---|---|\n";
  table << "| one host (loopback) | " << median(single) << " s | 1.00 |\n";
  for (const double delay : {0.0, 2.0, 10.0}) {
    const fs::path point = dir / ("delay_" + std::to_string(static_cast<int>(delay)));
    fs::create_directories(point);
    NetnsLab lab(point);
    std::string why;
    if (!namespaces_available(&why) || !lab.create(delay, &why))
      GTEST_SKIP() << kSkipMessage << " (" << why << ")";
    const transport::DomainLease lease(static_cast<std::uint64_t>(getpid()) + 3);
    const fs::path token = write_token(point);
    write_hosts(point / "hosts.yaml", lease.id(), token);
    Agents agents(lab, point, lease.id(), token);
    std::vector<double> walls;
    for (int i = 0; i < runs; ++i) {
      std::vector<std::string> a = common;
      const fs::path out = point / ("run_" + std::to_string(i));
      a.insert(a.end(), {"--out", out.string(), "--hosts", (point / "hosts.yaml").string()});
      Child c = launch_in(lab, 'a', a, out);
      const Result r = wait_child(c, std::chrono::seconds(600));
      ASSERT_FALSE(r.timed_out) << r.transcript();
      EXPECT_TRUE(read_file(out / "telemetry.csv") ==
                  read_file(dir / "single_0" / "telemetry.csv"));
      walls.push_back(wall_of(out));
    }
    table << "| " << delay << " ms (" << lab.delay_by().substr(0, 8) << ") | " << median(walls)
          << " s | " << median(walls) / median(single) << " |\n";
  }
  std::cout << table.str();
  write_file(dir / "slowdown.md", table.str());
}

// The ctest cleanup fixture: namespaces of test processes that are gone (killed by a
// timeout before their destructors ran) are removed.
TEST(MultihostCleanup, StaleNamespaces) {
  const fs::path ip = ip_bin();
  if (ip.empty()) GTEST_SKIP() << kSkipMessage << " (no ip command)";
  std::string out;
  run_tool(ip, {"netns", "list"}, &out);
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind(kNamespacePrefix, 0) != 0) continue;
    const std::string rest = name.substr(std::strlen(kNamespacePrefix));
    const long pid = std::strtol(rest.c_str(), nullptr, 10);
    if (pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH)) continue;
    EXPECT_EQ(run_tool(ip, {"netns", "delete", name}), 0) << name;
  }
}

}  // namespace
}  // namespace hannibal::integration
