// Scenario files: parse, validate, fill in defaults, write back.
#pragma once

#include <filesystem>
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

// Parses YAML text; `file_name` is used in messages and as the default scenario name.
Scenario parse_scenario(std::string_view yaml_text, const std::string& file_name);
// Reads and parses a file (an unreadable file is a ScenarioError too).
Scenario load_scenario(const std::filesystem::path& path);
// The resolved scenario, every default filled in, as YAML that parse_scenario accepts.
std::string to_yaml(const Scenario& scenario);

}  // namespace hannibal::scenario
