#include "mira/llm/openai.h"

#include <curl/curl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string_view>
#include <thread>

#include "mira/core/error.h"
#include "mira/core/json_depth.h"

namespace mira::llm {
namespace {

using nlohmann::json;

void GlobalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct HttpResult {
  long status = 0;          // 0: no response (transport error)
  std::string body;
  std::string transport_error;
  double retry_after_s = -1.0;  // from Retry-After / retry-after-ms; -1 = none
  bool too_large = false;
};

struct Sink {
  std::string* body;
  size_t limit;
  bool too_large = false;
};

size_t WriteBody(char* data, size_t size, size_t n, void* user) {
  auto* sink = static_cast<Sink*>(user);
  const size_t bytes = size * n;
  if (sink->body->size() + bytes > sink->limit) {
    sink->too_large = true;
    return 0;  // aborts the transfer
  }
  sink->body->append(data, bytes);
  return bytes;
}

size_t ReadHeader(char* data, size_t size, size_t n, void* user) {
  auto* result = static_cast<HttpResult*>(user);
  std::string line(data, size * n);
  std::string lower = line;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const auto value = [&](size_t prefix) {
    std::string v = line.substr(prefix);
    while (!v.empty() && (v.back() == '\r' || v.back() == '\n' || v.back() == ' ')) v.pop_back();
    while (!v.empty() && v.front() == ' ') v.erase(v.begin());
    return v;
  };
  if (lower.rfind("retry-after-ms:", 0) == 0) {
    char* end = nullptr;
    const std::string v = value(15);
    const double ms = std::strtod(v.c_str(), &end);
    if (end != v.c_str() && ms >= 0) result->retry_after_s = ms / 1000.0;
  } else if (lower.rfind("retry-after:", 0) == 0 && result->retry_after_s < 0) {
    const std::string v = value(12);
    char* end = nullptr;
    const double s = std::strtod(v.c_str(), &end);
    if (end != v.c_str() && s >= 0) {
      result->retry_after_s = s;
    } else {
      const time_t when = curl_getdate(v.c_str(), nullptr);
      if (when > 0) result->retry_after_s = std::max(0.0, std::difftime(when, std::time(nullptr)));
    }
  }
  return size * n;
}

HttpResult Post(const std::string& url, const std::string& body, const std::string& api_key,
                const OpenAiOptions& o) {
  GlobalInit();
  HttpResult result;
  CURL* curl = curl_easy_init();
  if (curl == nullptr) {
    result.transport_error = "curl_easy_init failed";
    return result;
  }
  curl_slist* headers = curl_slist_append(nullptr, "Content-Type: application/json");
  std::string auth;
  if (!api_key.empty()) {
    auth = "Authorization: Bearer " + api_key;
    headers = curl_slist_append(headers, auth.c_str());
  }
  Sink sink{&result.body, o.max_response_bytes};
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE, static_cast<long>(body.size()));
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, WriteBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, ReadHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &result);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(o.connect_timeout_s * 1000));
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, static_cast<long>(o.total_timeout_s * 1000));
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_USERAGENT, "mira");
  const CURLcode code = curl_easy_perform(curl);
  if (code == CURLE_OK) {
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &result.status);
  } else {
    result.too_large = sink.too_large;
    result.transport_error = sink.too_large ? "response larger than the limit"
                                            : std::string(curl_easy_strerror(code));
    result.status = 0;
  }
  curl_slist_free_all(headers);
  curl_easy_cleanup(curl);
  return result;
}

bool Retryable(long status) {
  return status == 408 || status == 409 || status == 429 || status >= 500;
}

}  // namespace

bool IsLoopbackUrl(const std::string& url) {
  const size_t scheme = url.find("://");
  if (scheme == std::string::npos) return false;
  std::string host = url.substr(scheme + 3);
  host = host.substr(0, host.find('/'));
  if (host.rfind("[::1]", 0) == 0) return true;
  host = host.substr(0, host.find(':'));
  return host == "localhost" || host.rfind("127.", 0) == 0;
}

OpenAiProvider::OpenAiProvider(OpenAiOptions options)
    : options_(std::move(options)), jitter_(options_.seed) {
  while (!options_.base_url.empty() && options_.base_url.back() == '/') options_.base_url.pop_back();
  if (!options_.api_key_env.empty()) {
    if (const char* key = std::getenv(options_.api_key_env.c_str())) api_key_ = key;
  }
  if (api_key_.empty() && !IsLoopbackUrl(options_.base_url)) {
    throw core::ConfigError("llm.api_key_env: the environment variable '" + options_.api_key_env +
                            "' is not set (needed for " + options_.base_url + ")");
  }
}

std::string OpenAiProvider::Identity(const ChatRequest& request) const {
  return "openai:" + request.model;
}

std::string OpenAiProvider::WithoutKey(std::string text) const {
  if (api_key_.empty()) return text;
  // The search goes on after the replacement, which may itself hold the key ("api", "k").
  constexpr std::string_view kMark = "[api key]";
  for (size_t at = text.find(api_key_); at != std::string::npos;
       at = text.find(api_key_, at + kMark.size())) {
    text.replace(at, api_key_.size(), kMark);
  }
  return text;
}

std::optional<ChatResponse> OpenAiProvider::Complete(const ChatRequest& request,
                                                     ProviderError* error) {
  const auto start = std::chrono::steady_clock::now();
  const std::string url = options_.base_url + "/chat/completions";
  for (int attempt = 0;; ++attempt) {
    json body = {{"model", request.model},
                 {"temperature", request.temperature},
                 {"max_tokens", request.max_tokens},
                 {"n", 1},
                 {"seed", request.seed}};
    json messages = json::array();
    for (const ChatMessage& m : request.messages) {
      messages.push_back({{"role", m.role}, {"content", m.content}});
    }
    body["messages"] = messages;
    const bool want_logprobs = request.logprobs && !logprobs_refused_;
    if (want_logprobs) body["logprobs"] = true;
    ++http_requests_;
    const HttpResult r = Post(url, body.dump(), api_key_, options_);
    if (r.status == 200) {
      std::string why;
      std::optional<ChatResponse> response = ParseChatResponse(r.body, &why);
      if (!response) {
        error->message = "malformed response: " + WithoutKey(why);
        error->retryable = false;
        return std::nullopt;
      }
      response->latency_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      return response;
    }
    if ((r.status == 400 || r.status == 403) && want_logprobs &&
        r.body.find("logprobs") != std::string::npos) {
      // This model has no log-probabilities: ask again without, and remember.
      logprobs_refused_ = true;
      spdlog::info("LLM server refuses logprobs ({}); screening falls back to k-sample agreement",
                   r.status);
      --attempt;
      continue;
    }
    const bool quota = r.status == 429 && r.body.find("insufficient_quota") != std::string::npos;
    const bool retryable = !r.too_large && !quota && (r.status == 0 || Retryable(r.status));
    // The key is cut out of the whole body before its first 300 bytes are kept.
    const std::string what =
        r.status == 0 ? WithoutKey(r.transport_error)
                      : fmt::format("HTTP {}: {}", r.status, WithoutKey(r.body).substr(0, 300));
    if (!retryable || attempt >= options_.max_retries) {
      error->message = what + (retryable ? fmt::format(" (after {} retries)", attempt) : "");
      error->retryable = retryable;
      return std::nullopt;
    }
    double wait = std::min(options_.backoff_base_s * std::exp2(attempt), options_.backoff_max_s);
    wait *= 1.0 + 0.25 * jitter_.UniformDouble();
    if (r.retry_after_s >= 0) {
      if (r.retry_after_s > options_.retry_after_cap_s) {
        error->message = what + fmt::format(" (Retry-After {} s is beyond the {} s cap)",
                                            r.retry_after_s, options_.retry_after_cap_s);
        error->retryable = true;
        return std::nullopt;
      }
      wait = r.retry_after_s;
    }
    spdlog::debug("LLM request failed ({}); retry {} in {:.2f} s", what, attempt + 1, wait);
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  }
}

std::optional<ChatResponse> ParseChatResponse(const std::string& body, std::string* why) {
  if (core::JsonNestingDepth(body) > core::kMaxJsonDepth) {
    *why = "JSON nested too deeply";
    return std::nullopt;
  }
  try {
    const json doc = json::parse(body);
    ChatResponse out;
    out.served_model = doc.value("model", std::string());
    if (const auto usage = doc.find("usage"); usage != doc.end() && usage->is_object()) {
      for (const auto& [field, count] : {std::pair{"prompt_tokens", &out.prompt_tokens},
                                         std::pair{"completion_tokens", &out.completion_tokens}}) {
        if (!usage->contains(field)) continue;
        const std::optional<int64_t> v = core::JsonInteger(usage->at(field));
        if (!v) {
          *why = std::string("usage.") + field + " is not an integer";
          return std::nullopt;
        }
        *count = *v;
      }
    }
    const auto choices = doc.find("choices");
    if (choices == doc.end() || !choices->is_array() || choices->empty()) {
      *why = "no choices";
      return std::nullopt;
    }
    for (const json& c : *choices) {
      Choice choice;
      const json& message = c.at("message");
      choice.text = message.value("content", std::string());
      choice.finish_reason = c.value("finish_reason", std::string());
      if (const auto lp = c.find("logprobs"); lp != c.end() && lp->is_object()) {
        if (const auto content = lp->find("content"); content != lp->end() && content->is_array()) {
          for (const json& t : *content) {
            choice.tokens.push_back(t.value("token", std::string()));
            choice.logprobs.push_back(t.value("logprob", 0.0));
          }
        }
      }
      out.choices.push_back(std::move(choice));
    }
    return out;
  } catch (const json::exception& e) {
    *why = e.what();
    return std::nullopt;
  }
}

}  // namespace mira::llm
