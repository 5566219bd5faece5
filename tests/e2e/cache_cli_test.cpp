// mira cache verify through the real binary: an entry whose content was edited is corrupt, an
// entry older than checksums is counted as unchecked, and a folder that is not a cache is refused.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "mira/llm/cache.h"
#include "support/process.h"

namespace fs = std::filesystem;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// Stores an answer to `prompt` in the cache at `dir`; returns the entry's file.
fs::path Store(const fs::path& dir, const std::string& prompt, const std::string& answer) {
  const mira::llm::ResponseCache cache(dir, mira::llm::CacheMode::kReadWrite);
  mira::llm::ChatRequest request;
  request.model = "sim";
  request.messages = {{"user", prompt}};
  mira::llm::CacheEntry e;
  e.request_json = mira::llm::CanonicalRequest("sim:test", request, std::string(64, 'a'), 0);
  e.key = mira::llm::CacheKey(e.request_json);
  e.choice.text = answer;
  e.choice.finish_reason = "stop";
  cache.Put(e);
  return cache.PathOf(e.key);
}

}  // namespace

TEST_CASE("cache verify finds an edited answer and counts entries without a checksum",
          "[e2e][cache]") {
  TempDir dir;
  const fs::path a = Store(dir / "cache", "plan level 1", "{\"plan\": [\"pick up the key\"]}");
  Store(dir / "cache", "plan level 2", "{\"plan\": [\"open the door\"]}");
  const auto good = RunMira({"cache", "verify", "cache"}, dir.path());
  CHECK(good.exit_code == 0);
  CHECK_THAT(good.out, Catch::Contains("cache: 2 good, 0 corrupt, 0 unchecked"));

  // The answer edited by hand: the key still matches the request, the checksum does not.
  json doc = json::parse(ReadText(a));
  doc["choice"]["text"] = "{\"plan\": [\"go to the goal\"]}";
  fs::remove(a);
  WriteText(a, doc.dump(1));
  const auto edited = RunMira({"cache", "verify", "cache"}, dir.path());
  CHECK(edited.exit_code == 1);
  CHECK_THAT(edited.out, Catch::Contains("corrupt: cache/") &&
                             Catch::Contains("its checksum does not match its content") &&
                             Catch::Contains("1 good, 1 corrupt"));

  // An entry of an older build (no checksum) passes on its key, counted apart.
  doc = json::parse(ReadText(a));
  doc.erase("checksum");
  doc["choice"]["text"] = "{\"plan\": [\"pick up the key\"]}";
  fs::remove(a);
  WriteText(a, doc.dump(1));
  const auto old = RunMira({"cache", "verify", "cache"}, dir.path());
  CHECK(old.exit_code == 0);
  CHECK_THAT(old.out, Catch::Contains("2 good, 0 corrupt, 1 unchecked"));
}

TEST_CASE("cache verbs refuse a folder that is not a cache and touch nothing in it",
          "[e2e][cache]") {
  TempDir dir;
  WriteText(dir / "home/notes.json", "{\"mine\": true}\n");
  WriteText(dir / "home/thesis.tex", "\\chapter{One}\n");
  for (const char* verb : {"verify", "stats", "gc"}) {
    INFO(verb);
    const auto r = RunMira({"cache", verb, "home"}, dir.path());
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains("home: not a mira LLM cache folder"));
    CHECK_THAT(r.out, !Catch::Contains("0 good"));
  }
  CHECK(ReadText(dir / "home/notes.json") == "{\"mine\": true}\n");
  fs::create_directories(dir / "empty");
  CHECK(RunMira({"cache", "verify", "empty"}, dir.path()).exit_code == 2);
  // A cache folder that training created holds its marker, entries or not.
  { const mira::llm::ResponseCache fresh(dir / "fresh", mira::llm::CacheMode::kReadWrite); }
  const auto fresh = RunMira({"cache", "verify", "fresh"}, dir.path());
  CHECK(fresh.exit_code == 0);
  CHECK_THAT(fresh.out, Catch::Contains("fresh: 0 good, 0 corrupt"));
}
