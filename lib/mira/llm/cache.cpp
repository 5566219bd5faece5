#include "mira/llm/cache.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <nlohmann/json.hpp>

#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/hash.h"
#include "mira/core/json_depth.h"
#include "mira/core/rng.h"

namespace mira::llm {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string UtcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

constexpr const char* kChecksumPrefix = "sha256:";

// The checksum of an entry document: SHA-256 of its compact dump without "checksum" (keys are
// sorted, numbers written in their shortest exact form, so a parsed entry dumps to the same
// text).
std::string ContentChecksum(json doc) {
  doc.erase("checksum");
  return kChecksumPrefix + core::Sha256Hex(doc.dump());
}

bool IsHex(const std::string& s, size_t n) {
  return s.size() == n && s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

}  // namespace

bool IsCacheFolder(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return false;
  if (fs::exists(dir / kCacheMarker, ec)) return true;
  for (const auto& sub : fs::directory_iterator(dir, ec)) {
    if (!sub.is_directory(ec) || !IsHex(sub.path().filename().string(), 2)) continue;
    for (const auto& f : fs::directory_iterator(sub.path(), ec)) {
      const std::string stem = f.path().stem().string();
      if (f.path().extension() == ".json" && IsHex(stem, 64) &&
          stem.compare(0, 2, sub.path().filename().string()) == 0) {
        return true;
      }
    }
  }
  return false;
}

std::string CanonicalRequest(const std::string& provider_identity, const ChatRequest& request,
                             const std::string& template_hash, int sample,
                             std::optional<uint64_t> seed) {
  json messages = json::array();
  for (const ChatMessage& m : request.messages) {
    messages.push_back({{"content", m.content}, {"role", m.role}});
  }
  // nlohmann's json objects keep their keys sorted: the dump is canonical.
  json canonical = {{"format", "mira-llm-request-v1"},
                    {"provider", provider_identity},
                    {"model", request.model},
                    {"messages", messages},
                    {"temperature", request.temperature},
                    {"max_tokens", request.max_tokens},
                    {"logprobs", request.logprobs},
                    {"template", template_hash},
                    {"sample", sample}};
  if (seed) canonical["seed"] = *seed;
  return canonical.dump();
}

std::string CacheKey(const std::string& canonical_request) {
  return core::Sha256Hex(canonical_request);
}

ResponseCache::ResponseCache(fs::path dir, CacheMode mode) : dir_(std::move(dir)), mode_(mode) {
  if (mode_ != CacheMode::kReadWrite) return;
  core::CreateDirectories(dir_);
  std::error_code ec;
  if (fs::exists(dir_ / kCacheMarker, ec)) return;
  try {
    core::WriteFileAtomic(dir_ / kCacheMarker,
                          "{\"format\": \"mira-llm-cache-dir-v1\", \"entries\": "
                          "\"<first 2 hex digits>/<sha256 of the request>.json\"}\n");
  } catch (const core::RuntimeError& e) {
    spdlog::warn("LLM cache: could not mark {} as a cache: {}", dir_.string(), e.what());
  }
}

fs::path ResponseCache::PathOf(const std::string& key) const {
  return dir_ / key.substr(0, 2) / (key + ".json");
}

std::optional<CacheEntry> ResponseCache::Get(const std::string& key) const {
  if (mode_ == CacheMode::kOff) return std::nullopt;
  const fs::path path = PathOf(key);
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  std::string text;
  try {
    text = core::ReadFile(path);
  } catch (const core::RuntimeError& e) {
    spdlog::warn("LLM cache: {} (treated as a miss)", e.what());
    return std::nullopt;
  }
  std::string why;
  std::optional<CacheEntry> entry = ParseCacheEntry(text, &why);
  if (!entry) {
    spdlog::warn("LLM cache: {}: {} (treated as a miss)", path.string(), why);
    return std::nullopt;
  }
  if (entry->key != key) {
    spdlog::warn("LLM cache: {}: holds key {} (treated as a miss)", path.string(), entry->key);
    return std::nullopt;
  }
  return entry;
}

void ResponseCache::Put(const CacheEntry& entry) const {
  if (mode_ != CacheMode::kReadWrite) return;
  const fs::path path = PathOf(entry.key);
  try {
    core::CreateDirectories(path.parent_path());
    // A private temporary file, then link(2): the entry appears whole or not at all, and a
    // second writer of the same key finds it there (EEXIST) and leaves it.
    const uint64_t tag = core::DeriveSeed(
        static_cast<uint64_t>(::getpid()), entry.key,
        static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
    const fs::path tmp = path.parent_path() / (".tmp." + std::to_string(tag));
    core::WriteFileAtomic(tmp, CacheEntryToJson(entry));
    if (::link(tmp.c_str(), path.c_str()) != 0 && errno != EEXIST) {
      const int err = errno;
      std::error_code ec;
      fs::remove(tmp, ec);
      throw core::RuntimeError(path.string() + ": " + core::ErrnoText(err));
    }
    std::error_code ec;
    fs::remove(tmp, ec);
  } catch (const core::RuntimeError& e) {
    spdlog::warn("LLM cache: could not store an entry: {}", e.what());
  }
}

std::string CacheEntryToJson(const CacheEntry& e) {
  json choice = {{"text", e.choice.text}, {"finish_reason", e.choice.finish_reason}};
  if (!e.choice.refusal.empty()) choice["refusal"] = e.choice.refusal;
  if (!e.choice.logprobs.empty()) {
    choice["tokens"] = e.choice.tokens;
    choice["logprobs"] = e.choice.logprobs;
  }
  json doc = {{"format", "mira-llm-cache-v1"},
              {"key", e.key},
              {"request", json::parse(e.request_json)},
              {"choice", choice},
              {"served_model", e.served_model},
              {"latency_ms", e.latency_ms},
              {"prompt_tokens", e.prompt_tokens},
              {"completion_tokens", e.completion_tokens},
              {"created", e.created.empty() ? UtcNow() : e.created}};
  doc["checksum"] = ContentChecksum(doc);
  return doc.dump(1) + "\n";
}

std::optional<CacheEntry> ParseCacheEntry(const std::string& text, std::string* why) {
  const auto fail = [&](const std::string& w) -> std::optional<CacheEntry> {
    if (why) *why = w;
    return std::nullopt;
  };
  if (core::JsonNestingDepth(text) > core::kMaxJsonDepth) return fail("nested too deeply");
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception&) {  // parse_error, or out_of_range for a number like 1e999
    return fail("not valid JSON (truncated?)");
  }
  try {
    if (!doc.is_object() || doc.value("format", "") != "mira-llm-cache-v1") {
      return fail("not a mira cache entry");
    }
    CacheEntry e;
    if (const auto sum = doc.find("checksum"); sum != doc.end()) {
      if (!sum->is_string() || sum->get<std::string>() != ContentChecksum(doc)) {
        return fail("its checksum does not match its content (edited or damaged)");
      }
    } else {
      e.checked = false;  // written before entries carried a checksum
    }
    e.key = doc.at("key").get<std::string>();
    e.request_json = doc.at("request").dump();
    if (CacheKey(e.request_json) != e.key) return fail("its key does not match its request");
    const json& c = doc.at("choice");
    e.choice.text = c.at("text").get<std::string>();
    e.choice.finish_reason = c.value("finish_reason", "");
    e.choice.refusal = c.value("refusal", "");
    if (c.contains("logprobs")) {
      e.choice.tokens = c.at("tokens").get<std::vector<std::string>>();
      e.choice.logprobs = c.at("logprobs").get<std::vector<double>>();
      if (e.choice.tokens.size() != e.choice.logprobs.size()) {
        return fail("tokens and logprobs differ in length");
      }
    }
    e.served_model = doc.value("served_model", "");
    e.latency_ms = doc.value("latency_ms", 0.0);
    for (const auto& [field, count] : {std::pair{"prompt_tokens", &e.prompt_tokens},
                                       std::pair{"completion_tokens", &e.completion_tokens}}) {
      if (!doc.contains(field)) continue;
      const std::optional<int64_t> v = core::JsonInteger(doc.at(field));
      if (!v) return fail(std::string("malformed entry: \"") + field + "\" is not a count");
      *count = *v;
    }
    e.created = doc.value("created", "");
    return e;
  } catch (const json::exception& ex) {
    return fail(std::string("malformed entry: ") + ex.what());
  }
}

}  // namespace mira::llm
