#include "hannibal/launcher/hosts.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "hannibal/scenario/scenario.hpp"
#include "hannibal/scenario/yaml_input.hpp"  // the same untrusted-YAML checks as scenarios

namespace hannibal::launcher {

namespace {

namespace detail = scenario::detail;

[[noreturn]] void fail(const std::string& file, const YAML::Node& node, const std::string& key,
                       const std::string& problem) {
  detail::fail_at(file, node.Mark(), key, problem);
}

std::string scalar(const std::string& file, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) fail(file, node, key, "expected a plain value");
  return node.Scalar();
}

void only_keys(const std::string& file, const YAML::Node& node, const std::string& prefix,
               std::initializer_list<std::string_view> allowed) {
  if (!node.IsMap()) fail(file, node, prefix, "expected a mapping");
  detail::only_keys(file, node, prefix, allowed);
}

std::string address(const std::string& file, const YAML::Node& node, const std::string& key) {
  std::string a = scalar(file, node, key);
  if (!transport::is_ipv4_address(a))
    fail(file, node, key, "expected an IPv4 address, got '" + detail::shown(a) + "'");
  return a;
}

bool valid_name(const std::string& name) {
  return !name.empty() && name.size() <= 32 && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
  });
}

std::filesystem::path expand_home(const std::string& path) {
  if (path.rfind("~/", 0) == 0) {
    const char* home = std::getenv("HOME");
    if (home != nullptr && *home != '\0') return std::filesystem::path(home) / path.substr(2);
  }
  return path;
}

}  // namespace

std::string_view program_of(std::string_view process) {
  if (process == "physics") return "physics_server";
  if (process == "bus") return "bus_emulator";
  if (process == "body") return "body_process";
  for (std::string_view name : scenario::kProcessNames) {
    if (name == process && process.rfind("leg_", 0) == 0) return "leg_process";
  }
  return {};
}

const AgentHost& HostsFile::agent(const std::string& name) const {
  for (const AgentHost& a : agents) {
    if (a.name == name) return a;
  }
  throw std::out_of_range("no agent '" + name + "'");
}

std::vector<std::string> HostsFile::peers() const {
  std::vector<std::string> out = {launcher_address};
  for (const AgentHost& a : agents) {
    if (std::find(out.begin(), out.end(), a.address) == out.end()) out.push_back(a.address);
  }
  return out;
}

transport::NetworkOptions HostsFile::launcher_network() const {
  transport::NetworkOptions n;
  n.interface_name = launcher_address;
  n.peers = peers();
  return n;
}

std::string read_token_file(const std::filesystem::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0)
    throw std::runtime_error("token file " + file.string() + ": cannot be read");
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error("token file " + file.string() + ": not a regular file");
  const auto mode = st.st_mode & 07777U;
  if (mode != 0600U && mode != 0400U) {
    std::ostringstream os;
    os << "token file " << file.string() << ": mode 0" << std::oct << mode
       << ", expected 0600 (readable by its owner only)";
    throw std::runtime_error(os.str());
  }
  std::ifstream in(file);
  std::string token;
  std::getline(in, token);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())) != 0)
    token.pop_back();
  const bool printable = std::all_of(token.begin(), token.end(), [](char c) {
    return std::isgraph(static_cast<unsigned char>(c)) != 0;
  });
  if (token.size() < 16 || token.size() > 128 || !printable)
    throw std::runtime_error("token file " + file.string() +
                             ": expected one line of 16..128 printable characters");
  return token;
}

HostsFile load_hosts(const std::filesystem::path& hosts_file) {
  const std::string file = hosts_file.string();
  std::ifstream in(hosts_file, std::ios::binary);
  if (!in) throw scenario::ScenarioError(file, 0, 0, "", "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  const YAML::Node root = detail::load_untrusted(ss.str(), file);
  only_keys(file, root, "", {"agents", "placement", "launcher", "token_file", "agent_domain"});
  for (const char* required : {"agents", "placement", "launcher", "token_file"}) {
    if (!root[required]) fail(file, root, required, "missing (required)");
  }
  HostsFile h;
  const YAML::Node agents = root["agents"];
  if (!agents.IsMap() || agents.size() == 0)
    fail(file, agents, "agents", "expected a mapping of agent names to {address}");
  for (const auto& kv : agents) {
    const std::string name = kv.first.Scalar();
    const std::string key = "agents." + name;
    if (!valid_name(name))
      fail(file, kv.first, key, "agent names are 1..32 letters, digits, '_' or '-'");
    only_keys(file, kv.second, key, {"address"});
    if (!kv.second["address"]) fail(file, kv.second, key + ".address", "missing (required)");
    h.agents.push_back({name, address(file, kv.second["address"], key + ".address")});
  }
  const YAML::Node launcher = root["launcher"];
  only_keys(file, launcher, "launcher", {"address"});
  if (!launcher["address"]) fail(file, launcher, "launcher.address", "missing (required)");
  h.launcher_address = address(file, launcher["address"], "launcher.address");
  if (const YAML::Node d = root["agent_domain"]) {
    long long v = -1;
    if (!d.IsScalar() || !YAML::convert<long long>::decode(d, v) || v < 0 ||
        v >= static_cast<long long>(transport::kMaxDomainId))
      fail(file, d, "agent_domain",
           "expected an integer in [0, " + std::to_string(transport::kMaxDomainId - 1) + "]");
    h.agent_domain = static_cast<std::uint32_t>(v);
  }
  const YAML::Node placement = root["placement"];
  if (!placement.IsMap()) fail(file, placement, "placement", "expected a mapping");
  std::set<std::string> agent_names;
  for (const AgentHost& a : h.agents) agent_names.insert(a.name);
  for (const auto& kv : placement) {
    const std::string process = kv.first.Scalar();
    const std::string key = "placement." + process;
    if (program_of(process).empty()) {
      std::string list;
      for (std::string_view n : scenario::kProcessNames)
        list += (list.empty() ? "" : ", ") + std::string(n);
      fail(file, kv.first, key, "unknown process; expected one of: " + list);
    }
    // A process placed twice is a duplicate key, which load_untrusted refuses.
    const std::string agent = scalar(file, kv.second, key);
    if (agent_names.count(agent) == 0)
      fail(file, kv.second, key, "unknown agent '" + detail::shown(agent) + "'");
    h.placement[process] = agent;
  }
  std::string missing;
  for (std::string_view n : scenario::kProcessNames) {
    if (h.placement.count(std::string(n)) == 0)
      missing += (missing.empty() ? "" : ", ") + std::string(n);
  }
  if (!missing.empty()) fail(file, placement, "placement", "not placed: " + missing);
  const YAML::Node token = root["token_file"];
  h.token_file = expand_home(scalar(file, token, "token_file"));
  if (h.token_file.is_relative()) h.token_file = hosts_file.parent_path() / h.token_file;
  try {
    h.token = read_token_file(h.token_file);
  } catch (const std::runtime_error& e) {
    fail(file, token, "token_file", e.what());
  }
  return h;
}

}  // namespace hannibal::launcher
