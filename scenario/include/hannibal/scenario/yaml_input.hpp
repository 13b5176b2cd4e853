// Reading YAML from outside the program (files, command lines) without trusting it: every
// problem, yaml-cpp's own exceptions included, becomes a ScenarioError with file:line:column.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <string>
#include <string_view>

#include <yaml-cpp/yaml.h>

#include "hannibal/scenario/parse.hpp"

namespace hannibal::scenario::detail {

// Bounds that keep hostile input cheap: real scenarios have a few hundred nodes, nested at
// most 4 deep.
inline constexpr std::size_t kMaxInputBytes = 1u << 20;
inline constexpr std::size_t kMaxNodes = 100'000;
inline constexpr std::size_t kMaxDepth = 32;
inline constexpr std::size_t kMaxShownChars = 60;

// Checks the raw text and the YAML event stream, then builds the tree. Rejected, each with
// the position of the offending byte or node:
//   more than kMaxInputBytes, bytes that are not UTF-8, control characters (other than
//   tab, CR, LF); YAML syntax errors; more than one document; anchors, aliases and merge
//   keys (`&a`, `*a`, `<<`: an error inside an aliased node would point at the anchor, not
//   at the use, and aliases are how "billion laughs" inputs grow); keys that are not plain
//   non-empty scalars (complex `? [..]` keys, null keys); duplicate keys in one mapping;
//   nesting deeper than kMaxDepth; more than kMaxNodes nodes.
// An empty document (nothing but comments and blank lines) is a null node; what that
// means is the caller's decision.
YAML::Node load_untrusted(std::string_view text, const std::string& file_name);

// A scalar as quoted in a message: at most kMaxShownChars characters.
std::string shown(std::string_view text);

[[noreturn]] void fail_at(const std::string& file, const YAML::Mark& mark, const std::string& key,
                          const std::string& problem);

// Rejects a key of the mapping `node` that is not in `allowed` (at `prefix.key`, naming the
// allowed ones in their order): the one check of unknown keys for every input file.
void only_keys(const std::string& file, const YAML::Node& node, const std::string& prefix,
               std::initializer_list<std::string_view> allowed);

}  // namespace hannibal::scenario::detail
