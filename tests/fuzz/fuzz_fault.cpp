// libFuzzer target: the fault string of `hannibal inject`. Any input either parses or
// throws ScenarioError, and what the parser accepts the pure validator (check_fault, used
// on faults that arrive over the control topic) accepts too.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "hannibal/scenario/parse.hpp"
#include "hannibal/scenario/validate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  hannibal::scenario::Fault fault;
  try {
    fault = hannibal::scenario::parse_fault_text(text, "<fault>");
  } catch (const hannibal::scenario::ScenarioError&) {
    return 0;
  }
  if (const std::string problem = hannibal::scenario::check_fault(fault); !problem.empty()) {
    std::fprintf(stderr, "parsed, but check_fault says: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
