#include "mira/llm/client.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "mira/core/error.h"

namespace mira::llm {

using nlohmann::json;

namespace {

// One call-log line. Answers and error bodies are cut to a size (4 KiB, 300 bytes) that can
// fall inside a UTF-8 character: the broken bytes are replaced, so a cut never throws.
std::string LogLine(const json& entry) {
  return entry.dump(-1, ' ', false, json::error_handler_t::replace);
}

bool AnswerToken(const std::string& t) {
  return std::any_of(t.begin(), t.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)); });
}

// The [begin, end) byte ranges of the JSON string literals of `text`, quotes included ("\"" and
// "\\" escapes stay inside); an unterminated literal runs to the end.
std::vector<std::pair<size_t, size_t>> StringLiterals(const std::string& text) {
  std::vector<std::pair<size_t, size_t>> out;
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] != '"') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < text.size() && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
    j = std::min(j + 1, text.size());
    out.emplace_back(i, j);
    i = j;
  }
  return out;
}

}  // namespace

std::string UnusableReason(const Choice& choice) {
  if (!choice.refusal.empty()) {
    const std::string& r = choice.refusal;
    return "the model refused: " + (r.size() > 300 ? r.substr(0, 300) + "..." : r);
  }
  if (choice.finish_reason == "length") {
    return "truncated at the token limit (finish_reason length; raise llm.max_tokens)";
  }
  if (choice.finish_reason == "content_filter") {
    return "withheld by the server's content filter (finish_reason content_filter)";
  }
  return "";
}

std::optional<double> TokenConfidence(const Choice& choice) {
  if (choice.logprobs.empty() || choice.logprobs.size() != choice.tokens.size()) {
    return std::nullopt;
  }
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < choice.tokens.size(); ++i) {
    if (!AnswerToken(choice.tokens[i]) || !std::isfinite(choice.logprobs[i])) continue;
    sum += std::min(0.0, choice.logprobs[i]);
    ++n;
  }
  if (n == 0) return std::nullopt;
  return std::exp(sum / n);
}

std::optional<double> WeakestValueConfidence(const Choice& choice) {
  if (choice.logprobs.empty() || choice.logprobs.size() != choice.tokens.size()) {
    return std::nullopt;
  }
  // Where each token lies in the text: the tokens must spell it.
  std::vector<size_t> start(choice.tokens.size() + 1, 0);
  for (size_t i = 0; i < choice.tokens.size(); ++i) {
    const std::string& t = choice.tokens[i];
    if (choice.text.compare(start[i], t.size(), t) != 0) return std::nullopt;
    start[i + 1] = start[i] + t.size();
  }
  if (start.back() != choice.text.size()) return std::nullopt;

  std::optional<double> weakest;
  size_t first = 0;  // the first token that can reach the current literal (literals ascend)
  for (const auto& [b, e] : StringLiterals(choice.text)) {
    while (first < choice.tokens.size() && start[first + 1] <= b) ++first;
    double sum = 0.0;
    int n = 0;
    for (size_t i = first; i < choice.tokens.size() && start[i] < e; ++i) {
      if (!AnswerToken(choice.tokens[i]) || !std::isfinite(choice.logprobs[i])) continue;
      sum += std::min(0.0, choice.logprobs[i]);
      ++n;
    }
    if (n == 0) continue;
    const double conf = std::exp(sum / n);
    if (!weakest || conf < *weakest) weakest = conf;
  }
  return weakest;
}

std::optional<double> ScreeningConfidence(const Choice& choice, ConfidenceUnit unit) {
  if (unit == ConfidenceUnit::kValue) {
    if (const auto weakest = WeakestValueConfidence(choice)) return weakest;
  }
  return TokenConfidence(choice);
}

Client::Client(std::unique_ptr<Provider> provider, std::optional<ResponseCache> cache,
               ClientOptions options)
    : provider_(std::move(provider)), cache_(std::move(cache)), options_(std::move(options)) {}

void Client::SetCallLog(std::filesystem::path path, bool drop_earlier) {
  call_log_ = std::move(path);
  std::vector<std::string> pending = std::move(pending_log_);
  pending_log_.clear();
  if (drop_earlier || call_log_.empty()) return;
  for (const std::string& line : pending) Log(line);
}

void Client::Log(const std::string& line) const {
  if (call_log_.empty()) {
    if (pending_log_.size() < 10000) pending_log_.push_back(line);
    return;
  }
  // One write(2) per line, appended: a kill leaves at most a torn last line.
  const int fd = ::open(call_log_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  const std::string data = line + "\n";
  [[maybe_unused]] const ssize_t n = ::write(fd, data.data(), data.size());
  ::close(fd);
}

std::optional<Choice> Client::Sample(const ChatRequest& request, const std::string& template_hash,
                                     int sample, std::string* error) {
  // The key holds the configured log-prob setting, not what was learned from the provider, so a
  // question keys the same before and after the provider turned out to give none.
  ChatRequest keyed = request;
  keyed.logprobs = options_.logprobs != LogprobsMode::kOff;
  const std::optional<uint64_t> seed = provider_->SampleSeed(sample);
  const std::string canonical =
      CanonicalRequest(provider_->Identity(keyed), keyed, template_hash, sample, seed);
  const std::string key = CacheKey(canonical);
  if (cache_) {
    if (std::optional<CacheEntry> hit = cache_->Get(key)) {
      ++counters_.completions;
      ++counters_.cache_hits;
      return hit->choice;
    }
  }
  if (provider_->Name() == "replay") {
    *error = "not in the cache (replay provider)";
    return std::nullopt;
  }
  ChatRequest one = request;
  one.n = 1;
  one.seed = seed.value_or(static_cast<uint64_t>(sample));
  ProviderError perr;
  std::optional<ChatResponse> response = provider_->Complete(one, &perr);
  if (!response && perr.fatal) {
    // Nothing can be asked (no server, a refused key, an unknown model): stop the run.
    ++counters_.errors;
    throw core::ConfigError(perr.message);
  }
  if (!response || response->choices.empty()) {
    ++counters_.errors;
    *error = response ? "no choices in the response" : perr.message;
    return std::nullopt;
  }
  ++counters_.completions;
  counters_.tokens_in += response->prompt_tokens;
  counters_.tokens_out += response->completion_tokens;
  counters_.latencies_ms.push_back(response->latency_ms);
  last_latency_ms_ += response->latency_ms;
  Choice choice = response->choices.front();
  // A refused, filtered or cut answer says nothing about the server's log-probabilities.
  if (choice.logprobs.empty() && request.logprobs && UnusableReason(choice).empty()) {
    logprobs_unavailable_ = true;
  }
  if (cache_) {
    CacheEntry entry;
    entry.key = key;
    entry.request_json = canonical;
    entry.choice = choice;
    entry.served_model = response->served_model;
    entry.latency_ms = response->latency_ms;
    entry.prompt_tokens = response->prompt_tokens;
    entry.completion_tokens = response->completion_tokens;
    cache_->Put(entry);
  }
  return choice;
}

void Client::WarnIfDeterministicAgreement() {
  if (warned_deterministic_ || options_.temperature > 0.0) return;
  warned_deterministic_ = true;
  spdlog::warn(
      "LLM answers are screened by k-sample agreement at llm.temperature 0: a deterministic "
      "model gives the same answer every time, so agreement passes a wrong answer as readily "
      "as a right one; set llm.temperature above 0 (e.g. 0.7), or use a server with token "
      "log-probabilities (a server that ignores temperature and seed does the same)");
}

ChatRequest Client::Request(const std::string& prompt) const {
  ChatRequest request;
  request.model = options_.model;
  request.messages.push_back({"user", prompt});
  request.temperature = options_.temperature;
  request.max_tokens = options_.max_tokens;
  request.logprobs = options_.logprobs != LogprobsMode::kOff && !logprobs_unavailable_;
  return request;
}

Screened Client::Ask(
    const std::string& prompt, const std::string& template_hash, bool online,
    const std::function<std::optional<std::string>(const std::string&, std::string*)>& canonical) {
  ++(online ? counters_.queries_online : counters_.queries_offline);
  const ChatRequest request = Request(prompt);
  Screened out;
  json log = {{"kind", online ? "online" : "offline"},
              {"template", template_hash},
              {"provider", provider_->Identity(request)}};
  last_latency_ms_ = 0.0;
  const int64_t hits_before = counters_.cache_hits;
  const int64_t completions_before = counters_.completions;

  std::string error;
  std::optional<Choice> first = Sample(request, template_hash, 0, &error);
  if (!first) {
    out.reason = error;
    ++counters_.screened_out;
    log["result"] = "error";
    log["reason"] = error;
    Log(LogLine(log));
    if (options_.miss_is_error && provider_->Name() == "replay") {
      throw core::RuntimeError("LLM replay: a request is not in the cache (llm.on_miss: error)");
    }
    return out;
  }
  std::string why;
  const std::string unusable = UnusableReason(*first);
  const std::optional<std::string> first_form =
      unusable.empty() ? canonical(first->text, &why) : std::nullopt;
  const std::optional<double> token_conf = ScreeningConfidence(*first, options_.confidence_unit);
  if (!unusable.empty()) {
    // A refusal, a filtered or a truncated answer ends the question (screening on or off):
    // more samples would meet the same limit or policy.
    out.text = first->text;
    out.reason = unusable;
  } else if (!options_.screening) {
    // Screening off (the paper's ablation): any parsable answer goes in at full confidence.
    out.accepted = first_form.has_value();
    out.confidence = 1.0;
    out.text = first->text;
    out.reason = first_form ? "" : why;
  } else if (token_conf && options_.logprobs != LogprobsMode::kOff) {
    out.text = first->text;
    out.confidence = *token_conf;
    out.accepted = first_form.has_value() && *token_conf >= options_.tau;
    out.reason = !first_form    ? why
                 : out.accepted ? ""
                                : "token confidence " + std::to_string(*token_conf) + " below tau";
  } else {
    // No log-probabilities: k samples and majority agreement over canonical answers.
    WarnIfDeterministicAgreement();
    std::map<std::string, int> votes;
    std::map<std::string, std::string> text_of;
    if (first_form) {
      ++votes[*first_form];
      text_of[*first_form] = first->text;
    }
    const int k = std::max(1, options_.samples);
    for (int s = 1; s < k; ++s) {
      std::string e;
      const std::optional<Choice> c = Sample(request, template_hash, s, &e);
      if (!c || !UnusableReason(*c).empty()) continue;
      std::string w;
      if (const auto form = canonical(c->text, &w)) {
        ++votes[*form];
        text_of.emplace(*form, c->text);
      }
    }
    std::string best;
    int best_votes = 0;
    for (const auto& [form, n] : votes) {
      if (n > best_votes) best = form, best_votes = n;
    }
    out.confidence = static_cast<double>(best_votes) / k;
    out.accepted = best_votes > 0 && out.confidence >= options_.agreement - 1e-9;
    out.text = best_votes > 0 ? text_of[best] : first->text;
    out.reason = out.accepted ? ""
                 : best_votes == 0
                     ? (first_form ? "no parsable sample" : why)
                     : "agreement " + std::to_string(out.confidence) + " below the threshold";
  }
  if (!out.accepted) ++counters_.screened_out;
  log["completions"] = counters_.completions - completions_before;
  log["cache_hits"] = counters_.cache_hits - hits_before;
  log["latency_ms"] = last_latency_ms_;  // wall time of the provider calls (cache hits: 0)
  log["result"] = out.accepted ? "accepted" : "screened_out";
  log["confidence"] = out.confidence;
  if (!out.reason.empty()) log["reason"] = out.reason;
  log["answer"] = out.text.size() > 4096 ? out.text.substr(0, 4096) + "..." : out.text;
  Log(LogLine(log));
  return out;
}

std::vector<std::string> Client::AskSamples(
    const std::string& prompt, const std::string& template_hash, bool online, int n,
    const std::function<std::optional<std::string>(const std::string&, std::string*)>& parse) {
  ++(online ? counters_.queries_online : counters_.queries_offline);
  const ChatRequest request = Request(prompt);
  json log = {{"kind", online ? "online" : "offline"}, {"template", template_hash}, {"samples", n}};
  last_latency_ms_ = 0.0;
  const int64_t hits_before = counters_.cache_hits;
  const int64_t completions_before = counters_.completions;
  std::vector<std::string> usable;
  std::string first_reason;
  int low_confidence = 0;
  bool had_logprobs = false;
  for (int k = 0; k < std::max(1, n); ++k) {
    std::string error;
    const std::optional<Choice> c = Sample(request, template_hash, k, &error);
    if (!c) {
      if (first_reason.empty()) first_reason = error;
      continue;
    }
    std::string why = UnusableReason(*c);
    if (!why.empty() || !parse(c->text, &why)) {
      if (first_reason.empty()) first_reason = why;
      continue;
    }
    const std::optional<double> conf = ScreeningConfidence(*c, options_.confidence_unit);
    if (conf && options_.logprobs != LogprobsMode::kOff) {
      had_logprobs = true;
      if (options_.screening && *conf < options_.tau) {
        ++low_confidence;
        continue;
      }
    }
    usable.push_back(c->text);
  }
  if (options_.screening && !had_logprobs) WarnIfDeterministicAgreement();
  const double share = static_cast<double>(usable.size()) / std::max(1, n);
  // Token confidences screen each sample; without them, enough samples must be usable.
  const bool accepted = !usable.empty() &&
                        (!options_.screening || had_logprobs || share >= options_.agreement - 1e-9);
  if (!accepted) {
    ++counters_.screened_out;
    if (first_reason.empty()) first_reason = "too few usable samples";
    usable.clear();
  }
  log["completions"] = counters_.completions - completions_before;
  log["cache_hits"] = counters_.cache_hits - hits_before;
  log["latency_ms"] = last_latency_ms_;
  log["result"] = accepted ? "accepted" : "screened_out";
  log["usable"] = usable.size();
  if (low_confidence) log["low_confidence"] = low_confidence;
  if (!accepted) log["reason"] = first_reason;
  Log(LogLine(log));
  return usable;
}

}  // namespace mira::llm
