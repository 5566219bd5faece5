// Experiment configs: a schema of typed keys, layered YAML files (`extends`), `--set` overrides,
// and errors that name the file, line, column and key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mira/core/error.h"

namespace mira::core {

// Level seeds given as {count, start}, an explicit list, or a "A-B" range (inclusive).
struct LevelSet {
  std::vector<uint64_t> seeds;  // in order, unique
  bool as_range = false;        // printed back as {count, start} when true
  bool operator==(const LevelSet&) const = default;
};

// The value of one key after typing.
using ConfigValue = std::variant<int64_t, double, bool, std::string, std::vector<double>, LevelSet,
                                 std::vector<int64_t>>;

enum class KeyType { kInt, kFloat, kBool, kString, kEnum, kFloatList, kLevels, kIntList };

// Name of a type as error messages and `mira config --schema` print it.
const char* KeyTypeName(KeyType type);

// A numeric range; `open` ends exclude their bound.
struct Range {
  std::optional<double> lo, hi;
  bool lo_open = false, hi_open = false;
  bool Contains(double v) const;
  std::string ToString() const;  // "> 0", "[1, 64]", "" when unbounded
};

// One key of the schema.
struct KeySpec {
  std::string key;  // dotted path, e.g. "env.train_levels"
  KeyType type = KeyType::kString;
  std::optional<ConfigValue> value;  // the default; nullopt = required
  Range range;                       // numbers (and list elements)
  std::vector<std::string> choices;  // kEnum
  std::string description;           // one line
};

// Every key an experiment may set, in the order they are documented and printed.
class Schema {
 public:
  Schema& Int(std::string key, std::optional<int64_t> value, Range range, std::string description);
  Schema& Float(std::string key, std::optional<double> value, Range range, std::string description);
  Schema& Bool(std::string key, std::optional<bool> value, std::string description);
  Schema& String(std::string key, std::optional<std::string> value, std::string description);
  Schema& Enum(std::string key, std::optional<std::string> value, std::vector<std::string> choices,
               std::string description);
  Schema& FloatList(std::string key, std::vector<double> value, Range element_range,
                    std::string description);
  Schema& Levels(std::string key, LevelSet value, std::string description);
  Schema& IntList(std::string key, std::vector<int64_t> value, Range element_range,
                  std::string description);
  // A former name of `key`, still read (as `key`, with a deprecation note) so configs written
  // before a rename keep working.
  Schema& Alias(std::string former, std::string key);

  const std::vector<KeySpec>& Keys() const { return keys_; }
  const KeySpec* Find(const std::string& key) const;
  // The key `former` is a former name of, or nullptr.
  const KeySpec* FindAlias(const std::string& former) const;
  // True when `prefix` names a section (a map of keys), e.g. "env".
  bool IsSection(const std::string& prefix) const;
  // The closest key to an unknown `key` (by edit distance), or "" when nothing is close.
  std::string Suggest(const std::string& key) const;
  // Every key with its type, default, range and description, as aligned text.
  std::string Describe() const;

 private:
  Schema& Add(KeySpec spec);
  std::vector<KeySpec> keys_;
  std::map<std::string, std::string> aliases_;  // former name -> key
};

// A value as a config file set it, before typing.
struct RawEntry {
  YAML::Node node;       // the value as parsed
  SourceLocation where;  // where it was set (the key's position)
};

// Keys as the config files and --set gave them (later layers override earlier ones).
struct RawConfig {
  std::map<std::string, RawEntry> entries;
  std::filesystem::path file;  // the top config file
  // One line per former key name met ("file:line:col: 'a' is deprecated: ..."), for the
  // caller to print.
  std::vector<std::string> deprecations;
};

// Reads `path` and the files it `extends` (paths relative to the including file; base first),
// checking every key against `schema`. Throws ConfigError.
RawConfig LoadConfigFile(const std::filesystem::path& path, const Schema& schema);

// Applies one `--set key.path=value` (value in YAML syntax). Throws ConfigError.
void ApplySet(RawConfig& raw, const std::string& assignment, const Schema& schema);

// A typed, validated config: every schema key has a value (given or default).
class Config {
 public:
  // Types every entry, checks ranges and choices, fills defaults, refuses missing required keys.
  // `schema` must outlive the Config.
  static Config Resolve(const RawConfig& raw, const Schema& schema);

  int64_t Int(const std::string& key) const;
  double Float(const std::string& key) const;
  bool Bool(const std::string& key) const;
  const std::string& Str(const std::string& key) const;  // kString and kEnum
  const std::vector<double>& FloatList(const std::string& key) const;
  const LevelSet& Levels(const std::string& key) const;
  const std::vector<int64_t>& IntList(const std::string& key) const;

  // True when a config file or --set gave the key (not its default).
  bool IsSet(const std::string& key) const;
  // Where the key was set; "(default)" when it was not.
  SourceLocation Where(const std::string& key) const;
  // A ConfigError for `key` prefixed with where it was set: "file:line:col: key 'k': message".
  ConfigError ErrorAt(const std::string& key, const std::string& message) const;

  // Replaces a value after cross-key resolution (e.g. an env's default size); keeps its origin.
  void Replace(const std::string& key, ConfigValue value);
  // Marks a key as not applicable (it is then left out of ToYaml); e.g. lava rivers for DoorKey.
  void Omit(const std::string& key);
  bool Omitted(const std::string& key) const;

  // The resolved config as YAML, nested by section, in schema order; reads back to the same config.
  std::string ToYaml() const;
  // SHA-256 of the keys whose values differ from the schema's defaults ("key: value" lines in
  // schema order): equal for configs that behave alike, and unchanged for existing runs when the
  // schema gains a key whose default keeps the old behaviour.
  std::string Hash() const;
  // Hashes `key` under the name `former` (a key renamed after runs were made with it), so those
  // runs' checkpoints still match their config.
  void HashAs(const std::string& key, std::string former);
  const std::filesystem::path& File() const { return file_; }

 private:
  const ConfigValue& Get(const std::string& key, KeyType type) const;

  const Schema* schema_ = nullptr;
  std::filesystem::path file_;
  std::map<std::string, ConfigValue> values_;
  std::map<std::string, SourceLocation> where_;
  std::map<std::string, bool> omitted_;
  std::map<std::string, std::string> hash_names_;
};

// A value as config files and config.yaml write it (YAML flow syntax).
std::string ConfigValueText(const ConfigValue& value);

// Levenshtein edit distance (for key suggestions).
size_t EditDistance(const std::string& a, const std::string& b);

// The candidate nearest to `name` by edit distance (the first of equals), or "" when none is
// within `max_distance`: the "did you mean" of unknown keys, fields and values.
std::string ClosestMatch(const std::string& name, const std::vector<std::string>& candidates,
                         size_t max_distance);
// The distance within which a misspelling of `name` is suggested: max(2, a third of it).
inline size_t SuggestionDistance(const std::string& name) {
  return std::max<size_t>(2, name.size() / 3);
}

}  // namespace mira::core
