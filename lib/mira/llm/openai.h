// `llm.provider: openai`: any OpenAI-compatible chat-completions server (OpenAI, vLLM,
// llama.cpp server, Ollama's /v1) over libcurl.
//
// The API key comes from the environment variable `api_key_env` only: it is never written to a
// file, a log or a cache key. A loopback base_url needs none, unless the user named the variable
// (then an unset one is an error for any URL). One completion per request (n = 1, a seed each,
// derived from the run's seed): servers that ignore or refuse `n` then behave alike, and the
// cache stores one file per completion anyway.
//
// Parameters a model refuses (HTTP 400, the error naming the parameter): a 400/403 about
// logprobs makes the provider ask again without them and remember it (screening then uses
// k-sample agreement); a refused `max_tokens` switches to `max_completion_tokens` (OpenAI's
// o-series) or back, when the field is `auto`; a refused `temperature` is left out (the
// server's default) with a warning. Each fallback happens once and is remembered.
//
// Retries: 408, 409, 429, 5xx, an HTTP 200 whose body is a `server_error`, and transport errors,
// with backoff min(0.5 s * 2^attempt, 8 s) plus up to 25% jitter, honouring Retry-After /
// retry-after-ms up to `retry_after_cap_s` (longer: give up); never on an exhausted quota.
// Fatal (ProviderError::fatal): a refused connection or an unknown host before the server ever
// answered, and HTTP 401, 403 or 404 before it ever answered a question; the message names
// llm.base_url, llm.model and llm.api_key_env.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>

#include "mira/core/rng.h"
#include "mira/llm/provider.h"

namespace mira::llm {

// Which field carries the completion token limit.
enum class TokenLimitField {
  kAuto,                // max_tokens (every server), max_completion_tokens once it is refused
  kMaxTokens,           // max_tokens only (deprecated by OpenAI, the one local servers read)
  kMaxCompletionTokens  // max_completion_tokens only (OpenAI's o-series need it)
};

// "max_tokens" or "max_completion_tokens" (kAuto sends max_tokens until it is refused).
const char* TokenLimitFieldName(TokenLimitField field);

struct OpenAiOptions {
  std::string base_url = "http://127.0.0.1:8000/v1";
  std::string api_key_env = "OPENAI_API_KEY";
  bool key_required = false;  // the user named api_key_env: unset is an error for any URL
  TokenLimitField token_limit_field = TokenLimitField::kAuto;
  uint64_t run_seed = 0;  // the sample seeds sent derive from it
  double connect_timeout_s = 10.0;
  double total_timeout_s = 120.0;
  int max_retries = 5;
  double retry_after_cap_s = 60.0;
  double backoff_base_s = 0.5;  // tests shorten it
  double backoff_max_s = 8.0;
  size_t max_response_bytes = 8 * 1024 * 1024;
  uint64_t seed = 0;  // jitter stream
  // Send ChatRequest::n as asked (mira probe's `n` question); otherwise every request asks for
  // one completion.
  bool send_n = false;
};

// True when the host of an http(s) URL is localhost, an IPv4 address in 127.0.0.0/8 written as
// four decimal numbers, or [::1] (no key needed). The host is parsed: user info, port, path,
// query and fragment do not count ("http://127.0.0.1.example.com" is not loopback).
bool IsLoopbackUrl(const std::string& url);

// The `seed` sent for sample `sample` of a run seeded `run_seed`: in [0, 2^31), which every
// server's seed field holds (llama.cpp's is 32 bits).
uint64_t RunSampleSeed(uint64_t run_seed, int sample);

class OpenAiProvider final : public Provider {
 public:
  // Throws core::ConfigError when the key is needed (a non-loopback base_url, or a variable the
  // user named) and its environment variable is unset or empty.
  explicit OpenAiProvider(OpenAiOptions options);
  std::string Name() const override { return "openai"; }
  // "openai:<model>" (the server address and key are left out: the same model answers alike).
  std::string Identity(const ChatRequest& request) const override;
  // RunSampleSeed(run_seed, sample).
  std::optional<uint64_t> SampleSeed(int sample) const override;
  // Error messages never hold the API key: a server may repeat the key it was sent in an error
  // body ("Incorrect API key provided: sk-..."), and messages go to llm/calls.jsonl and the log.
  std::optional<ChatResponse> Complete(const ChatRequest& request, ProviderError* error) override;

  // Requests sent (retries included), for tests and the call log.
  int64_t HttpRequests() const { return http_requests_; }
  bool LogprobsRefused() const { return logprobs_refused_; }
  bool TemperatureRefused() const { return temperature_refused_; }
  // The token-limit field requests carry now (kAuto resolved).
  TokenLimitField TokenField() const { return token_field_; }
  // OpenAiOptions::send_n from now on (mira llm probe's `n` question).
  void SetSendN(bool on) { options_.send_n = on; }

 private:
  // `text` with every occurrence of the API key replaced by "[api key]".
  std::string WithoutKey(std::string text) const;
  // The message of a fatal HTTP status (401, 403, 404) at the first question.
  std::string FatalStatusMessage(long status, const std::string& body,
                                 const std::string& model) const;

  OpenAiOptions options_;
  std::string api_key_;  // in memory only
  bool logprobs_refused_ = false;
  bool temperature_refused_ = false;
  TokenLimitField token_field_ = TokenLimitField::kMaxTokens;
  bool token_field_switched_ = false;
  bool reached_ = false;   // the server answered some request (any HTTP status)
  bool answered_ = false;  // the server answered some question (HTTP 200, a completion)
  int64_t http_requests_ = 0;
  core::Rng jitter_;
};

// Parses a chat-completions response body; nullopt with `why` when it is malformed.
std::optional<ChatResponse> ParseChatResponse(const std::string& body, std::string* why);

}  // namespace mira::llm
