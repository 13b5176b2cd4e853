// The placement file of `hannibal launch --hosts` (launcher/hosts.hpp): a good file parsed,
// and every kind of mistake refused with file:line naming the key.
#include "hannibal/launcher/hosts.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "hannibal/scenario/parse.hpp"

namespace hannibal::launcher {
namespace {

namespace fs = std::filesystem;

class HostsFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hannibal-hosts-test-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    token_ = dir_ / "token";
    std::ofstream(token_) << "0123456789abcdef-token\n";
    ::chmod(token_.c_str(), 0600);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& text) {
    fs::path p = dir_ / "hosts.yaml";
    std::ofstream(p) << text;
    return p;
  }
  std::string good(const std::string& placement_tail = "leg_R3: a") const {
    return "agents:\n"
           "  a: {address: 10.0.0.1}\n"
           "  b: {address: 10.0.0.2}\n"
           "launcher: {address: 10.0.0.1}\n"
           "placement: {physics: a, bus: a, body: b, leg_L1: b, leg_L2: b, leg_L3: b,\n"
           "            leg_R1: a, leg_R2: a, " +
           placement_tail +
           "}\n"
           "token_file: token\n";
  }
  // The error's text; empty if the file was accepted.
  std::string error_of(const std::string& text) {
    try {
      load_hosts(write(text));
    } catch (const scenario::ScenarioError& e) {
      return e.what();
    }
    return {};
  }

  fs::path dir_;
  fs::path token_;
};

TEST_F(HostsFileTest, GoodFileParses) {
  const HostsFile h = load_hosts(write(good()));
  ASSERT_EQ(h.agents.size(), 2U);
  EXPECT_EQ(h.agents[1].name, "b");
  EXPECT_EQ(h.placement.size(), 9U);
  EXPECT_EQ(h.placement.at("leg_L2"), "b");
  EXPECT_EQ(h.token, "0123456789abcdef-token");
  EXPECT_EQ(h.agent_domain, 0U);
  EXPECT_EQ(h.peers(), (std::vector<std::string>{"10.0.0.1", "10.0.0.2"}));
  const transport::NetworkOptions n = h.launcher_network();
  EXPECT_EQ(n.interface_name, "10.0.0.1");
  EXPECT_NO_THROW(transport::validate(n));
}

TEST_F(HostsFileTest, UnknownProcess) {
  const std::string e = error_of(good("leg_R3: a, leg_X9: b"));
  EXPECT_NE(e.find("hosts.yaml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("placement.leg_X9"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown process"), std::string::npos) << e;
}

TEST_F(HostsFileTest, UnknownAgent) {
  const std::string e = error_of(good("leg_R3: z"));
  EXPECT_NE(e.find("hosts.yaml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown agent 'z'"), std::string::npos) << e;
}

TEST_F(HostsFileTest, ProcessPlacedTwice) {
  const std::string e = error_of(good("leg_R3: a, leg_R1: b"));
  EXPECT_NE(e.find("hosts.yaml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("leg_R1"), std::string::npos) << e;
}

TEST_F(HostsFileTest, ProcessNotPlaced) {
  const std::string e = error_of(good("bus: a").replace(good("bus: a").find("bus: a, "), 8, ""));
  EXPECT_NE(e.find("not placed: leg_R3"), std::string::npos) << e;
}

TEST_F(HostsFileTest, BadAddress) {
  std::string text = good();
  text.replace(text.find("10.0.0.2"), 8, "10.0.0.300");
  const std::string e = error_of(text);
  EXPECT_NE(e.find("hosts.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("agents.b.address"), std::string::npos) << e;
  EXPECT_NE(e.find("IPv4"), std::string::npos) << e;
}

TEST_F(HostsFileTest, UnknownKey) {
  const std::string e = error_of(good() + "multicast: true\n");
  EXPECT_NE(e.find("hosts.yaml:8:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST_F(HostsFileTest, TokenFileOpenToOthers) {
  ::chmod(token_.c_str(), 0644);
  const std::string e = error_of(good());
  EXPECT_NE(e.find("hosts.yaml:7:"), std::string::npos) << e;
  EXPECT_NE(e.find("mode 0644"), std::string::npos) << e;
  EXPECT_THROW(read_token_file(token_), std::runtime_error);
  ::chmod(token_.c_str(), 0400);
  EXPECT_EQ(read_token_file(token_), "0123456789abcdef-token");
}

TEST_F(HostsFileTest, TokenTooShort) {
  std::ofstream(token_) << "short\n";
  EXPECT_THROW(read_token_file(token_), std::runtime_error);
  EXPECT_NE(error_of(good()).find("16..128"), std::string::npos);
}

TEST(Programs, OnlyTheFourBinaries) {
  EXPECT_EQ(program_of("physics"), "physics_server");
  EXPECT_EQ(program_of("bus"), "bus_emulator");
  EXPECT_EQ(program_of("body"), "body_process");
  EXPECT_EQ(program_of("leg_R2"), "leg_process");
  EXPECT_TRUE(program_of("leg_X1").empty());
  EXPECT_TRUE(program_of("/bin/sh").empty());
  EXPECT_TRUE(program_of("").empty());
}

}  // namespace
}  // namespace hannibal::launcher
