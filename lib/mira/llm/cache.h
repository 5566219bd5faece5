// The response cache (`llm.cache_dir`): one JSON file per completion, content-addressed by the
// SHA-256 of the canonical request (provider identity, model, messages, sampling settings,
// prompt template hash, sample index and, for a provider that derives it from the run's seed,
// the seed sent; never an API key or a server address). An entry keeps the answer's
// finish_reason and refusal, so a truncated or refused answer read back fails screening again.
// Files are written under a temporary name and linked into place, so several processes (a sweep)
// can share one directory: a reader sees a whole entry or none, and two writers of one key both
// succeed. A corrupt entry is a miss with a warning, never fatal. Each entry carries the SHA-256 of
// its content ("checksum"), so an entry edited by hand is corrupt too; entries written before
// checksums existed are read as they are (CacheEntry::checked false; `mira cache verify` counts
// them as unchecked). A cache folder holds a marker file (kCacheMarker) saying what it is.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "mira/llm/provider.h"

namespace mira::llm {

enum class CacheMode { kReadWrite, kReadOnly, kOff };

// One stored completion.
struct CacheEntry {
  std::string key;
  std::string request_json;  // the canonical request the key hashes
  Choice choice;
  std::string served_model;
  double latency_ms = 0.0;
  int64_t prompt_tokens = 0;
  int64_t completion_tokens = 0;
  std::string created;  // UTC time, ISO 8601
  bool checked = true;  // false: read from an entry written before entries carried a checksum
};

// The file in a cache folder's top level that marks it as one (written when the cache is
// opened read-write).
inline constexpr const char* kCacheMarker = ".mira-cache";
// True when `dir` is a mira cache folder: it holds kCacheMarker or, for a cache written before
// the marker, at least one entry file (<2 hex digits>/<64 hex digits>.json).
bool IsCacheFolder(const std::filesystem::path& dir);

// The canonical request of sample `sample` (sorted-key JSON, no secrets) and its key. `seed`: the
// seed sent when the provider derives it from the run's seed (Provider::SampleSeed), then a
// field of its own; without one the key is what it always was.
std::string CanonicalRequest(const std::string& provider_identity, const ChatRequest& request,
                             const std::string& template_hash, int sample,
                             std::optional<uint64_t> seed = std::nullopt);
std::string CacheKey(const std::string& canonical_request);

class ResponseCache {
 public:
  ResponseCache(std::filesystem::path dir, CacheMode mode);

  CacheMode Mode() const { return mode_; }
  const std::filesystem::path& Dir() const { return dir_; }
  // The entry for `key`, or nullopt (also for a corrupt entry, with a warning).
  std::optional<CacheEntry> Get(const std::string& key) const;
  // Stores `entry` (read-write mode only); an I/O failure is a warning, not an error.
  void Put(const CacheEntry& entry) const;
  // Where an entry lives: DIR/<first two hex digits>/<key>.json.
  std::filesystem::path PathOf(const std::string& key) const;

 private:
  std::filesystem::path dir_;
  CacheMode mode_;
};

// Parses an entry file's text; nullopt with `why` when it is corrupt, truncated, its key does
// not match its request or its checksum does not match its content.
std::optional<CacheEntry> ParseCacheEntry(const std::string& text, std::string* why);
std::string CacheEntryToJson(const CacheEntry& entry);

}  // namespace mira::llm
