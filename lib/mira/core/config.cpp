#include "mira/core/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <set>

#include "mira/core/check.h"
#include "mira/core/fs.h"
#include "mira/core/hash.h"

namespace mira::core {
namespace fs = std::filesystem;

namespace {

// At most this many seeds in one level set: a million levels is far beyond any experiment, and
// a larger count would only exhaust memory.
constexpr int64_t kMaxLevelSeeds = 1'000'000;

}  // namespace

// ---------------------------------------------------------------------------------------------
// Types and ranges

const char* KeyTypeName(KeyType type) {
  switch (type) {
    case KeyType::kInt: return "int";
    case KeyType::kFloat: return "float";
    case KeyType::kBool: return "bool";
    case KeyType::kString: return "string";
    case KeyType::kEnum: return "enum";
    case KeyType::kFloatList: return "float list";
    case KeyType::kLevels: return "levels";
    case KeyType::kIntList: return "int list";
  }
  return "?";
}

namespace {

std::string FormatNumber(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e15) return fmt::format("{}", static_cast<int64_t>(v));
  return fmt::format("{}", v);
}

}  // namespace

bool Range::Contains(double v) const {
  if (lo && (lo_open ? !(v > *lo) : !(v >= *lo))) return false;
  if (hi && (hi_open ? !(v < *hi) : !(v <= *hi))) return false;
  return true;
}

std::string Range::ToString() const {
  if (lo && hi) {
    return fmt::format("{}{}, {}{}", lo_open ? "(" : "[", FormatNumber(*lo), FormatNumber(*hi),
                       hi_open ? ")" : "]");
  }
  if (lo) return fmt::format("{} {}", lo_open ? ">" : ">=", FormatNumber(*lo));
  if (hi) return fmt::format("{} {}", hi_open ? "<" : "<=", FormatNumber(*hi));
  return "";
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t subst = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, subst});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string ClosestMatch(const std::string& name, const std::vector<std::string>& candidates,
                         size_t max_distance) {
  std::string best;
  size_t best_distance = std::string::npos;
  for (const std::string& c : candidates) {
    const size_t d = EditDistance(name, c);
    if (d < best_distance) best_distance = d, best = c;
  }
  return best_distance <= max_distance ? best : "";
}

// ---------------------------------------------------------------------------------------------
// Value text (YAML flow syntax), shared by ToYaml and Describe

namespace {

bool IsPlainSafe(const std::string& s) {
  if (s.empty()) return false;
  static const std::set<std::string> kReserved = {"true", "false", "yes", "no", "on",
                                                  "off",  "null",  "~",   "y",  "n"};
  std::string lower = s;
  std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
  if (kReserved.count(lower)) return false;
  for (char c : s) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '/';
    if (!ok) return false;
  }
  // Text that would read back as a number must be quoted.
  double d;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), d);
  if (ec == std::errc() && ptr == s.data() + s.size()) return false;
  return !(s[0] == '-' || s[0] == '.');
}

std::string QuoteString(const std::string& s) {
  if (IsPlainSafe(s)) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else {
      out.push_back(c);
    }
  }
  return out + "\"";
}

std::string FloatText(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string ValueText(const ConfigValue& value) {
  struct Visitor {
    std::string operator()(int64_t v) const { return std::to_string(v); }
    std::string operator()(double v) const { return FloatText(v); }
    std::string operator()(bool v) const { return v ? "true" : "false"; }
    std::string operator()(const std::string& v) const { return QuoteString(v); }
    std::string operator()(const std::vector<double>& v) const {
      std::string out = "[";
      for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + FloatText(v[i]);
      return out + "]";
    }
    std::string operator()(const std::vector<int64_t>& v) const {
      std::string out = "[";
      for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + std::to_string(v[i]);
      return out + "]";
    }
    std::string operator()(const LevelSet& v) const {
      if (v.as_range && !v.seeds.empty()) {
        return fmt::format("{{count: {}, start: {}}}", v.seeds.size(), v.seeds.front());
      }
      std::string out = "[";
      for (size_t i = 0; i < v.seeds.size(); ++i)
        out += (i ? ", " : "") + std::to_string(v.seeds[i]);
      return out + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

}  // namespace

std::string ConfigValueText(const ConfigValue& value) { return ValueText(value); }

// ---------------------------------------------------------------------------------------------
// Schema

Schema& Schema::Add(KeySpec spec) {
  MIRA_CHECK(Find(spec.key) == nullptr, "duplicate schema key " + spec.key);
  MIRA_CHECK(!IsSection(spec.key), "schema key is also a section: " + spec.key);
  keys_.push_back(std::move(spec));
  return *this;
}

Schema& Schema::Int(std::string key, std::optional<int64_t> value, Range range,
                    std::string description) {
  KeySpec s{std::move(key), KeyType::kInt, std::nullopt, range, {}, std::move(description)};
  if (value) s.value = *value;
  return Add(std::move(s));
}

Schema& Schema::Float(std::string key, std::optional<double> value, Range range,
                      std::string description) {
  KeySpec s{std::move(key), KeyType::kFloat, std::nullopt, range, {}, std::move(description)};
  if (value) s.value = *value;
  return Add(std::move(s));
}

Schema& Schema::Bool(std::string key, std::optional<bool> value, std::string description) {
  KeySpec s{std::move(key), KeyType::kBool, std::nullopt, {}, {}, std::move(description)};
  if (value) s.value = *value;
  return Add(std::move(s));
}

Schema& Schema::String(std::string key, std::optional<std::string> value, std::string description) {
  KeySpec s{std::move(key), KeyType::kString, std::nullopt, {}, {}, std::move(description)};
  if (value) s.value = *value;
  return Add(std::move(s));
}

Schema& Schema::Enum(std::string key, std::optional<std::string> value,
                     std::vector<std::string> choices, std::string description) {
  KeySpec s{std::move(key),     KeyType::kEnum,        std::nullopt, {},
            std::move(choices), std::move(description)};
  if (value) s.value = *value;
  return Add(std::move(s));
}

Schema& Schema::FloatList(std::string key, std::vector<double> value, Range element_range,
                          std::string description) {
  return Add({std::move(key),
              KeyType::kFloatList,
              std::move(value),
              element_range,
              {},
              std::move(description)});
}

Schema& Schema::Levels(std::string key, LevelSet value, std::string description) {
  return Add({std::move(key), KeyType::kLevels, std::move(value), {}, {}, std::move(description)});
}

Schema& Schema::IntList(std::string key, std::vector<int64_t> value, Range element_range,
                        std::string description) {
  return Add({std::move(key),
              KeyType::kIntList,
              std::move(value),
              element_range,
              {},
              std::move(description)});
}

const KeySpec* Schema::Find(const std::string& key) const {
  for (const auto& k : keys_) {
    if (k.key == key) return &k;
  }
  return nullptr;
}

Schema& Schema::Alias(std::string former, std::string key) {
  MIRA_CHECK(Find(key) != nullptr, "alias of a key not in the schema: " + key);
  MIRA_CHECK(Find(former) == nullptr && !IsSection(former), "alias is a key already: " + former);
  aliases_[std::move(former)] = std::move(key);
  return *this;
}

const KeySpec* Schema::FindAlias(const std::string& former) const {
  const auto it = aliases_.find(former);
  return it == aliases_.end() ? nullptr : Find(it->second);
}

bool Schema::IsSection(const std::string& prefix) const {
  const std::string p = prefix + ".";
  for (const auto& k : keys_) {
    if (k.key.compare(0, p.size(), p) == 0) return true;
  }
  return false;
}

std::string Schema::Suggest(const std::string& key) const {
  const auto leaf = [](const std::string& k) {
    const size_t dot = k.rfind('.');
    return dot == std::string::npos ? k : k.substr(dot + 1);
  };
  std::string best;
  size_t best_distance = std::string::npos;
  for (const auto& k : keys_) {
    size_t d = EditDistance(key, k.key);
    // The right name in the wrong section is a near miss too.
    if (leaf(k.key) == leaf(key)) d = std::min<size_t>(d, 1);
    if (d < best_distance) {
      best_distance = d;
      best = k.key;
    }
  }
  const size_t limit = std::max<size_t>(2, key.size() / 3);
  return best_distance <= limit ? best : "";
}

std::string Schema::Describe() const {
  struct Row {
    std::string key, type, value, range, description;
  };
  std::vector<Row> rows;
  rows.push_back({"key", "type", "default", "range", "description"});
  for (const auto& k : keys_) {
    Row r{k.key, KeyTypeName(k.type), k.value ? ValueText(*k.value) : "(required)",
          k.range.ToString(), k.description};
    if (k.type == KeyType::kEnum) {
      r.range.clear();
      for (size_t i = 0; i < k.choices.size(); ++i) r.range += (i ? "|" : "") + k.choices[i];
    }
    if ((k.type == KeyType::kFloatList || k.type == KeyType::kIntList) && !r.range.empty()) {
      r.range = "each " + r.range;
    }
    rows.push_back(std::move(r));
  }
  size_t w[4] = {0, 0, 0, 0};
  for (const auto& r : rows) {
    w[0] = std::max(w[0], r.key.size());
    w[1] = std::max(w[1], r.type.size());
    w[2] = std::max(w[2], r.value.size());
    w[3] = std::max(w[3], r.range.size());
  }
  std::string out;
  for (const auto& r : rows) {
    out += fmt::format("{:<{}}  {:<{}}  {:<{}}  {:<{}}  {}\n", r.key, w[0], r.type, w[1], r.value,
                       w[2], r.range, w[3], r.description);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Loading files

namespace {

SourceLocation LocationOf(const std::string& file, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return {file, 0, 0};
  return {file, mark.line + 1, mark.column + 1};
}

ConfigError ErrorAtLocation(const SourceLocation& where, const std::string& message) {
  const std::string prefix = where.ToString();
  return ConfigError(prefix.empty() ? message : prefix + ": " + message);
}

std::string DeprecationNote(const SourceLocation& where, const std::string& former,
                            const std::string& key) {
  const std::string prefix = where.ToString();
  return (prefix.empty() ? "" : prefix + ": ") + "'" + former + "' is deprecated, read as '" + key +
         "' (its name now)";
}

std::string UnknownKeyMessage(const std::string& key, const Schema& schema) {
  std::string message = "unknown key '" + key + "'";
  const std::string suggestion = schema.Suggest(key);
  if (!suggestion.empty()) message += "; did you mean '" + suggestion + "'?";
  return message;
}

class Loader {
 public:
  Loader(const Schema& schema, RawConfig& raw) : schema_(schema), raw_(raw) {}

  void Load(const fs::path& path, const SourceLocation& from) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    const fs::path id = ec ? path : canonical;
    for (size_t i = 0; i < stack_.size(); ++i) {
      if (stack_[i] == id) {
        std::string chain;
        for (size_t j = i; j < stack_.size(); ++j) chain += display_[j] + " -> ";
        throw ErrorAtLocation(from, "circular extends: " + chain + path.string());
      }
    }
    const std::string file = path.string();
    std::string text;
    try {
      text = ReadFile(path);
    } catch (const RuntimeError& e) {
      if (from.file.empty()) throw ConfigError(std::string("config file: ") + e.what());
      throw ErrorAtLocation(from, std::string("extends target cannot be read: ") + e.what());
    }
    if (fs::is_directory(path, ec)) throw ErrorAtLocation(from, file + " is a folder, not a file");
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw ErrorAtLocation({file, e.mark.line + 1, e.mark.column + 1},
                            "YAML syntax error: " + e.msg);
    }
    if (!root || root.IsNull()) return;  // an empty file sets nothing
    if (!root.IsMap()) throw ErrorAtLocation({file, 1, 1}, "expected a map of keys at the top");

    stack_.push_back(id);
    display_.push_back(file);
    // Bases first, so this file's keys override theirs.
    for (const auto& item : root) {
      if (item.first.Scalar() != "extends") continue;
      const YAML::Node& value = item.second;
      const SourceLocation at = LocationOf(file, item.first);
      std::vector<YAML::Node> targets;
      if (value.IsScalar()) {
        targets.push_back(value);
      } else if (value.IsSequence()) {
        for (const auto& v : value) targets.push_back(v);
      } else {
        throw ErrorAtLocation(at, "key 'extends': expected a file path or a list of file paths");
      }
      for (const auto& t : targets) {
        if (!t.IsScalar() || t.Scalar().empty()) {
          throw ErrorAtLocation(LocationOf(file, t), "key 'extends': expected a file path");
        }
        Load(path.parent_path() / t.Scalar(), LocationOf(file, t));
      }
    }
    std::map<std::string, std::string> seen;  // key -> the name it was written as
    Flatten(root, "", file, seen);
    stack_.pop_back();
    display_.pop_back();
  }

 private:
  void Flatten(const YAML::Node& map, const std::string& prefix, const std::string& file,
               std::map<std::string, std::string>& seen) {
    for (const auto& item : map) {
      const SourceLocation at = LocationOf(file, item.first);
      if (!item.first.IsScalar()) throw ErrorAtLocation(at, "keys must be plain names");
      const std::string name = item.first.Scalar();
      if (prefix.empty() && name == "extends") continue;
      const std::string written = prefix.empty() ? name : prefix + "." + name;
      std::string key = written;
      if (const KeySpec* renamed = schema_.FindAlias(written)) {
        raw_.deprecations.push_back(DeprecationNote(at, written, renamed->key));
        key = renamed->key;
      }
      if (const auto [it, fresh] = seen.emplace(key, written); !fresh) {
        if (it->second == written) throw ErrorAtLocation(at, "duplicate key '" + key + "'");
        throw ErrorAtLocation(at, "'" + written + "' and '" + it->second +
                                      "' are one key (a former name and its name now): set '" +
                                      key + "' once");
      }
      if (schema_.Find(key)) {
        raw_.entries[key] = RawEntry{item.second, at};
      } else if (schema_.IsSection(key)) {
        if (item.second.IsNull()) continue;
        if (!item.second.IsMap()) {
          throw ErrorAtLocation(at, "key '" + key + "': expected a section of keys (a map)");
        }
        Flatten(item.second, key, file, seen);
      } else {
        throw ErrorAtLocation(at, UnknownKeyMessage(key, schema_));
      }
    }
  }

  const Schema& schema_;
  RawConfig& raw_;
  std::vector<fs::path> stack_;
  std::vector<std::string> display_;
};

}  // namespace

RawConfig LoadConfigFile(const fs::path& path, const Schema& schema) {
  RawConfig raw;
  raw.file = path;
  Loader(schema, raw).Load(path, SourceLocation{});
  return raw;
}

void ApplySet(RawConfig& raw, const std::string& assignment, const Schema& schema) {
  const SourceLocation where = SourceLocation::OfSet(assignment);
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ErrorAtLocation(where, "expected key.path=value");
  }
  std::string key = assignment.substr(0, eq);
  if (const KeySpec* renamed = schema.FindAlias(key)) {
    raw.deprecations.push_back(DeprecationNote(where, key, renamed->key));
    key = renamed->key;
  }
  if (!schema.Find(key)) {
    if (schema.IsSection(key)) {
      throw ErrorAtLocation(where, "'" + key + "' is a section; set one of its keys");
    }
    throw ErrorAtLocation(where, UnknownKeyMessage(key, schema));
  }
  YAML::Node node;
  try {
    node = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ErrorAtLocation(where, "key '" + key + "': value is not valid YAML: " + e.msg);
  }
  raw.entries[key] = RawEntry{node, where};
}

// ---------------------------------------------------------------------------------------------
// Typing

namespace {

std::string Describe(const YAML::Node& node) {
  if (!node || node.IsNull()) return "nothing";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  if (node.Tag() == "!") return "the string \"" + node.Scalar() + "\"";
  return "'" + node.Scalar() + "'";
}

bool IsPlainScalar(const YAML::Node& node) { return node && node.IsScalar() && node.Tag() != "!"; }

std::optional<double> ParseDouble(const std::string& s) {
  if (s.empty()) return std::nullopt;
  double v = 0;
  const char* first = s.data();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<int64_t> ParseInt(const std::string& s) {
  int64_t v = 0;
  const char* first = s.data();
  if (!s.empty() && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, s.data() + s.size(), v);
  if (ec == std::errc() && ptr == s.data() + s.size() && first != ptr) return v;
  // 3e6 and 1.0e5 are whole numbers too.
  const auto d = ParseDouble(s);
  if (d && *d == std::floor(*d) && std::fabs(*d) <= 9.007199254740992e15) {
    return static_cast<int64_t>(*d);
  }
  return std::nullopt;
}

class Typer {
 public:
  Typer(const KeySpec& spec, const SourceLocation& where) : spec_(spec), where_(where) {}

  [[noreturn]] void Fail(const std::string& expected, const YAML::Node& got) const {
    throw ErrorAtLocation(
        where_, "key '" + spec_.key + "': expected " + expected + ", got " + Describe(got));
  }

  std::string RangeText(const char* noun) const {
    const std::string r = spec_.range.ToString();
    if (r.empty()) return noun;
    if (r[0] == '[' || r[0] == '(') return std::string(noun) + " in " + r;
    return std::string(noun) + " " + r;
  }

  int64_t Int(const YAML::Node& node) const {
    const std::string expected = RangeText("an integer");
    if (!IsPlainScalar(node)) Fail(expected, node);
    const auto v = ParseInt(node.Scalar());
    if (!v || !spec_.range.Contains(static_cast<double>(*v))) Fail(expected, node);
    return *v;
  }

  double Float(const YAML::Node& node) const {
    const std::string expected = RangeText("a number");
    if (!IsPlainScalar(node)) Fail(expected, node);
    const auto v = ParseDouble(node.Scalar());
    if (!v || !spec_.range.Contains(*v)) Fail(expected, node);
    return *v;
  }

  bool Bool(const YAML::Node& node) const {
    if (IsPlainScalar(node)) {
      std::string s = node.Scalar();
      std::transform(s.begin(), s.end(), s.begin(), ::tolower);
      if (s == "true" || s == "yes" || s == "on") return true;
      if (s == "false" || s == "no" || s == "off") return false;
    }
    Fail("true or false", node);
  }

  std::string String(const YAML::Node& node) const {
    if (!node || !node.IsScalar()) Fail("a string", node);
    return node.Scalar();
  }

  std::string Enum(const YAML::Node& node) const {
    std::string choices;
    for (size_t i = 0; i < spec_.choices.size(); ++i) {
      choices += (i ? ", " : "") + spec_.choices[i];
    }
    if (node && node.IsScalar()) {
      const std::string& s = node.Scalar();
      if (std::find(spec_.choices.begin(), spec_.choices.end(), s) != spec_.choices.end()) return s;
      const std::string best = ClosestMatch(s, spec_.choices, SuggestionDistance(s));
      std::string message =
          "key '" + spec_.key + "': expected one of " + choices + "; got '" + s + "'";
      if (!best.empty()) message += " (did you mean '" + best + "'?)";
      throw ErrorAtLocation(where_, message);
    }
    Fail("one of " + choices, node);
  }

  std::vector<double> FloatList(const YAML::Node& node) const {
    std::vector<double> out;
    const std::string element = RangeText("a number");
    const std::string expected = "a list of numbers (each " + element.substr(2) + ")";
    if (IsPlainScalar(node)) {
      out.push_back(Float(node));
      return out;
    }
    if (!node || !node.IsSequence() || node.size() == 0) Fail(expected, node);
    for (const auto& item : node) {
      const auto v = IsPlainScalar(item) ? ParseDouble(item.Scalar()) : std::nullopt;
      if (!v || !spec_.range.Contains(*v)) Fail(expected, item);
      out.push_back(*v);
    }
    return out;
  }

  std::vector<int64_t> IntList(const YAML::Node& node) const {
    std::vector<int64_t> out;
    const std::string element = RangeText("an integer");
    const std::string expected = "a list of integers (each " + element.substr(3) + ")";
    if (IsPlainScalar(node)) {
      out.push_back(Int(node));
      return out;
    }
    if (!node || !node.IsSequence() || node.size() == 0) Fail(expected, node);
    for (const auto& item : node) {
      const auto v = IsPlainScalar(item) ? ParseInt(item.Scalar()) : std::nullopt;
      if (!v || !spec_.range.Contains(static_cast<double>(*v))) Fail(expected, item);
      out.push_back(*v);
    }
    return out;
  }

  static std::string TooMany() {
    return fmt::format("level seeds, at most {} of them", kMaxLevelSeeds);
  }

  LevelSet Levels(const YAML::Node& node) const {
    static const char* kForms =
        "level seeds as {count: N, start: S}, a list of seeds, or a range \"A-B\"";
    LevelSet set;
    if (node && node.IsMap()) {
      std::optional<int64_t> count, start;
      for (const auto& item : node) {
        const std::string k = item.first.Scalar();
        const auto v = IsPlainScalar(item.second) ? ParseInt(item.second.Scalar()) : std::nullopt;
        if (k == "count") {
          if (!v || *v < 1) Fail("count >= 1 in " + std::string(kForms), item.second);
          count = v;
        } else if (k == "start") {
          if (!v || *v < 0) Fail("start >= 0 in " + std::string(kForms), item.second);
          start = v;
        } else {
          throw ErrorAtLocation(where_, "key '" + spec_.key + "': unknown field '" + k +
                                            "' (expected count and start)");
        }
      }
      if (!count) Fail(std::string(kForms) + " (count is missing)", node);
      if (*count > kMaxLevelSeeds) Fail(TooMany(), node);
      // The last seed, start + count - 1, must be an integer too.
      if (start.value_or(0) > std::numeric_limits<int64_t>::max() - *count + 1) {
        Fail(std::string(kForms) + " (start + count - 1 is beyond the largest seed)", node);
      }
      for (int64_t i = 0; i < *count; ++i)
        set.seeds.push_back(static_cast<uint64_t>(start.value_or(0) + i));
      set.as_range = true;
      return set;
    }
    if (node && node.IsSequence() && node.size() > 0) {
      if (node.size() > static_cast<size_t>(kMaxLevelSeeds)) Fail(TooMany(), node);
      std::set<uint64_t> seen;
      for (const auto& item : node) {
        const auto v = IsPlainScalar(item) ? ParseInt(item.Scalar()) : std::nullopt;
        if (!v || *v < 0) Fail(std::string(kForms) + " (seeds are integers >= 0)", item);
        if (!seen.insert(static_cast<uint64_t>(*v)).second) {
          throw ErrorAtLocation(
              where_, "key '" + spec_.key + "': seed " + std::to_string(*v) + " is listed twice");
        }
        set.seeds.push_back(static_cast<uint64_t>(*v));
      }
      return set;
    }
    if (node && node.IsScalar()) {
      const std::string& s = node.Scalar();
      const size_t dash = s.find('-', 1);
      if (dash != std::string::npos) {
        const auto a = ParseInt(s.substr(0, dash));
        const auto b = ParseInt(s.substr(dash + 1));
        if (a && b && *a >= 0 && *a <= *b) {
          if (*b - *a >= kMaxLevelSeeds) Fail(TooMany(), node);
          for (int64_t i = 0; i <= *b - *a; ++i) {
            set.seeds.push_back(static_cast<uint64_t>(*a + i));
          }
          set.as_range = true;
          return set;
        }
      }
    }
    Fail(kForms, node);
  }

  ConfigValue Type(const YAML::Node& node) const {
    switch (spec_.type) {
      case KeyType::kInt: return Int(node);
      case KeyType::kFloat: return Float(node);
      case KeyType::kBool: return Bool(node);
      case KeyType::kString: return String(node);
      case KeyType::kEnum: return Enum(node);
      case KeyType::kFloatList: return FloatList(node);
      case KeyType::kLevels: return Levels(node);
      case KeyType::kIntList: return IntList(node);
    }
    MIRA_CHECK(false, "unknown key type");
  }

 private:
  const KeySpec& spec_;
  const SourceLocation& where_;
};

}  // namespace

Config Config::Resolve(const RawConfig& raw, const Schema& schema) {
  Config config;
  config.schema_ = &schema;
  config.file_ = raw.file;
  for (const auto& [key, entry] : raw.entries) {
    if (!schema.Find(key)) throw ErrorAtLocation(entry.where, UnknownKeyMessage(key, schema));
  }
  for (const auto& spec : schema.Keys()) {
    const auto it = raw.entries.find(spec.key);
    if (it != raw.entries.end()) {
      config.values_[spec.key] = Typer(spec, it->second.where).Type(it->second.node);
      config.where_[spec.key] = it->second.where;
    } else if (spec.value) {
      config.values_[spec.key] = *spec.value;
    } else {
      std::string what = KeyTypeName(spec.type);
      if (spec.type == KeyType::kEnum) {
        what = "one of ";
        for (size_t i = 0; i < spec.choices.size(); ++i) what += (i ? ", " : "") + spec.choices[i];
      }
      throw ErrorAtLocation({raw.file.string(), 0, 0}, "missing required key '" + spec.key + "' (" +
                                                           what + ": " + spec.description + ")");
    }
  }
  return config;
}

const ConfigValue& Config::Get(const std::string& key, KeyType type) const {
  const KeySpec* spec = schema_ ? schema_->Find(key) : nullptr;
  MIRA_CHECK(spec != nullptr, "config key not in schema: " + key);
  const bool same =
      spec->type == type || (type == KeyType::kString && spec->type == KeyType::kEnum);
  MIRA_CHECK(same, "config key " + key + " read as the wrong type");
  return values_.at(key);
}

int64_t Config::Int(const std::string& key) const {
  return std::get<int64_t>(Get(key, KeyType::kInt));
}
double Config::Float(const std::string& key) const {
  return std::get<double>(Get(key, KeyType::kFloat));
}
bool Config::Bool(const std::string& key) const { return std::get<bool>(Get(key, KeyType::kBool)); }
const std::string& Config::Str(const std::string& key) const {
  return std::get<std::string>(Get(key, KeyType::kString));
}
const std::vector<double>& Config::FloatList(const std::string& key) const {
  return std::get<std::vector<double>>(Get(key, KeyType::kFloatList));
}
const std::vector<int64_t>& Config::IntList(const std::string& key) const {
  return std::get<std::vector<int64_t>>(Get(key, KeyType::kIntList));
}
const LevelSet& Config::Levels(const std::string& key) const {
  return std::get<LevelSet>(Get(key, KeyType::kLevels));
}

bool Config::IsSet(const std::string& key) const { return where_.count(key) > 0; }

SourceLocation Config::Where(const std::string& key) const {
  const auto it = where_.find(key);
  if (it != where_.end()) return it->second;
  return {"(default)", 0, 0};
}

ConfigError Config::ErrorAt(const std::string& key, const std::string& message) const {
  SourceLocation where = Where(key);
  if (!IsSet(key)) where = {file_.string() + " (default of " + key + ")", 0, 0};
  return ErrorAtLocation(where, "key '" + key + "': " + message);
}

void Config::Replace(const std::string& key, ConfigValue value) {
  MIRA_CHECK(values_.count(key), "config key not in schema: " + key);
  MIRA_CHECK(values_[key].index() == value.index(),
             "config key " + key + " replaced by another type");
  values_[key] = std::move(value);
}

void Config::Omit(const std::string& key) {
  MIRA_CHECK(values_.count(key), "config key not in schema: " + key);
  omitted_[key] = true;
}

bool Config::Omitted(const std::string& key) const { return omitted_.count(key) > 0; }

std::string Config::ToYaml() const {
  MIRA_CHECK(schema_ != nullptr, "config not resolved");
  // Keys grouped by section in order of first appearance, sections nested.
  struct Node {
    std::string name;
    const KeySpec* spec = nullptr;
    std::vector<Node> children;
  };
  Node root;
  for (const auto& spec : schema_->Keys()) {
    if (Omitted(spec.key)) continue;
    Node* at = &root;
    size_t start = 0;
    while (true) {
      const size_t dot = spec.key.find('.', start);
      const std::string part = spec.key.substr(start, dot == std::string::npos ? dot : dot - start);
      auto it = std::find_if(at->children.begin(), at->children.end(),
                             [&](const Node& n) { return n.name == part; });
      if (it == at->children.end()) {
        at->children.push_back(Node{part, nullptr, {}});
        it = at->children.end() - 1;
      }
      at = &*it;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    at->spec = &spec;
  }
  std::string out;
  const auto emit = [&](const auto& self, const Node& node, int depth) -> void {
    for (const auto& child : node.children) {
      out.append(2 * depth, ' ');
      out += child.name + ":";
      if (child.spec) {
        out += " " + ValueText(values_.at(child.spec->key)) + "\n";
      } else {
        out += "\n";
        self(self, child, depth + 1);
      }
    }
  };
  emit(emit, root, 0);
  return out;
}

std::string Config::Hash() const {
  // Only what differs from the schema's defaults: a key added to the schema later (with a
  // default that keeps the old behaviour) leaves the hashes of existing runs as they were.
  MIRA_CHECK(schema_ != nullptr, "config not resolved");
  std::string text;
  for (const auto& spec : schema_->Keys()) {
    if (Omitted(spec.key)) continue;
    const std::string value = ValueText(values_.at(spec.key));
    if (spec.value && ValueText(*spec.value) == value) continue;
    const auto renamed = hash_names_.find(spec.key);
    text += (renamed == hash_names_.end() ? spec.key : renamed->second) + ": " + value + "\n";
  }
  return Sha256Hex(text);
}

void Config::HashAs(const std::string& key, std::string former) {
  MIRA_CHECK(values_.count(key), "config key not in schema: " + key);
  hash_names_[key] = std::move(former);
}

}  // namespace mira::core
