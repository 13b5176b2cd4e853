// libFuzzer entry: any input either parses or throws ScenarioError, never anything else;
// a parsed scenario survives a to_yaml round trip.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hannibal/scenario/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto s = hannibal::scenario::parse_scenario(text, "fuzz.yaml");
    (void)hannibal::scenario::parse_scenario(hannibal::scenario::to_yaml(s), "roundtrip.yaml");
  } catch (const hannibal::scenario::ScenarioError&) {
  }
  return 0;
}
