// Loopback servers that behave like the OpenAI-compatible servers users point mira at, each with
// its real quirks (../README "Using a real LLM"; the facts are the servers' documented
// behaviour):
//  kOpenAiReasoning  OpenAI's o-series: HTTP 400 for max_tokens ("use max_completion_tokens"),
//                    for logprobs and for any temperature but 1; honours n; seed best-effort
//                    (here: not honoured, every answer differs).
//  kVllm             vLLM: log-probs per token in OpenAI's shape (with top_logprobs), n and
//                    seed honoured, the model name echoed.
//  kLlamaCpp         llama.cpp's server before Dec 2025: HTTP 500 "Only one completion choice is
//                    allowed" for n > 1, log-probs in OpenAI's shape, seed honoured, and the
//                    model it loaded named whatever the request asked.
//  kOllama           Ollama's /v1 before v0.12.11: n ignored (always one choice), no log-probs
//                    in the answer (the request field ignored), seed honoured.
// Questions that are not the probe's are answered by `answer` (a plan, a segment, ...).
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "support/http_server.h"

namespace mira::test {

enum class Quirks { kOpenAiReasoning, kVllm, kLlamaCpp, kOllama };
const char* QuirksName(Quirks q);

class QuirkServer {
 public:
  using Answer = std::function<std::string(const std::string& prompt)>;
  QuirkServer(Quirks quirks, Answer answer);
  std::string BaseUrl() const { return server_->BaseUrl(); }
  // Request bodies received (parsed JSON text), in order.
  std::vector<std::string> Bodies() const;
  // Chat completions answered with HTTP 200.
  int Answered() const;

 private:
  HttpReply Reply(const std::string& request);

  Quirks quirks_;
  Answer answer_;
  mutable std::mutex mutex_;
  std::vector<std::string> bodies_;
  int answered_ = 0;
  unsigned unseeded_ = 0;               // answers to requests whose seed is not honoured
  std::unique_ptr<HttpServer> server_;  // last: it calls Reply
};

}  // namespace mira::test
