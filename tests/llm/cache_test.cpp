// The response cache: keys are stable and cover every field of a request, entries round-trip,
// the modes do what they say, corrupt or mismatched entries are misses (never errors), and
// several processes writing one folder leave only whole entries behind.
#include "mira/llm/cache.h"

#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "support/process.h"

namespace mira::llm {
namespace {

namespace fs = std::filesystem;
using mira::test::ReadText;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

ChatRequest Request(const std::string& prompt = "Solve the level.") {
  ChatRequest r;
  r.model = "gpt-test";
  r.messages = {{"system", "You are a planner."}, {"user", prompt}};
  r.temperature = 0.7;
  r.max_tokens = 512;
  r.logprobs = true;
  return r;
}

const std::string kTemplateHash(64, 'a');

// An entry for `request` answering `text`.
CacheEntry Entry(const ChatRequest& request, const std::string& text, int sample = 0) {
  CacheEntry e;
  e.request_json = CanonicalRequest("fake:model", request, kTemplateHash, sample);
  e.key = CacheKey(e.request_json);
  e.choice.text = text;
  e.choice.tokens = {"{", "\"forward\"", "}"};
  e.choice.logprobs = {-0.001, -0.123456789012345, -0.0};
  e.choice.finish_reason = "stop";
  e.served_model = "fake:model-2024";
  e.latency_ms = 12.5;
  e.prompt_tokens = 100;
  e.completion_tokens = 3;
  e.created = "2024-01-02T03:04:05Z";
  return e;
}

// Every regular file under `dir` but the cache folder's marker.
std::vector<fs::path> Files(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().filename() != kCacheMarker) out.push_back(e.path());
  }
  return out;
}

TEST_CASE("CanonicalRequest and CacheKey are stable and cover every field", "[llm][cache]") {
  const ChatRequest base = Request();
  const std::string canonical = CanonicalRequest("fake:model", base, kTemplateHash, 0);
  const std::string key = CacheKey(canonical);
  CHECK(key.size() == 64);
  CHECK(key.find_first_not_of("0123456789abcdef") == std::string::npos);
  // Stable: the same request gives the same text and key, and the text is JSON.
  CHECK(CanonicalRequest("fake:model", Request(), kTemplateHash, 0) == canonical);
  CHECK(CacheKey(canonical) == key);
  REQUIRE(json::accept(canonical));
  CHECK(json::parse(canonical).dump() == canonical);  // sorted keys: dumping again is the same

  // Sensitive to each field.
  std::set<std::string> keys = {key};
  const auto add = [&](const std::string& what, const std::string& k) {
    INFO(what);
    CHECK(keys.insert(k).second);
  };
  add("provider", CacheKey(CanonicalRequest("other:model", base, kTemplateHash, 0)));
  ChatRequest r = base;
  r.model = "gpt-test-2";
  add("model", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.messages[1].content += " ";
  add("message content", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.messages[0].role = "user";
  add("message role", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.messages.pop_back();
  add("message count", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  std::swap(r.messages[0], r.messages[1]);
  add("message order", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.temperature = 0.70001;
  add("temperature", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.temperature = 0.0;
  add("temperature 0", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.max_tokens = 513;
  add("max_tokens", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  r = base;
  r.logprobs = false;
  add("logprobs", CacheKey(CanonicalRequest("fake:model", r, kTemplateHash, 0)));
  add("template hash", CacheKey(CanonicalRequest("fake:model", base, std::string(64, 'b'), 0)));
  add("sample 1", CacheKey(CanonicalRequest("fake:model", base, kTemplateHash, 1)));
  add("sample 2", CacheKey(CanonicalRequest("fake:model", base, kTemplateHash, 2)));
  // Text that could collide if fields were simply concatenated does not.
  ChatRequest split = base;
  split.messages = {{"user", "ab"}, {"user", "c"}};
  ChatRequest joined = base;
  joined.messages = {{"user", "a"}, {"user", "bc"}};
  CHECK(CanonicalRequest("p", split, kTemplateHash, 0) !=
        CanonicalRequest("p", joined, kTemplateHash, 0));
}

TEST_CASE("Put and Get round-trip an entry, tokens and log-probabilities included",
          "[llm][cache]") {
  TempDir dir;
  const ResponseCache cache(dir / "cache", CacheMode::kReadWrite);
  CHECK(cache.Mode() == CacheMode::kReadWrite);
  CHECK(cache.Dir() == dir / "cache");
  const CacheEntry e = Entry(Request(), "{\"type\": \"plan\", \"actions\": [\"forward\"]}\n\u00e9");
  CHECK_FALSE(cache.Get(e.key).has_value());
  cache.Put(e);
  const fs::path where = cache.PathOf(e.key);
  CHECK(where == dir / "cache" / e.key.substr(0, 2) / (e.key + ".json"));
  CHECK(fs::is_regular_file(where));
  const auto got = cache.Get(e.key);
  REQUIRE(got);
  CHECK(got->key == e.key);
  CHECK(got->request_json == e.request_json);
  CHECK(got->choice.text == e.choice.text);
  CHECK(got->choice.tokens == e.choice.tokens);
  CHECK(got->choice.logprobs == e.choice.logprobs);  // exact: doubles round-trip
  CHECK(got->choice.finish_reason == "stop");
  CHECK(got->served_model == e.served_model);
  CHECK(got->latency_ms == e.latency_ms);
  CHECK(got->prompt_tokens == 100);
  CHECK(got->completion_tokens == 3);
  CHECK(got->created == e.created);
  // Without log-probabilities, and with the creation time filled in.
  CacheEntry plain = Entry(Request("another"), "text");
  plain.choice.tokens.clear();
  plain.choice.logprobs.clear();
  plain.created.clear();
  cache.Put(plain);
  const auto got_plain = cache.Get(plain.key);
  REQUIRE(got_plain);
  CHECK(got_plain->choice.tokens.empty());
  CHECK(got_plain->choice.logprobs.empty());
  CHECK(got_plain->created.size() == 20);  // 2024-01-02T03:04:05Z
  CHECK(got_plain->created.back() == 'Z');
  // A second Put of the same key keeps the first entry and does not fail.
  CacheEntry again = e;
  again.choice.text = "a different answer";
  cache.Put(again);
  CHECK(cache.Get(e.key)->choice.text == e.choice.text);
  // Only entries and their folders: no temporary files left.
  for (const fs::path& f : Files(dir / "cache")) {
    INFO(f);
    CHECK(f.extension() == ".json");
    CHECK(f.filename().string().rfind(".tmp", 0) != 0);
  }
  CHECK(Files(dir / "cache").size() == 2);
}

TEST_CASE("a read-only cache reads but never writes", "[llm][cache]") {
  TempDir dir;
  const CacheEntry stored = Entry(Request(), "stored");
  ResponseCache(dir / "cache", CacheMode::kReadWrite).Put(stored);
  const ResponseCache ro(dir / "cache", CacheMode::kReadOnly);
  CHECK(ro.Mode() == CacheMode::kReadOnly);
  REQUIRE(ro.Get(stored.key));
  CHECK(ro.Get(stored.key)->choice.text == "stored");
  const CacheEntry fresh = Entry(Request("new prompt"), "fresh");
  ro.Put(fresh);
  CHECK_FALSE(fs::exists(ro.PathOf(fresh.key)));
  CHECK_FALSE(ro.Get(fresh.key).has_value());
  CHECK(Files(dir / "cache").size() == 1);
  // A read-only cache of a folder that does not exist creates nothing.
  const ResponseCache none(dir / "absent", CacheMode::kReadOnly);
  none.Put(fresh);
  CHECK_FALSE(none.Get(fresh.key).has_value());
  CHECK_FALSE(fs::exists(dir / "absent"));
}

TEST_CASE("a cache that is off never reads and never writes", "[llm][cache]") {
  TempDir dir;
  const CacheEntry stored = Entry(Request(), "stored");
  ResponseCache(dir / "cache", CacheMode::kReadWrite).Put(stored);
  const ResponseCache off(dir / "cache", CacheMode::kOff);
  CHECK_FALSE(off.Get(stored.key).has_value());
  const CacheEntry fresh = Entry(Request("new"), "fresh");
  off.Put(fresh);
  CHECK_FALSE(fs::exists(off.PathOf(fresh.key)));
  const ResponseCache off_elsewhere(dir / "other", CacheMode::kOff);
  off_elsewhere.Put(fresh);
  CHECK_FALSE(fs::exists(dir / "other"));
}

TEST_CASE("a truncated or corrupt entry file is a miss, not an error", "[llm][cache]") {
  TempDir dir;
  const ResponseCache cache(dir / "cache", CacheMode::kReadWrite);
  const CacheEntry e = Entry(Request(), "the answer");
  cache.Put(e);
  const fs::path where = cache.PathOf(e.key);
  const std::string whole = ReadText(where);
  REQUIRE(cache.Get(e.key));
  for (size_t cut : {size_t{0}, size_t{1}, whole.size() / 3, whole.size() / 2, whole.size() - 3}) {
    INFO("cut at " << cut);
    fs::remove(where);
    WriteText(where, whole.substr(0, cut));
    std::optional<CacheEntry> got;
    REQUIRE_NOTHROW(got = cache.Get(e.key));
    CHECK_FALSE(got);
    std::string why;
    CHECK_FALSE(ParseCacheEntry(whole.substr(0, cut), &why));
    CHECK_FALSE(why.empty());
  }
  // Other kinds of damage.
  json doc = json::parse(whole);
  const auto corrupt = [&](const std::string& what, const std::string& text) {
    INFO(what);
    fs::remove(where);
    WriteText(where, text);
    std::optional<CacheEntry> got;
    REQUIRE_NOTHROW(got = cache.Get(e.key));
    CHECK_FALSE(got);
    std::string why;
    CHECK_FALSE(ParseCacheEntry(text, &why));
    CHECK_FALSE(why.empty());
  };
  corrupt("not JSON", "garbage \x01 {");
  corrupt("an array", "[1, 2]");
  // nlohmann reports this as out_of_range, not parse_error: it escaped (found fuzzing graphs).
  corrupt("a number no double holds", R"({"format": "mira-llm-cache-v1", "latency_ms": 5e5555})");
  json d = doc;
  d["format"] = "something-else";
  corrupt("wrong format", d.dump());
  d = doc;
  d.erase("choice");
  corrupt("no choice", d.dump());
  d = doc;
  d["choice"]["text"] = 5;
  corrupt("text not a string", d.dump());
  d = doc;
  d["choice"]["logprobs"] = {-0.1};
  corrupt("tokens and logprobs of different lengths", d.dump());
  d = doc;
  d["choice"]["tokens"] = "abc";
  corrupt("tokens not a list", d.dump());
  d = doc;
  d.erase("key");
  corrupt("no key", d.dump());
  // Token counts no integer can hold (reading them was undefined behaviour).
  for (const double count : {1e300, -1e300}) {
    d = doc;
    d["prompt_tokens"] = count;
    corrupt("prompt_tokens " + std::to_string(count), d.dump());
  }
  d = doc;
  d["completion_tokens"] = "many";
  corrupt("completion_tokens a string", d.dump());
  // A directory where the entry should be.
  fs::remove(where);
  fs::create_directories(where);
  std::optional<CacheEntry> got;
  REQUIRE_NOTHROW(got = cache.Get(e.key));
  CHECK_FALSE(got);
}

TEST_CASE(
    "an entry whose content was edited fails its checksum, one without a checksum is unchecked",
    "[llm][cache]") {
  TempDir dir;
  const ResponseCache cache(dir / "cache", CacheMode::kReadWrite);
  CHECK(fs::exists(dir / "cache" / kCacheMarker));  // the folder says what it is
  CHECK(IsCacheFolder(dir / "cache"));
  const CacheEntry e = Entry(Request(), "{\"plan\": [\"pick up the key\"]}");
  cache.Put(e);
  const fs::path where = cache.PathOf(e.key);
  const json doc = json::parse(ReadText(where));
  REQUIRE(doc.at("checksum").get<std::string>().rfind("sha256:", 0) == 0);
  const auto fresh = cache.Get(e.key);
  REQUIRE(fresh);  // a fresh cache reads back
  CHECK(fresh->checked);
  // The answer edited by hand (its key still matches its request).
  json edited = doc;
  edited["choice"]["text"] = "{\"plan\": [\"open the door\"]}";
  std::string why;
  CHECK_FALSE(ParseCacheEntry(edited.dump(1), &why));
  CHECK_THAT(why, Catch::Contains("checksum does not match its content"));
  fs::remove(where);
  WriteText(where, edited.dump(1));
  CHECK_FALSE(cache.Get(e.key));  // a miss, never the edited answer
  json counts = doc;
  counts["completion_tokens"] = 4;
  CHECK_FALSE(ParseCacheEntry(counts.dump(), &why));
  // An entry of an older build, without a checksum: read as it is, marked unchecked.
  json old = doc;
  old.erase("checksum");
  fs::remove(where);
  WriteText(where, old.dump(1));
  const auto unchecked = cache.Get(e.key);
  REQUIRE(unchecked);
  CHECK_FALSE(unchecked->checked);
  CHECK(unchecked->choice.text == e.choice.text);
  // Stored again (e.g. by cache import), it gets its checksum.
  const auto again = ParseCacheEntry(CacheEntryToJson(*unchecked), &why);
  REQUIRE(again);
  CHECK(again->checked);
}

TEST_CASE("a folder is a cache folder by its marker or its entries", "[llm][cache]") {
  TempDir dir;
  CHECK_FALSE(IsCacheFolder(dir / "absent"));
  WriteText(dir / "home/notes.json", "{}");
  WriteText(dir / "home/ab/notes.json", "{}");
  CHECK_FALSE(IsCacheFolder(dir / "home"));
  // A cache written before the marker existed: known by an entry file's name.
  const std::string key(64, 'c');
  WriteText(dir / "old" / "cc" / (key + ".json"), "{}");
  CHECK(IsCacheFolder(dir / "old"));
  // An opened cache is marked even before it holds an entry; a read-only one writes nothing.
  const ResponseCache ro(dir / "ro", CacheMode::kReadOnly);
  CHECK_FALSE(fs::exists(dir / "ro"));
  const ResponseCache rw(dir / "rw", CacheMode::kReadWrite);
  CHECK(IsCacheFolder(dir / "rw"));
}

TEST_CASE("an entry whose key does not match its request, or its file name, is a miss",
          "[llm][cache]") {
  TempDir dir;
  const ResponseCache cache(dir / "cache", CacheMode::kReadWrite);
  const CacheEntry e = Entry(Request(), "honest");
  cache.Put(e);
  const fs::path where = cache.PathOf(e.key);
  json doc = json::parse(ReadText(where));
  // The request edited after the fact: the key no longer hashes it. (The checksum catches any
  // edit first; without one, as in entries written before checksums, the key still does.)
  doc["request"]["model"] = "tampered";
  doc.erase("checksum");
  std::string why;
  CHECK_FALSE(ParseCacheEntry(doc.dump(), &why));
  CHECK_THAT(why, Catch::Contains("key"));
  fs::remove(where);
  WriteText(where, doc.dump());
  CHECK_FALSE(cache.Get(e.key).has_value());
  // A whole, valid entry of another key stored under this key's name.
  const CacheEntry other = Entry(Request("other"), "other answer");
  REQUIRE(ParseCacheEntry(CacheEntryToJson(other), &why));
  fs::remove(where);
  WriteText(where, CacheEntryToJson(other));
  CHECK_FALSE(cache.Get(e.key).has_value());
  // CacheEntryToJson / ParseCacheEntry round-trip directly.
  const auto parsed = ParseCacheEntry(CacheEntryToJson(e), &why);
  REQUIRE(parsed);
  CHECK(parsed->key == e.key);
  CHECK(parsed->choice.text == "honest");
}

// Puts `count` entries: keys shared by every writer (prompt "shared <i>") and its own ("mine
// <writer> <i>").
void WriteEntries(const fs::path& dir, int writer, int count) {
  const ResponseCache cache(dir, CacheMode::kReadWrite);
  for (int i = 0; i < count; ++i) {
    cache.Put(Entry(Request("shared " + std::to_string(i)),
                    "shared answer from " + std::to_string(writer)));
    cache.Put(
        Entry(Request("mine " + std::to_string(writer) + " " + std::to_string(i)), "own answer"));
  }
}

// Checks that `dir` holds exactly `expected` whole entries, each under its own key.
void CheckWholeEntries(const fs::path& dir, size_t expected) {
  const std::vector<fs::path> files = Files(dir);
  CHECK(files.size() == expected);
  for (const fs::path& f : files) {
    INFO(f);
    CHECK(f.filename().string().find(".tmp") == std::string::npos);
    REQUIRE(f.extension() == ".json");
    std::string why;
    const auto entry = ParseCacheEntry(ReadText(f), &why);
    INFO(why);
    REQUIRE(entry);
    CHECK(f.stem().string() == entry->key);
    CHECK(f.parent_path().filename().string() == entry->key.substr(0, 2));
  }
}

TEST_CASE("several processes writing one cache folder leave only whole entries", "[llm][cache]") {
  TempDir dir;
  const fs::path cache_dir = dir / "cache";
  constexpr int kWriters = 4, kCount = 12;
  std::vector<pid_t> children;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      // The child writes and leaves without running the parent's exit handlers.
      int status = 0;
      try {
        WriteEntries(cache_dir, w, kCount);
      } catch (...) {
        status = 1;
      }
      ::_exit(status);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
  }
  CheckWholeEntries(cache_dir, kCount + kWriters * kCount);
  // A shared key holds one writer's whole answer.
  const ResponseCache cache(cache_dir, CacheMode::kReadOnly);
  const auto shared = cache.Get(Entry(Request("shared 0"), "").key);
  REQUIRE(shared);
  CHECK_THAT(shared->choice.text, Catch::StartsWith("shared answer from "));
}

TEST_CASE("several threads writing one cache folder leave only whole entries", "[llm][cache]") {
  TempDir dir;
  const fs::path cache_dir = dir / "cache";
  constexpr int kWriters = 4, kCount = 10;
  std::vector<std::thread> threads;
  for (int w = 0; w < kWriters; ++w) {
    threads.emplace_back([&cache_dir, w] { WriteEntries(cache_dir, w, kCount); });
  }
  for (std::thread& t : threads) t.join();
  CheckWholeEntries(cache_dir, kCount + kWriters * kCount);
}

}  // namespace
}  // namespace mira::llm
