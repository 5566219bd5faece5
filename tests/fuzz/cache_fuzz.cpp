// LLM cache entry files: parsed directly and read back by ResponseCache::Get from a cache
// folder. A corrupt entry is a miss, never an exception. Because an entry's key is the SHA-256
// of its request, which a fuzzer cannot forge, each input is also tried with its key set to
// the one its request hashes to, so the fields after the key check are reached too.
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/core/json_depth.h"
#include "mira/llm/cache.h"

namespace {

using namespace mira;
using nlohmann::json;

void Require(bool ok) {
  if (!ok) std::abort();
}

// An entry that parses writes back to one that parses to the same values.
void CheckEntry(const std::string& text) {
  std::string why;
  const auto entry = llm::ParseCacheEntry(text, &why);
  if (!entry) {
    Require(!why.empty());
    return;
  }
  const auto again = llm::ParseCacheEntry(llm::CacheEntryToJson(*entry), &why);
  Require(again.has_value());
  Require(again->key == entry->key && again->request_json == entry->request_json);
  Require(again->choice.text == entry->choice.text);
  Require(again->choice.tokens == entry->choice.tokens);
  Require(again->prompt_tokens == entry->prompt_tokens);
  Require(again->completion_tokens == entry->completion_tokens);
}

// The input with "key" replaced by the hash of its "request" ("" when it has none).
std::string WithMatchingKey(const std::string& text) {
  if (core::JsonNestingDepth(text) > core::kMaxJsonDepth) return "";
  json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object() || !doc.contains("request")) return "";
  doc["key"] = llm::CacheKey(doc["request"].dump());
  return doc.dump();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::Quiet();
  const std::string text = fuzz::Input(data, size);
  CheckEntry(text);
  const std::string keyed = WithMatchingKey(text);
  if (!keyed.empty()) CheckEntry(keyed);

  // Read back through the cache: the file at the entry's path for the key it claims.
  static const std::filesystem::path dir = fuzz::Scratch() / "cache";
  const llm::ResponseCache cache(dir, llm::CacheMode::kReadOnly);
  const std::string& file_text = keyed.empty() ? text : keyed;
  std::string key = "00" + std::string(62, '0');
  if (!keyed.empty()) key = json::parse(keyed).at("key").get<std::string>();
  fuzz::WriteScratchFile(cache.PathOf(key), file_text);
  const auto entry = cache.Get(key);
  if (entry) Require(entry->key == key);
  std::filesystem::remove(cache.PathOf(key));
  return 0;
}
