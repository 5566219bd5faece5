// The LLM client MIRA and the baselines use: a provider behind the response cache, the screening
// unit (paper "Screening Unit", appendix "LLM Confidence Settings"), query counting and a log of
// every request.
//
// Screening: with token log-probabilities, the confidence of an answer is the geometric mean of
// its answer tokens' probabilities, exp(mean log p) over tokens holding a letter or digit (JSON
// punctuation is left out), and the answer passes when it parses and the confidence is at least
// τ (`llm.tau`, 0.65). Without them, k samples (`llm.samples`, 3) are asked for and the answer
// passes when a majority of the parsable samples agree (same canonical answer) with agreement
// at least `llm.agreement` (2/3); its confidence is then the agreement. Agreement needs samples
// that can differ: at llm.temperature 0 (or from a server that ignores temperature and seed)
// identical wrong samples agree, so the client warns once when it screens that way.
//
// A refused answer (message.refusal), one the server's content filter withheld and one cut at
// the token limit (finish_reason content_filter, length) fail screening with that reason,
// whether they come from the provider or the cache. A provider failure marked fatal (no server
// at llm.base_url, a refused key or model at the first question) throws core::ConfigError.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mira/llm/cache.h"
#include "mira/llm/provider.h"

namespace mira::llm {

enum class LogprobsMode { kAuto, kOn, kOff };

// What one token-probability confidence is taken over (llm.confidence_unit).
enum class ConfidenceUnit {
  kCompletion,  // the paper: the geometric mean over the whole completion's answer tokens
  kValue,       // the lowest geometric mean over the answer's quoted (JSON string) values
};

struct ClientOptions {
  std::string model;
  double temperature = 0.7;
  int max_tokens = 1024;
  int samples = 3;  // k for agreement
  LogprobsMode logprobs = LogprobsMode::kAuto;
  bool screening = true;
  double tau = 0.65;
  ConfidenceUnit confidence_unit = ConfidenceUnit::kCompletion;
  double agreement = 2.0 / 3.0;
  bool miss_is_error = false;  // replay provider: a cache miss fails (else: screened out)
};

// Counters as progress.csv reports them (llm/*).
struct ClientCounters {
  int64_t queries_offline = 0;  // questions asked (a cache hit still counts)
  int64_t queries_online = 0;
  int64_t completions = 0;   // completions obtained (from the provider or the cache)
  int64_t cache_hits = 0;    // completions the cache answered
  int64_t screened_out = 0;  // questions whose answer failed screening
  int64_t errors = 0;        // provider failures
  int64_t tokens_in = 0;
  int64_t tokens_out = 0;
  std::vector<double> latencies_ms;  // provider calls (not cache hits)
};

// A screened answer.
struct Screened {
  bool accepted = false;
  double confidence = 0.0;
  std::string text;    // the accepted (or best) answer text
  std::string reason;  // why it failed, when it did
};

// Why `choice` cannot be used whatever it says: a refusal, a content filter, a truncation; ""
// when it can.
std::string UnusableReason(const Choice& choice);

// The geometric-mean token probability of `choice` over its answer tokens; nullopt without
// log-probabilities.
std::optional<double> TokenConfidence(const Choice& choice);

// The lowest geometric-mean token probability over the JSON string values of `choice` (keys
// included; a token counts for every value it overlaps), over answer tokens as TokenConfidence
// takes them. nullopt without log-probabilities, when the tokens do not spell the text (then no
// value can be located) or when the text quotes no value with an answer token.
std::optional<double> WeakestValueConfidence(const Choice& choice);

// The confidence `unit` asks for; kValue falls back to the whole completion where
// WeakestValueConfidence has no value.
std::optional<double> ScreeningConfidence(const Choice& choice, ConfidenceUnit unit);

class Client {
 public:
  Client(std::unique_ptr<Provider> provider, std::optional<ResponseCache> cache,
         ClientOptions options);

  // Asks `prompt` (rendered from a template with hash `template_hash`) and screens the answer.
  // `canonical` maps an answer text to its canonical form, or nullopt when it does not parse
  // (the parser's reason in the string pointer). Never throws for answer failures, nor for
  // provider failures but a fatal one (core::ConfigError).
  Screened Ask(
      const std::string& prompt, const std::string& template_hash, bool online,
      const std::function<std::optional<std::string>(const std::string&, std::string*)>& canonical);

  // Asks `prompt` for `n` samples (one question, n completions; LLM4Teach turns their frequencies
  // into plan probabilities) and returns the texts of the samples `parse` accepts (nullopt =
  // unusable, the reason in the string pointer). With screening on, a sample whose token
  // confidence is below τ is dropped; without log-probabilities, the question fails (no samples)
  // when fewer than `llm.agreement` of the n samples are usable. Throws as Ask does.
  std::vector<std::string> AskSamples(
      const std::string& prompt, const std::string& template_hash, bool online, int n,
      const std::function<std::optional<std::string>(const std::string&, std::string*)>& parse);
  const ClientCounters& Counters() const { return counters_; }
  ClientCounters& Counters() { return counters_; }
  // Appends one JSON line per request to this file (llm/calls.jsonl); "" = no log. Lines of
  // requests made before any log was set are kept and written first, unless `drop_earlier`
  // (a resumed run, whose log already holds them).
  void SetCallLog(std::filesystem::path path, bool drop_earlier = false);
  const Provider& GetProvider() const { return *provider_; }

 private:
  // The request for `prompt` with the client's sampling settings.
  ChatRequest Request(const std::string& prompt) const;
  // Completion `sample` of the request: from the cache, else from the provider (stored).
  std::optional<Choice> Sample(const ChatRequest& request, const std::string& template_hash,
                               int sample, std::string* error);
  void Log(const std::string& line) const;
  // Warns once when agreement screening runs at temperature 0.
  void WarnIfDeterministicAgreement();

  std::unique_ptr<Provider> provider_;
  std::optional<ResponseCache> cache_;
  ClientOptions options_;
  ClientCounters counters_;
  bool logprobs_unavailable_ = false;  // learned from the provider's answers
  bool warned_deterministic_ = false;
  double last_latency_ms_ = 0.0;  // provider time of the current question
  std::filesystem::path call_log_;
  mutable std::vector<std::string> pending_log_;  // lines from before a log was set
};

}  // namespace mira::llm
