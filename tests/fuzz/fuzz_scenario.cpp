// libFuzzer target: the scenario parser. Any input either parses or throws ScenarioError
// (anything else escapes and is a crash), and a parsed scenario survives a to_yaml round
// trip unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "hannibal/scenario/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  hannibal::scenario::Scenario s;
  try {
    s = hannibal::scenario::parse_scenario(text, "fuzz.yaml");
  } catch (const hannibal::scenario::ScenarioError&) {
    return 0;
  }
  const std::string yaml = hannibal::scenario::to_yaml(s);
  try {
    const auto again = hannibal::scenario::parse_scenario(yaml, "roundtrip.yaml");
    if (hannibal::scenario::to_yaml(again) != yaml) {
      std::fprintf(stderr, "round trip changed the scenario:\n%s\n", yaml.c_str());
      std::abort();
    }
  } catch (const hannibal::scenario::ScenarioError& e) {
    std::fprintf(stderr, "the resolved scenario does not parse: %s\n%s\n", e.what(), yaml.c_str());
    std::abort();
  }
  return 0;
}
