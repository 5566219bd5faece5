// `llm.provider: openai`: any OpenAI-compatible chat-completions server (OpenAI, vLLM,
// llama.cpp server, Ollama's /v1) over libcurl.
//
// The API key comes from the environment variable `api_key_env` only: it is never written to a
// file, a log or a cache key, and a loopback base_url needs none. One completion per request
// (n = 1, a sample seed each): servers that ignore or refuse `n` then behave alike, and the
// cache stores one file per completion anyway. Log-probabilities are asked for unless off; a
// 400/403 whose body mentions logprobs makes the provider ask again without them and remember
// it (screening then uses k-sample agreement). Retries: 408, 409, 429, 5xx and transport errors,
// with backoff min(0.5 s * 2^attempt, 8 s) plus up to 25% jitter, honouring Retry-After /
// retry-after-ms up to `retry_after_cap_s` (longer: give up); never on an exhausted quota.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "mira/core/rng.h"
#include "mira/llm/provider.h"

namespace mira::llm {

struct OpenAiOptions {
  std::string base_url = "http://127.0.0.1:8000/v1";
  std::string api_key_env = "OPENAI_API_KEY";
  double connect_timeout_s = 10.0;
  double total_timeout_s = 120.0;
  int max_retries = 5;
  double retry_after_cap_s = 60.0;
  double backoff_base_s = 0.5;  // tests shorten it
  double backoff_max_s = 8.0;
  size_t max_response_bytes = 8 * 1024 * 1024;
  uint64_t seed = 0;  // jitter stream
};

// True for http(s)://localhost, 127.x.x.x and [::1] (no key needed).
bool IsLoopbackUrl(const std::string& url);

class OpenAiProvider final : public Provider {
 public:
  // Throws core::ConfigError when the key is needed (a non-loopback base_url) and its
  // environment variable is unset or empty.
  explicit OpenAiProvider(OpenAiOptions options);
  std::string Name() const override { return "openai"; }
  // "openai:<model>" (the server address and key are left out: the same model answers alike).
  std::string Identity(const ChatRequest& request) const override;
  // Error messages never hold the API key: a server may repeat the key it was sent in an error
  // body ("Incorrect API key provided: sk-..."), and messages go to llm/calls.jsonl and the log.
  std::optional<ChatResponse> Complete(const ChatRequest& request, ProviderError* error) override;

  // Requests sent (retries included), for tests and the call log.
  int64_t HttpRequests() const { return http_requests_; }
  bool LogprobsRefused() const { return logprobs_refused_; }

 private:
  // `text` with every occurrence of the API key replaced by "[api key]".
  std::string WithoutKey(std::string text) const;

  OpenAiOptions options_;
  std::string api_key_;  // in memory only
  bool logprobs_refused_ = false;
  int64_t http_requests_ = 0;
  core::Rng jitter_;
};

// Parses a chat-completions response body; nullopt with `why` when it is malformed.
std::optional<ChatResponse> ParseChatResponse(const std::string& body, std::string* why);

}  // namespace mira::llm
