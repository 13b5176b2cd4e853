#include "hannibal/scenario/yaml_input.hpp"

#include <algorithm>
#include <optional>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include <yaml-cpp/eventhandler.h>

namespace hannibal::scenario::detail {

std::string shown(std::string_view text) {
  if (text.size() <= kMaxShownChars) return std::string(text);
  // Cut on a UTF-8 character boundary so that the message stays valid UTF-8.
  std::size_t n = kMaxShownChars;
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0u) == 0x80u) --n;
  return std::string(text.substr(0, n)) + "...";
}

void fail_at(const std::string& file, const YAML::Mark& mark, const std::string& key,
             const std::string& problem) {
  const int line = mark.line >= 0 ? mark.line + 1 : 0;
  const int column = mark.column >= 0 ? mark.column + 1 : 0;
  throw ScenarioError(file, line, column, key, problem);
}

void only_keys(const std::string& file, const YAML::Node& node, const std::string& prefix,
               std::initializer_list<std::string_view> allowed) {
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      fail_at(file, kv.first.Mark(), prefix, "expected a key (a plain name)");
    const std::string& k = kv.first.Scalar();
    if (std::find(allowed.begin(), allowed.end(), std::string_view(k)) != allowed.end()) continue;
    std::string list;
    for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    fail_at(file, kv.first.Mark(), prefix.empty() ? k : prefix + "." + k,
            "unknown key; expected one of: " + list);
  }
}

namespace {

YAML::Mark mark_of_offset(std::string_view text, std::size_t offset) {
  YAML::Mark m;
  m.pos = static_cast<int>(offset);
  m.line = 0;
  m.column = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++m.line;
      m.column = 0;
    } else {
      ++m.column;
    }
  }
  return m;
}

// Length of the valid UTF-8 sequence at text[i] (RFC 3629: no overlongs, no surrogates,
// nothing above U+10FFFF), 0 if invalid.
std::size_t utf8_length(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  if (b0 < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    n = 2;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    n = 3;
    if (b0 == 0xE0) lo = 0xA0;
    if (b0 == 0xED) hi = 0x9F;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    n = 4;
    if (b0 == 0xF0) lo = 0x90;
    if (b0 == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > text.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k) {
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  }
  return n;
}

void check_bytes(std::string_view text, const std::string& file) {
  if (text.size() > kMaxInputBytes) {
    throw ScenarioError(file, 0, 0, "",
                        "input too large: " + std::to_string(text.size()) +
                            " bytes, the limit is " + std::to_string(kMaxInputBytes));
  }
  for (std::size_t i = 0; i < text.size();) {
    const auto b = static_cast<unsigned char>(text[i]);
    if (b < 0x20 ? (b != '\t' && b != '\n' && b != '\r') : b == 0x7F) {
      std::ostringstream os;
      os << "control character 0x" << std::hex << static_cast<int>(b) << " is not allowed";
      fail_at(file, mark_of_offset(text, i), "", os.str());
    }
    const std::size_t n = utf8_length(text, i);
    if (n == 0) {
      std::ostringstream os;
      os << "not UTF-8: byte 0x" << std::hex << static_cast<int>(b) << " at offset " << std::dec
         << i;
      fail_at(file, mark_of_offset(text, i), "", os.str());
    }
    i += n;
  }
}

// Watches the parser's events and stops at the first construct the schema has no use for,
// before any tree is built, so that the cost is bounded by the input size.
class Guard : public YAML::EventHandler {
 public:
  explicit Guard(const std::string& file) : file_(file) {}

  std::size_t documents() const noexcept { return documents_; }

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      fail_at(file_, mark, "", "more than one YAML document ('---'); expected exactly one");
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    node(mark, anchor, nullptr);
    leaf_done();
  }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t /*anchor*/) override {
    fail_at(file_, mark, path(), "aliases (*name) are not supported; write the value out");
  }
  void OnScalar(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t anchor,
                const std::string& value) override {
    node(mark, anchor, &value);
    leaf_done();
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value /*style*/) override {
    node(mark, anchor, nullptr);
    open(mark, false);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& mark, const std::string& /*tag*/, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value /*style*/) override {
    node(mark, anchor, nullptr);
    open(mark, true);
  }
  void OnMapEnd() override { close(); }
  void OnAnchor(const YAML::Mark& mark, const std::string& name) override {
    fail_at(file_, mark, path(),
            "anchors (&" + shown(name) + ") are not supported; write the value out");
  }

 private:
  struct Level {
    bool is_map = false;
    bool at_key = true;          // a map: the next node is a key
    std::size_t index = 0;       // a sequence: index of the next item
    std::string key;             // a map: the key whose value comes next
    std::set<std::string> keys;  // a map: keys seen so far
  };

  // Dotted path of the node about to be reported, as the Reader spells keys.
  std::string path() const {
    std::string p;
    for (const Level& l : levels_) {
      if (l.is_map) {
        if (l.at_key) break;
        p += (p.empty() ? "" : ".") + l.key;
      } else {
        p += "[" + std::to_string(l.index) + "]";
      }
    }
    return p;
  }

  // Every node: counted, anchors refused, map keys checked (`scalar` is null for
  // anything but a scalar).
  void node(const YAML::Mark& mark, YAML::anchor_t anchor, const std::string* scalar) {
    if (++nodes_ > kMaxNodes) {
      fail_at(file_, mark, path(), "more than " + std::to_string(kMaxNodes) + " YAML nodes");
    }
    if (anchor != YAML::NullAnchor) {
      fail_at(file_, mark, path(), "anchors (&name) are not supported; write the value out");
    }
    if (levels_.empty() || !levels_.back().is_map || !levels_.back().at_key) return;
    Level& map = levels_.back();
    if (scalar == nullptr || scalar->empty()) {
      fail_at(file_, mark, path(),
              "expected a key (a plain name), got " +
                  std::string(scalar != nullptr ? "an empty string"
                                                : "a null, list or mapping (complex '?' key)"));
    }
    if (*scalar == "<<")
      fail_at(file_, mark, path(), "merge keys (<<) are not supported; write the keys out");
    const std::string full = path().empty() ? *scalar : path() + "." + *scalar;
    if (!map.keys.insert(*scalar).second) fail_at(file_, mark, full, "duplicate key");
    map.key = *scalar;
    map.at_key = false;
    is_key_ = true;
  }

  // After a scalar or null: the enclosing map or sequence moves on.
  void leaf_done() {
    if (is_key_) {
      is_key_ = false;
      return;
    }
    advance();
  }
  void advance() {
    if (levels_.empty()) return;
    Level& l = levels_.back();
    if (l.is_map) {
      l.at_key = true;
    } else {
      ++l.index;
    }
  }
  void open(const YAML::Mark& mark, bool is_map) {
    if (levels_.size() >= kMaxDepth) {
      fail_at(file_, mark, path(), "nested deeper than " + std::to_string(kMaxDepth) + " levels");
    }
    Level level;
    level.is_map = is_map;
    levels_.push_back(std::move(level));
  }
  void close() {
    levels_.pop_back();
    advance();
  }

  const std::string& file_;
  std::vector<Level> levels_;
  std::size_t nodes_ = 0;
  std::size_t documents_ = 0;
  bool is_key_ = false;
};

}  // namespace

YAML::Node load_untrusted(std::string_view text, const std::string& file_name) {
  check_bytes(text, file_name);
  try {
    {
      std::istringstream in{std::string(text)};
      YAML::Parser parser(in);
      Guard guard(file_name);
      while (parser.HandleNextDocument(guard)) {
      }
      if (guard.documents() == 0) return YAML::Node();
    }
    return YAML::Load(std::string(text));
  } catch (const ScenarioError&) {
    throw;
  } catch (const YAML::Exception& e) {
    fail_at(file_name, e.mark, "", "YAML syntax error: " + e.msg);
  }
}

}  // namespace hannibal::scenario::detail
