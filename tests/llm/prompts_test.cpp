// Prompt templates: the compiled-in files parse and carry the placeholders their kind needs,
// rendering fills every placeholder exactly once and refuses missing or unknown values, the hash
// follows the text, and every env has its offline and online template.
#include "mira/llm/prompts.h"

#include <catch2/catch.hpp>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "mira/env/env.h"
#include "support/process.h"

namespace mira::llm {
namespace {

using mira::test::TempDir;
using mira::test::WriteText;

// "offline", "online", "plan" or "teach" from a file name "<env>.<kind>[.<variant>].v<N>.txt"
// (a variant such as "simple" is another wording of the same kind); "" when the name has none.
std::string KindOf(const std::string& name) {
  const size_t env_end = name.find('.');
  if (env_end == std::string::npos) return "";
  const size_t kind_end = name.find('.', env_end + 1);
  if (kind_end == std::string::npos) return "";
  const std::string kind = name.substr(env_end + 1, kind_end - env_end - 1);
  for (const char* known : {"offline", "online", "plan", "teach"}) {
    if (kind == known) return kind;
  }
  return "";
}

bool Has(const PromptTemplate& t, const std::string& placeholder) {
  for (const std::string& p : t.placeholders) {
    if (p == placeholder) return true;
  }
  return false;
}

TEST_CASE("every embedded prompt parses and has the placeholder its kind needs", "[llm][prompts]") {
  const auto& prompts = EmbeddedPrompts();
  REQUIRE(prompts.size() >= 2 * env::ListEnvs().size());
  std::set<std::string> names;
  for (const EmbeddedPrompt& p : prompts) {
    INFO(p.name);
    REQUIRE(p.name != nullptr);
    REQUIRE(p.text != nullptr);
    CHECK(names.insert(p.name).second);  // no file twice
    const std::string kind = KindOf(p.name);
    REQUIRE_FALSE(kind.empty());
    PromptTemplate t;
    REQUIRE_NOTHROW(t = MakeTemplate(p.name, p.text));
    CHECK(t.name == p.name);
    CHECK(t.text == p.text);
    CHECK(t.hash.size() == 64);
    CHECK(t.hash.find_first_not_of("0123456789abcdef") == std::string::npos);
    // What each kind is told: the level (offline, plan: with the verifier's feedback), the
    // agent's views (online) or what it has seen and holds (teach).
    const std::map<std::string, std::vector<std::string>> needs = {{"offline", {"level"}},
                                                                   {"online", {"views"}},
                                                                   {"plan", {"level", "feedback"}},
                                                                   {"teach", {"observation"}}};
    CHECK(t.placeholders == needs.at(kind));
    // Rendering with a value for every placeholder leaves no placeholder behind.
    std::map<std::string, std::string> values;
    for (const std::string& name : t.placeholders) values[name] = "<<" + name + " value>>";
    std::string text;
    REQUIRE_NOTHROW(text = Render(t, values));
    CHECK(text.find("{{") == std::string::npos);
    for (const std::string& name : t.placeholders) {
      CHECK(text.find("<<" + name + " value>>") != std::string::npos);
    }
    // The prompts ask for JSON (the answer parsers need it).
    CHECK(text.find("JSON") != std::string::npos);
  }
}

TEST_CASE("BuiltinTemplate has an offline and an online prompt for every env", "[llm][prompts]") {
  for (const env::EnvDescription& e : env::ListEnvs()) {
    for (const char* kind : {"offline", "online"}) {
      INFO(e.name << " " << kind);
      PromptTemplate t;
      REQUIRE_NOTHROW(t = BuiltinTemplate(e.name, kind));
      CHECK(t.name == e.name + "." + kind + ".v1.txt");
      CHECK(Has(t, std::string(kind) == "offline" ? "level" : "views"));
      CHECK_FALSE(t.hash.empty());
    }
  }
  CHECK_THROWS_AS(BuiltinTemplate("no_such_env", "offline"), core::ConfigError);
  CHECK_THROWS_AS(BuiltinTemplate("doorkey", "sideways"), core::ConfigError);
  CHECK_THROWS_WITH(BuiltinTemplate("no_such_env", "online"),
                    Catch::Contains("no_such_env") && Catch::Contains("online"));
}

TEST_CASE("the offline and online templates of one env differ and so do their hashes",
          "[llm][prompts]") {
  std::set<std::string> hashes;
  for (const env::EnvDescription& e : env::ListEnvs()) {
    hashes.insert(BuiltinTemplate(e.name, "offline").hash);
    hashes.insert(BuiltinTemplate(e.name, "online").hash);
  }
  CHECK(hashes.size() == 2 * env::ListEnvs().size());
}

TEST_CASE("MakeTemplate lists placeholders once in order of first use", "[llm][prompts]") {
  const PromptTemplate t = MakeTemplate("t.txt", "{{b}} and {{a_1}}, again {{b}}; {single} brace");
  REQUIRE(t.placeholders == std::vector<std::string>{"b", "a_1"});
  CHECK(Render(t, {{"a_1", "A"}, {"b", "B"}}) == "B and A, again B; {single} brace");
  // No placeholders at all renders to the text itself.
  const PromptTemplate plain = MakeTemplate("plain.txt", "just {text} with } and {");
  CHECK(plain.placeholders.empty());
  CHECK(Render(plain, {}) == "just {text} with } and {");
}

TEST_CASE("MakeTemplate refuses unclosed and badly named placeholders naming the template",
          "[llm][prompts]") {
  CHECK_THROWS_AS(MakeTemplate("open.txt", "hello {{level"), core::RuntimeError);
  CHECK_THROWS_WITH(MakeTemplate("open.txt", "hello {{level"), Catch::Contains("open.txt"));
  CHECK_THROWS_WITH(MakeTemplate("upper.txt", "{{Level}}"),
                    Catch::Contains("upper.txt") && Catch::Contains("Level"));
  CHECK_THROWS_AS(MakeTemplate("empty.txt", "{{}}"), core::RuntimeError);
  CHECK_THROWS_AS(MakeTemplate("space.txt", "{{ level }}"), core::RuntimeError);
  CHECK_THROWS_AS(MakeTemplate("dash.txt", "{{le-vel}}"), core::RuntimeError);
}

TEST_CASE("Render errors for a missing value and for a value of no placeholder", "[llm][prompts]") {
  const PromptTemplate t = MakeTemplate("doorkey.offline.test.txt", "Level:\n{{level}}\nEnd.");
  CHECK(Render(t, {{"level", "a 5x5 grid"}}) == "Level:\na 5x5 grid\nEnd.");
  CHECK_THROWS_AS(Render(t, {}), core::RuntimeError);
  CHECK_THROWS_WITH(Render(t, {}),
                    Catch::Contains("doorkey.offline.test.txt") && Catch::Contains("level"));
  CHECK_THROWS_AS(Render(t, {{"level", "x"}, {"views", "y"}}), core::RuntimeError);
  CHECK_THROWS_WITH(Render(t, {{"level", "x"}, {"views", "y"}}),
                    Catch::Contains("doorkey.offline.test.txt") && Catch::Contains("views"));
  CHECK_THROWS_WITH(Render(t, {{"levels", "x"}}), Catch::Contains("levels"));
}

TEST_CASE("Render does not expand placeholders inside the values it inserts", "[llm][prompts]") {
  // A level description (or an LLM-facing view) that happens to hold "{{...}}" stays as it is.
  const PromptTemplate t = MakeTemplate("t.txt", "A {{level}} B {{views}} C");
  CHECK(Render(t, {{"level", "{{views}}"}, {"views", "{{level}} {{"}}) ==
        "A {{views}} B {{level}} {{ C");
}

TEST_CASE("a template's hash follows its text, not its name", "[llm][prompts]") {
  const PromptTemplate a = MakeTemplate("a.txt", "Describe {{level}}.");
  const PromptTemplate same = MakeTemplate("other-name.txt", "Describe {{level}}.");
  const PromptTemplate changed = MakeTemplate("a.txt", "Describe {{level}}!");
  const PromptTemplate space = MakeTemplate("a.txt", "Describe {{level}}. ");
  CHECK(a.hash == same.hash);
  CHECK(a.hash != changed.hash);
  CHECK(a.hash != space.hash);
  CHECK(changed.hash != space.hash);
  // SHA-256 of the empty string.
  CHECK(MakeTemplate("e.txt", "").hash ==
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST_CASE("LoadTemplate finds compiled-in names and reads other files", "[llm][prompts]") {
  const PromptTemplate builtin = LoadTemplate("doorkey.offline.v1.txt");
  CHECK(builtin.hash == BuiltinTemplate("doorkey", "offline").hash);
  TempDir dir;
  WriteText(dir / "mine.offline.txt", "My prompt: {{level}}\n");
  const PromptTemplate mine = LoadTemplate(dir / "mine.offline.txt");
  CHECK(mine.text == "My prompt: {{level}}\n");
  CHECK(mine.placeholders == std::vector<std::string>{"level"});
  CHECK(mine.name == (dir / "mine.offline.txt").string());
  CHECK_THROWS_AS(LoadTemplate(dir / "missing.txt"), core::RuntimeError);
  WriteText(dir / "broken.txt", "{{level");
  CHECK_THROWS_WITH(LoadTemplate(dir / "broken.txt"), Catch::Contains("broken.txt"));
}

}  // namespace
}  // namespace mira::llm
