// Scenario files: parse, validate, fill in defaults, write back.
#pragma once

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "hannibal/scenario/scenario.hpp"

namespace hannibal::scenario {

// A bad scenario: the message names the file, line, column, key and what was expected,
// e.g. "flat.yaml:7:12: key 'bus.loss': expected a number in [0, 1], got '1.5'".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, int line, int column, std::string key, std::string problem);
  const std::string& file() const noexcept { return file_; }
  int line() const noexcept { return line_; }      // 1-based, 0 if unknown
  int column() const noexcept { return column_; }  // 1-based, 0 if unknown
  const std::string& key() const noexcept { return key_; }
  const std::string& problem() const noexcept { return problem_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
  std::string problem_;
};

// Whether Hannibal's network has a wire of that name. The scenario library does not know
// the network (controller/ is above it): callers that do (the launcher) pass
// controller::has_wire so that `wire` faults naming no wire are refused with their
// position; without one only the name's form is checked.
using WireNameCheck = std::function<bool(std::string_view)>;

// Parses YAML text; `file_name` is used in messages and as the default scenario name.
// Whatever the text, the only exception is ScenarioError: malformed YAML, anchors and
// aliases, complex or duplicate keys, deep nesting, oversized or non-UTF-8 input, several
// documents and an empty document are all reported with their position.
Scenario parse_scenario(std::string_view yaml_text, const std::string& file_name,
                        const WireNameCheck& known_wire = {});
// Parses one `faults` entry given on its own, e.g. "{t: 5, bus: {loss: 0.2}}" (hannibal
// inject): the same syntax and checks, t in [0, kMaxDurationS]. Keys are named 'fault.*'.
Fault parse_fault_text(std::string_view yaml_text, const std::string& source_name,
                       const WireNameCheck& known_wire = {});
// Reads and parses a file (an unreadable file is a ScenarioError too).
Scenario load_scenario(const std::filesystem::path& path, const WireNameCheck& known_wire = {});
// The resolved scenario, every default filled in, as YAML that parse_scenario accepts.
std::string to_yaml(const Scenario& scenario);
// One fault as its scenario entry in flow style (`{t: 5, bus: {loss: 0.3}}`), which
// parse_fault_text reads back.
std::string to_yaml(const Fault& fault);

}  // namespace hannibal::scenario
