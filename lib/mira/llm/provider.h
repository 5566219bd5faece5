// Chat completions as mira asks for them, whatever answers: an OpenAI-compatible server, the
// built-in simulated teacher, or the cache alone.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mira::llm {

struct ChatMessage {
  std::string role;  // "system", "user", "assistant"
  std::string content;
};

struct ChatRequest {
  std::string model;
  std::vector<ChatMessage> messages;
  double temperature = 0.7;
  int max_tokens = 1024;
  int n = 1;             // completions wanted (servers may return fewer: count them)
  bool logprobs = true;  // ask for token log-probabilities
  uint64_t seed = 0;     // the seed sent where the server takes one (the client sets it)
};

// One completion.
struct Choice {
  std::string text;
  std::vector<std::string> tokens;  // with logprobs: the completion's tokens
  std::vector<double> logprobs;     // their log-probabilities (empty: none came back)
  std::string finish_reason;        // "stop", "length", "content_filter", ... ("" = none given)
  std::string refusal;              // the model's refusal (message.refusal), when it refused
};

struct ChatResponse {
  std::vector<Choice> choices;
  std::string served_model;  // the model that answered (may differ from the one asked)
  int64_t prompt_tokens = 0;
  int64_t completion_tokens = 0;
  double latency_ms = 0.0;
};

// A failure that ends one request (after the provider's own retries): counted, and fatal only
// when the provider can answer nothing at all (no server at the URL, a refused key, an unknown
// model at the first question).
struct ProviderError {
  std::string message;
  bool retryable = false;
  bool fatal = false;  // the run cannot go on: the client throws core::ConfigError
};

class Provider {
 public:
  virtual ~Provider() = default;
  // "simulated", "openai", "replay".
  virtual std::string Name() const = 0;
  // What identifies the answering model in cache keys (e.g. "simulated:accurate_segmented").
  virtual std::string Identity(const ChatRequest& request) const = 0;
  // The seed to send for sample `sample` when the provider derives it from the run's seed (it is
  // then part of the cache key, so runs of other seeds ask their own samples); nullopt: the
  // sample index is sent as the seed and the key carries the index alone.
  virtual std::optional<uint64_t> SampleSeed(int /*sample*/) const { return std::nullopt; }
  // Asks for request.n completions; nullopt and `error` set on failure.
  virtual std::optional<ChatResponse> Complete(const ChatRequest& request,
                                               ProviderError* error) = 0;
};

}  // namespace mira::llm
