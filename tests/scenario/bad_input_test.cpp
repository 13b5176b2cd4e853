// Malformed and hostile scenario input: every file in bad_input/ (listed with its expected
// line and message in bad_input/expected.txt) is a ScenarioError naming the file and line,
// never another exception, and hostile input is cheap to reject.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hannibal/scenario/parse.hpp"

using namespace hannibal::scenario;
namespace fs = std::filesystem;

namespace {

struct Case {
  std::string file;
  int line = 0;
  std::string fragment;
};

std::vector<Case> expected_cases() {
  std::vector<Case> cases;
  std::ifstream in(fs::path(HANNIBAL_BAD_INPUT_DIR) / "expected.txt");
  for (std::string row; std::getline(in, row);) {
    if (row.empty() || row[0] == '#') continue;
    std::istringstream fields(row);
    Case c;
    fields >> c.file >> c.line >> std::ws;
    std::getline(fields, c.fragment);
    cases.push_back(c);
  }
  return cases;
}

// Runs `parse` expecting a ScenarioError; any other exception fails the test.
template <typename F>
std::string error_of(F&& parse) {
  try {
    parse();
  } catch (const ScenarioError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ScenarioError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error";
  return {};
}

TEST(BadInput, EveryListedFileIsAScenarioErrorWithItsLine) {
  const std::vector<Case> cases = expected_cases();
  ASSERT_GE(cases.size(), 15u) << "expected.txt was not read";
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(HANNIBAL_BAD_INPUT_DIR))
    files += entry.path().extension() == ".yaml";
  EXPECT_EQ(files, cases.size()) << "every bad_input/*.yaml file needs a line in expected.txt";
  for (const Case& c : cases) {
    const fs::path path = fs::path(HANNIBAL_BAD_INPUT_DIR) / c.file;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string what = error_of([&] { load_scenario(path); });
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1)) << c.file;
    EXPECT_EQ(what.rfind(path.string() + ":" + std::to_string(c.line) + ":", 0), 0u)
        << c.file << ": " << what;
    EXPECT_NE(what.find(c.fragment), std::string::npos)
        << c.file << ": '" << c.fragment << "' not in: " << what;
  }
}

TEST(BadInput, ErrorsCarryLineAndColumn) {
  try {
    parse_scenario("name: x\nbus: {loss: 0.1, loss: 0.2}\n", "dup.yaml");
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.column(), 18);
    EXPECT_EQ(e.key(), "bus.loss");
  }
}

TEST(BadInput, AGeneratedAliasBombIsRejectedQuickly) {
  // 2^60 nodes if expanded: cheap only because the first anchor stops the parse.
  std::string text = "a0: &a0 [x, x]\n";
  for (int i = 1; i < 60; ++i) {
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [*a" + std::to_string(i - 1) +
            ", *a" + std::to_string(i - 1) + "]\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NE(error_of([&] { parse_scenario(text, "bomb.yaml"); }).find("bomb.yaml:1:"),
            std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
}

TEST(BadInput, SizeAndNodeCountAreBounded) {
  const std::string big = "name: big\n#" + std::string(2u << 20, 'x') + "\n";
  EXPECT_NE(error_of([&] { parse_scenario(big, "big.yaml"); }).find("input too large"),
            std::string::npos);
  std::string many = "commands: [";
  for (int i = 0; i < 120000; ++i) many += "0,";
  many += "0]\n";
  EXPECT_NE(
      error_of([&] { parse_scenario(many, "many.yaml"); }).find("more than 100000 YAML nodes"),
      std::string::npos);
}

TEST(BadInput, UnreadablePathsAreScenarioErrors) {
  EXPECT_NE(error_of([] { load_scenario(HANNIBAL_BAD_INPUT_DIR); }).find("is a directory"),
            std::string::npos);
  EXPECT_NE(error_of([] { load_scenario("/nonexistent/x.yaml"); }).find("cannot read the file"),
            std::string::npos);
  // An endless file is read up to the size limit, not to the end.
  EXPECT_NE(error_of([] { load_scenario("/dev/zero"); }).find("input too large"),
            std::string::npos);
}

TEST(BadInput, UnicodeAndQuotedScalarsStillParse) {
  const Scenario s = parse_scenario(
      "\xEF\xBB\xBF# caf\xC3\xA9 \xF0\x9F\xA6\xBF\nname: \"x\"\nseed: 0x10\n", "ok.yaml");
  EXPECT_EQ(s.name, "x");
  EXPECT_EQ(s.seed, 16u);
  EXPECT_NE(
      error_of([] { parse_scenario("name: \xED\xA0\x80\n", "surrogate.yaml"); }).find("not UTF-8"),
      std::string::npos);
  EXPECT_NE(error_of([] { parse_scenario("name: \xC0\xAF\n", "overlong.yaml"); }).find("not UTF-8"),
            std::string::npos);
}

TEST(BadInput, LongValuesAreShortenedInMessages) {
  const std::string what =
      error_of([] { parse_scenario("gait: " + std::string(5000, 'q') + "\n", "long.yaml"); });
  EXPECT_LT(what.size(), 300u) << what;
  EXPECT_NE(what.find("qqq..."), std::string::npos) << what;
}

TEST(FaultText, ParsesOneFaultAndNamesPositionsInTheString) {
  const Fault f = parse_fault_text("{t: 5, bus: {loss: 0.2}}", "<fault>");
  EXPECT_EQ(f.action, FaultAction::bus);
  EXPECT_DOUBLE_EQ(f.bus_loss.value(), 0.2);
  EXPECT_DOUBLE_EQ(f.t, 5.0);
  EXPECT_EQ(error_of([] {
              parse_fault_text("{t: 5, bus: {loss: 2}}", "<fault>");
            }).rfind("<fault>:1:20: key 'fault.bus.loss'", 0),
            0u);
}

TEST(FaultText, MalformedStringsAreScenarioErrors) {
  for (const char* text :
       {"", "   ", "[1, 2]", "{t: 1, kill: body}\n---\n{t: 2, kill: body}", "{? [a]: 1}",
        "{t: &x 1, kill: body}", "{t: 1, t: 2, bus: {loss: 0}}", "{t: .nan, bus: {loss: 0}}",
        "{t: 3601, bus: {loss: 0}}", "{t: 1, bus: {}}", "{t: 1}", "\xFF", "{t: 1, sensor: leg}"}) {
    const std::string what = error_of([&] { parse_fault_text(text, "<fault>"); });
    EXPECT_EQ(what.rfind("<fault>:", 0), 0u) << "'" << text << "': " << what;
  }
}

}  // namespace
