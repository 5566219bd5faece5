// Config layering, --set overrides and every error kind, with the messages a user sees.
#include "mira/core/config.h"

#include <catch2/catch.hpp>

#include "support/process.h"

using mira::core::ApplySet;
using mira::core::Config;
using mira::core::ConfigError;
using mira::core::LevelSet;
using mira::core::LoadConfigFile;
using mira::core::Range;
using mira::core::Schema;
using mira::test::TempDir;
using mira::test::WriteText;

namespace {

const Schema& TestSchema() {
  static const Schema schema = [] {
    Schema s;
    s.String("name", "", "a name");
    s.Enum("method", std::nullopt, {"ppo", "mira"}, "the method");
    s.Int("seed", 0, Range{0.0, 1000.0}, "run seed");
    s.Float("ppo.learning_rate", 2.5e-4, Range{0.0, std::nullopt, true}, "step size");
    s.Int("ppo.epochs", 4, Range{1.0, 100.0}, "epochs");
    s.Bool("ppo.normalize", true, "normalise advantages");
    s.FloatList("shaping.xi", {0.25, 0.15}, Range{0.0, 1.0}, "xi values");
    s.Levels("env.train_levels", LevelSet{{0, 1, 2}, true}, "training levels");
    s.Int("env.size", 8, Range{5.0, 16.0}, "grid size");
    s.IntList("model.channels", {16, 32}, Range{1.0, 64.0}, "channels");
    return s;
  }();
  return schema;
}

Config Load(const std::filesystem::path& file, const std::vector<std::string>& sets = {}) {
  auto raw = LoadConfigFile(file, TestSchema());
  for (const auto& s : sets) ApplySet(raw, s, TestSchema());
  return Config::Resolve(raw, TestSchema());
}

std::string ErrorOf(const std::filesystem::path& file, const std::vector<std::string>& sets = {}) {
  try {
    Load(file, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError from " << file);
  return "";
}

}  // namespace

TEST_CASE("defaults fill every key the files do not set", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\n");
  const Config c = Load(dir / "a.yaml");
  CHECK(c.Str("method") == "ppo");
  CHECK(c.Int("seed") == 0);
  CHECK(c.Float("ppo.learning_rate") == 2.5e-4);
  CHECK(c.Bool("ppo.normalize"));
  CHECK(c.FloatList("shaping.xi") == std::vector<double>{0.25, 0.15});
  CHECK(c.Levels("env.train_levels").seeds == std::vector<uint64_t>{0, 1, 2});
  CHECK(c.IsSet("method"));
  CHECK_FALSE(c.IsSet("seed"));
}

TEST_CASE("extends layers configs: base first, then the including file, then --set", "[config]") {
  TempDir dir;
  WriteText(dir / "base/ppo.yaml",
            "method: ppo\nseed: 1\nppo:\n  epochs: 10\n  learning_rate: 1e-3\n");
  WriteText(dir / "base/env.yaml", "env:\n  size: 5\n");
  WriteText(dir / "exp.yaml",
            "extends: [base/ppo.yaml, base/env.yaml]\nseed: 2\nppo:\n  epochs: 3\n");
  const Config c = Load(dir / "exp.yaml", {"ppo.epochs=7", "shaping.xi=[0.5]"});
  CHECK(c.Str("method") == "ppo");              // from the base
  CHECK(c.Int("seed") == 2);                    // the including file wins
  CHECK(c.Float("ppo.learning_rate") == 1e-3);  // base value kept
  CHECK(c.Int("env.size") == 5);                // second base
  CHECK(c.Int("ppo.epochs") == 7);              // --set wins over every file
  CHECK(c.FloatList("shaping.xi") == std::vector<double>{0.5});
  CHECK(c.Where("seed").file == (dir / "exp.yaml").string());
  CHECK(c.Where("seed").line == 2);
  CHECK(c.Where("method").file == (dir / "base/ppo.yaml").string());
}

TEST_CASE("extends paths are relative to the including file, in nested folders", "[config]") {
  TempDir dir;
  WriteText(dir / "configs/base/root.yaml", "method: mira\n");
  WriteText(dir / "configs/base/mid.yaml", "extends: root.yaml\nseed: 5\n");
  WriteText(dir / "configs/exp.yaml", "extends: base/mid.yaml\n");
  const Config c = Load(dir / "configs/exp.yaml");
  CHECK(c.Str("method") == "mira");
  CHECK(c.Int("seed") == 5);
}

TEST_CASE("level seeds are read as count/start, a list or a range", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nenv:\n  train_levels: {count: 3, start: 10}\n");
  CHECK(Load(dir / "a.yaml").Levels("env.train_levels").seeds == std::vector<uint64_t>{10, 11, 12});
  CHECK(Load(dir / "a.yaml", {"env.train_levels=[4, 2, 9]"}).Levels("env.train_levels").seeds ==
        std::vector<uint64_t>{4, 2, 9});
  CHECK(Load(dir / "a.yaml", {"env.train_levels=5-7"}).Levels("env.train_levels").seeds ==
        std::vector<uint64_t>{5, 6, 7});
}

TEST_CASE("integers accept exact scientific notation and refuse fractions", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nseed: 1e2\n");
  CHECK(Load(dir / "a.yaml").Int("seed") == 100);
  WriteText(dir / "b.yaml", "method: ppo\nseed: 1.5\n");
  CHECK(ErrorOf(dir / "b.yaml") ==
        (dir / "b.yaml").string() +
            ":2:1: key 'seed': expected an integer in [0, 1000], got '1.5'");
}

TEST_CASE("the resolved YAML reads back to the same config and hash", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml",
            "method: mira\nname: \"odd: name\"\nppo:\n  learning_rate: 0.0003\n"
            "env:\n  train_levels: [3, 1]\nshaping:\n  xi: 0.2\n");
  const Config first = Load(dir / "a.yaml");
  WriteText(dir / "resolved.yaml", first.ToYaml());
  const Config second = Load(dir / "resolved.yaml");
  CHECK(second.ToYaml() == first.ToYaml());
  CHECK(second.Hash() == first.Hash());
  CHECK(second.Str("name") == "odd: name");
  CHECK(first.Hash().size() == 64);
  CHECK(first.ToYaml().find("ppo:\n  learning_rate: 0.0003\n  epochs: 4\n  normalize: true\n") !=
        std::string::npos);
}

TEST_CASE("the hash covers what differs from the defaults, not keys added later", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: mira\nppo:\n  epochs: 3\n");
  const Config a = Load(dir / "a.yaml");
  // Writing a default out changes nothing; changing a value does.
  WriteText(dir / "b.yaml", "method: mira\nppo:\n  epochs: 3\n  learning_rate: 0.00025\n");
  CHECK(Load(dir / "b.yaml").Hash() == a.Hash());
  CHECK(Load(dir / "a.yaml", {"ppo.epochs=4"}).Hash() != a.Hash());
  CHECK(Load(dir / "a.yaml", {"seed=1"}).Hash() != a.Hash());
  // A newer schema with one more key (its default keeps the old behaviour) gives the same hash
  // for the same file, so runs written before the key existed still load their checkpoints.
  Schema wider = TestSchema();
  wider.Float("ppo.new_knob", 0.0, Range{0.0, 1.0}, "added later");
  const auto raw = LoadConfigFile(dir / "a.yaml", wider);
  const Config newer = Config::Resolve(raw, wider);
  CHECK(newer.Hash() == a.Hash());
  CHECK(newer.ToYaml() != a.ToYaml());
}

TEST_CASE("an unknown key names file, line, column and the closest valid key", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nppo:\n  learning_rat: 0.1\n");
  CHECK(ErrorOf(dir / "a.yaml") == (dir / "a.yaml").string() +
                                       ":3:3: unknown key 'ppo.learning_rat'; did you mean "
                                       "'ppo.learning_rate'?");
  // The right name in the wrong section is suggested too.
  WriteText(dir / "b.yaml", "method: ppo\nppo:\n  seed: 3\n");
  CHECK(ErrorOf(dir / "b.yaml") ==
        (dir / "b.yaml").string() + ":3:3: unknown key 'ppo.seed'; did you mean 'seed'?");
  // Nothing close: no suggestion.
  WriteText(dir / "c.yaml", "method: ppo\nzzzzzzzzzzzz: 1\n");
  CHECK(ErrorOf(dir / "c.yaml") == (dir / "c.yaml").string() + ":2:1: unknown key 'zzzzzzzzzzzz'");
}

TEST_CASE("a wrong type names file, line, key and what was expected", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nppo:\n  epochs: many\n");
  CHECK(ErrorOf(dir / "a.yaml") == (dir / "a.yaml").string() +
                                       ":3:3: key 'ppo.epochs': expected an integer in [1, 100], "
                                       "got 'many'");
  WriteText(dir / "b.yaml", "method: ppo\nppo:\n  normalize: maybe\n");
  CHECK(ErrorOf(dir / "b.yaml") == (dir / "b.yaml").string() +
                                       ":3:3: key 'ppo.normalize': expected true or false, got "
                                       "'maybe'");
  WriteText(dir / "c.yaml", "method: ppo\nseed: \"3\"\n");
  CHECK(ErrorOf(dir / "c.yaml") ==
        (dir / "c.yaml").string() +
            ":2:1: key 'seed': expected an integer in [0, 1000], got the "
            "string \"3\"");
  WriteText(dir / "d.yaml", "method: ppo\nppo: 3\n");
  CHECK(ErrorOf(dir / "d.yaml") ==
        (dir / "d.yaml").string() + ":2:1: key 'ppo': expected a section of keys (a map)");
  WriteText(dir / "e.yaml", "method: ppo\nshaping:\n  xi: [0.1, high]\n");
  CHECK(ErrorOf(dir / "e.yaml") == (dir / "e.yaml").string() +
                                       ":3:3: key 'shaping.xi': expected a list of numbers (each "
                                       "number in [0, 1]), got 'high'");
}

TEST_CASE("an out-of-range value names the range", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nppo:\n  learning_rate: 0\n");
  CHECK(ErrorOf(dir / "a.yaml") == (dir / "a.yaml").string() +
                                       ":3:3: key 'ppo.learning_rate': expected a number > 0, got "
                                       "'0'");
  WriteText(dir / "b.yaml", "method: ppo\nshaping:\n  xi: [0.5, 1.5]\n");
  CHECK_THAT(ErrorOf(dir / "b.yaml"),
             Catch::Contains("key 'shaping.xi'") && Catch::Contains("got '1.5'"));
}

TEST_CASE("an enum value outside its choices lists them and suggests one", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: mra\n");
  CHECK(ErrorOf(dir / "a.yaml") == (dir / "a.yaml").string() +
                                       ":1:1: key 'method': expected one of ppo, mira; got 'mra' "
                                       "(did you mean 'mira'?)");
}

TEST_CASE("a missing required key names the key and what it takes", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "seed: 1\n");
  CHECK(ErrorOf(dir / "a.yaml") == (dir / "a.yaml").string() +
                                       ": missing required key 'method' (one of ppo, mira: the "
                                       "method)");
}

TEST_CASE("a bad extends target names the including file and line", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nextends: base/nothere.yaml\n");
  CHECK_THAT(ErrorOf(dir / "a.yaml"),
             Catch::StartsWith((dir / "a.yaml").string() +
                               ":2:10: extends target cannot be read: cannot read " +
                               (dir / "base/nothere.yaml").string()));
  WriteText(dir / "b.yaml", "extends: {a: 1}\n");
  CHECK(ErrorOf(dir / "b.yaml") == (dir / "b.yaml").string() +
                                       ":1:1: key 'extends': expected a file path or a list of "
                                       "file paths");
}

TEST_CASE("a circular extends chain is refused with the chain", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "extends: b.yaml\nmethod: ppo\n");
  WriteText(dir / "b.yaml", "extends: a.yaml\n");
  const std::string a = (dir / "a.yaml").string();
  const std::string b = (dir / "b.yaml").string();
  CHECK(ErrorOf(dir / "a.yaml") ==
        b + ":1:10: circular extends: " + a + " -> " + b + " -> " + (dir / "a.yaml").string());
}

TEST_CASE("YAML syntax errors and duplicate keys name the position", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nppo:\n  epochs: [1, 2\n");
  CHECK_THAT(ErrorOf(dir / "a.yaml"), Catch::StartsWith((dir / "a.yaml").string() + ":") &&
                                          Catch::Contains("YAML syntax error"));
  WriteText(dir / "b.yaml", "method: ppo\nseed: 1\nseed: 2\n");
  CHECK(ErrorOf(dir / "b.yaml") == (dir / "b.yaml").string() + ":3:1: duplicate key 'seed'");
  WriteText(dir / "c.yaml", "- a\n- b\n");
  CHECK(ErrorOf(dir / "c.yaml") ==
        (dir / "c.yaml").string() + ":1:1: expected a map of keys at the top");
}

TEST_CASE("a missing config file is a config error naming it", "[config]") {
  TempDir dir;
  CHECK_THAT(ErrorOf(dir / "none.yaml"),
             Catch::StartsWith("config file: cannot read " + (dir / "none.yaml").string()));
}

TEST_CASE("errors from --set name the assignment", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\n");
  CHECK(ErrorOf(dir / "a.yaml", {"ppo.epoch=3"}) ==
        "--set ppo.epoch=3: unknown key 'ppo.epoch'; did you mean 'ppo.epochs'?");
  CHECK(ErrorOf(dir / "a.yaml", {"ppo.epochs=0"}) ==
        "--set ppo.epochs=0: key 'ppo.epochs': expected an integer in [1, 100], got '0'");
  CHECK(ErrorOf(dir / "a.yaml", {"ppo"}) == "--set ppo: expected key.path=value");
  CHECK(ErrorOf(dir / "a.yaml", {"ppo=1"}) ==
        "--set ppo=1: 'ppo' is a section; set one of its keys");
}

TEST_CASE("malformed level sets explain the accepted forms", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nenv:\n  train_levels: [1, 1]\n");
  CHECK(ErrorOf(dir / "a.yaml") ==
        (dir / "a.yaml").string() + ":3:3: key 'env.train_levels': seed 1 is listed twice");
  WriteText(dir / "b.yaml", "method: ppo\nenv:\n  train_levels: {start: 3}\n");
  CHECK(ErrorOf(dir / "b.yaml") == (dir / "b.yaml").string() +
                                       ":3:3: key 'env.train_levels': expected level seeds as "
                                       "{count: N, start: S}, a list of seeds, or a range \"A-B\" "
                                       "(count is missing), got a map");
  WriteText(dir / "c.yaml", "method: ppo\nenv:\n  train_levels: {count: 2, begin: 3}\n");
  CHECK(ErrorOf(dir / "c.yaml") == (dir / "c.yaml").string() +
                                       ":3:3: key 'env.train_levels': unknown field 'begin' "
                                       "(expected count and start)");
}

TEST_CASE("a level set beyond a million seeds or the largest seed is refused, not allocated",
          "[config]") {
  // Each of these once ran out of memory or overflowed int64_t (found writing the fuzz targets).
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\n");
  for (const char* set :
       {"env.train_levels={count: 1000000000000, start: 0}", "env.train_levels=0-99999999999"}) {
    INFO(set);
    CHECK_THAT(ErrorOf(dir / "a.yaml", {set}), Catch::Contains("at most 1000000"));
  }
  CHECK_THAT(ErrorOf(dir / "a.yaml", {"env.train_levels={count: 2, start: 9223372036854775807}"}),
             Catch::Contains("beyond the largest seed"));
  // Up to the limits, both forms still work, also at the largest seed.
  const Config c =
      Load(dir / "a.yaml", {"env.train_levels=9223372036854775806-9223372036854775807"});
  CHECK(c.Levels("env.train_levels").seeds ==
        std::vector<uint64_t>{9223372036854775806u, 9223372036854775807u});
  CHECK(Load(dir / "a.yaml", {"env.train_levels={count: 1000000, start: 5}"})
            .Levels("env.train_levels")
            .seeds.size() == 1000000);
}

TEST_CASE("the schema description lists every key with type, default and range", "[config]") {
  const std::string text = TestSchema().Describe();
  CHECK_THAT(text, Catch::Contains("ppo.learning_rate") && Catch::Contains("float") &&
                       Catch::Contains("0.00025") && Catch::Contains("> 0") &&
                       Catch::Contains("step size"));
  CHECK_THAT(text, Catch::Contains("method") && Catch::Contains("(required)") &&
                       Catch::Contains("ppo|mira"));
  for (const auto& key : TestSchema().Keys()) CHECK_THAT(text, Catch::Contains(key.key));
}

TEST_CASE("edit distance counts insertions, deletions and substitutions", "[config]") {
  CHECK(mira::core::EditDistance("", "") == 0);
  CHECK(mira::core::EditDistance("abc", "abc") == 0);
  CHECK(mira::core::EditDistance("kitten", "sitting") == 3);
  CHECK(mira::core::EditDistance("env.size", "env.sise") == 1);
  CHECK(mira::core::EditDistance("", "abc") == 3);
}

TEST_CASE("integer lists take a list or one value and check every element", "[config]") {
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nmodel:\n  channels: [8, 4, 2]\n");
  CHECK(Load(dir / "a.yaml").IntList("model.channels") == std::vector<int64_t>{8, 4, 2});
  CHECK(Load(dir / "a.yaml", {"model.channels=5"}).IntList("model.channels") ==
        std::vector<int64_t>{5});
  WriteText(dir / "b.yaml", "method: ppo\n");
  CHECK(Load(dir / "b.yaml").IntList("model.channels") == std::vector<int64_t>{16, 32});
  WriteText(dir / "c.yaml", "method: ppo\nmodel:\n  channels: [8, 100]\n");
  CHECK(ErrorOf(dir / "c.yaml") == (dir / "c.yaml").string() +
                                       ":3:3: key 'model.channels': expected a list of integers "
                                       "(each integer in [1, 64]), got '100'");
}

TEST_CASE("a key's former name is read as the key, with a deprecation note where it was set",
          "[config]") {
  Schema s = TestSchema();
  s.Alias("env.grid", "env.size");
  TempDir dir;
  WriteText(dir / "a.yaml", "method: ppo\nenv:\n  grid: 6\n");
  auto raw = LoadConfigFile(dir / "a.yaml", s);
  REQUIRE(raw.deprecations.size() == 1);
  CHECK(raw.deprecations[0] == (dir / "a.yaml").string() +
                                   ":3:3: 'env.grid' is deprecated, read as 'env.size' (its name "
                                   "now)");
  CHECK(Config::Resolve(raw, s).Int("env.size") == 6);
  ApplySet(raw, "env.grid=7", s);
  REQUIRE(raw.deprecations.size() == 2);
  CHECK_THAT(raw.deprecations[1], Catch::StartsWith("--set env.grid=7: 'env.grid' is deprecated"));
  const Config c = Config::Resolve(raw, s);
  CHECK(c.Int("env.size") == 7);
  CHECK(c.Where("env.size").file == "--set env.grid=7");
  // The resolved config names the key as it is now; a schema without the alias refuses it.
  CHECK_THAT(c.ToYaml(), Catch::Contains("  size: 7\n") && !Catch::Contains("grid"));
  CHECK_THROWS_AS(LoadConfigFile(dir / "a.yaml", TestSchema()), ConfigError);
}

TEST_CASE("a former name and the name now are one key: twice in a file, layered across files",
          "[config]") {
  Schema s = TestSchema();
  s.Alias("env.grid", "env.size");
  TempDir dir;
  WriteText(dir / "both.yaml", "method: ppo\nenv:\n  size: 6\n  grid: 7\n");
  try {
    LoadConfigFile(dir / "both.yaml", s);
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("both.yaml:4:3: 'env.grid' and 'env.size' are one key"));
  }
  // In layers the later one wins, whichever name each uses.
  WriteText(dir / "base.yaml", "method: ppo\nenv:\n  grid: 6\n");
  WriteText(dir / "top.yaml", "extends: base.yaml\nenv:\n  size: 9\n");
  CHECK(Config::Resolve(LoadConfigFile(dir / "top.yaml", s), s).Int("env.size") == 9);
  WriteText(dir / "base2.yaml", "method: ppo\nenv:\n  size: 6\n");
  WriteText(dir / "top2.yaml", "extends: base2.yaml\nenv:\n  grid: 9\n");
  CHECK(Config::Resolve(LoadConfigFile(dir / "top2.yaml", s), s).Int("env.size") == 9);
}

TEST_CASE("a renamed key hashed under its former name keeps the hash runs were made with",
          "[config]") {
  Schema before;
  before.Int("seed", 0, Range{0.0, 1000.0}, "run seed");
  before.Int("env.grid", 8, Range{5.0, 16.0}, "grid size");
  Schema after;
  after.Int("seed", 0, Range{0.0, 1000.0}, "run seed");
  after.Int("env.size", 8, Range{5.0, 16.0}, "grid size");
  after.Alias("env.grid", "env.size");
  TempDir dir;
  WriteText(dir / "a.yaml", "seed: 3\nenv:\n  grid: 6\n");
  const Config old_config = Config::Resolve(LoadConfigFile(dir / "a.yaml", before), before);
  Config renamed = Config::Resolve(LoadConfigFile(dir / "a.yaml", after), after);
  CHECK(renamed.Hash() != old_config.Hash());
  renamed.HashAs("env.size", "env.grid");
  CHECK(renamed.Hash() == old_config.Hash());
}
