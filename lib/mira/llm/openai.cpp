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
  long status = 0;  // 0: no response (transport error)
  std::string body;
  std::string transport_error;
  CURLcode curl_code = CURLE_OK;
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
  char detail[CURL_ERROR_SIZE] = {0};
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, detail);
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
    result.curl_code = code;
    // curl's own detail ("Failed to connect to 127.0.0.1 port 9 after 0 ms: Connection
    // refused") says more than the code's name.
    result.transport_error = sink.too_large   ? "response larger than the limit"
                             : detail[0] != 0 ? std::string(detail)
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

std::string ToLowerAscii(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The error a response body carries: {"error": {"message", "type", "code", "param"}} (OpenAI,
// vLLM, llama.cpp) or {"error": "text"} (Ollama's native form).
struct ServerError {
  std::string message;
  std::string type;
  std::string code;
  std::string param;

  // "message (type t, code c)" with the parts there are.
  std::string Describe() const {
    std::string details;
    for (const auto& [name, value] : {std::pair{"type", &type}, std::pair{"code", &code}}) {
      if (value->empty()) continue;
      details += (details.empty() ? "" : ", ") + std::string(name) + " " + *value;
    }
    std::string out = message.empty() ? "no message" : message;
    return details.empty() ? out : out + " (" + details + ")";
  }
};

// A string member of an object, "" when it is absent, null or not a string (numbers as text:
// some servers send a numeric "code").
std::string Text(const json& object, const char* key) {
  const auto it = object.find(key);
  if (it == object.end()) return "";
  if (it->is_string()) return it->get<std::string>();
  if (it->is_number()) return it->dump();
  return "";
}

// The error in `body`, or nullopt when it holds none (or is no JSON object).
std::optional<ServerError> ErrorIn(const std::string& body) {
  if (body.find("\"error\"") == std::string::npos) return std::nullopt;
  if (core::JsonNestingDepth(body) > core::kMaxJsonDepth) return std::nullopt;
  const json doc = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object()) return std::nullopt;
  const auto e = doc.find("error");
  if (e == doc.end() || e->is_null()) return std::nullopt;
  ServerError out;
  if (e->is_string()) {
    out.message = e->get<std::string>();
  } else if (e->is_object()) {
    out.message = Text(*e, "message");
    out.type = Text(*e, "type");
    out.code = Text(*e, "code");
    out.param = Text(*e, "param");
  } else {
    return std::nullopt;
  }
  return out;
}

// A token entry's log-probability; nullopt when it has none (missing, null, not a number).
std::optional<double> LogprobOf(const json& entry) {
  if (!entry.is_object()) return std::nullopt;
  const auto it = entry.find("logprob");
  if (it == entry.end() || !it->is_number()) return std::nullopt;
  return it->get<double>();
}

// True when the 400 in `body` (its error `e`) refuses the request parameter `name`: the error
// names it as its "param", or (servers without one) its text names it and says it is not
// supported. `any_mention`: the text naming it is enough (the logprobs fallback of old).
bool Refuses(const std::string& body, const std::optional<ServerError>& e, const std::string& name,
             bool any_mention) {
  if (e && !e->param.empty())
    return e->param == name || (name == "logprobs" && e->param == "top_logprobs");
  const std::string text = ToLowerAscii(e ? e->message + " " + e->code : body);
  if (text.find(name) == std::string::npos) return false;
  return any_mention || text.find("unsupported") != std::string::npos ||
         text.find("not supported") != std::string::npos ||
         text.find("only the default") != std::string::npos;
}

}  // namespace

const char* TokenLimitFieldName(TokenLimitField field) {
  return field == TokenLimitField::kMaxCompletionTokens ? "max_completion_tokens" : "max_tokens";
}

bool IsLoopbackUrl(const std::string& url) {
  const size_t scheme_end = url.find("://");
  if (scheme_end == std::string::npos) return false;
  const std::string scheme = ToLowerAscii(url.substr(0, scheme_end));
  if (scheme != "http" && scheme != "https") return false;
  std::string authority = url.substr(scheme_end + 3);
  authority = authority.substr(0, authority.find_first_of("/?#"));
  // user:password@host: the host is what follows the last '@'.
  if (const size_t at = authority.rfind('@'); at != std::string::npos) {
    authority = authority.substr(at + 1);
  }
  std::string host;
  std::string port;
  if (!authority.empty() && authority.front() == '[') {
    const size_t close = authority.find(']');
    if (close == std::string::npos) return false;
    host = ToLowerAscii(authority.substr(1, close - 1));
    const std::string rest = authority.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return false;
    port = rest.empty() ? "" : rest.substr(1);
    if (host != "::1" && host != "0:0:0:0:0:0:0:1") return false;
  } else {
    const size_t colon = authority.find(':');
    host = ToLowerAscii(authority.substr(0, colon));
    port = colon == std::string::npos ? "" : authority.substr(colon + 1);
  }
  if (port.find_first_not_of("0123456789") != std::string::npos) return false;
  if (host == "localhost" || host == "::1" || host == "0:0:0:0:0:0:0:1") return true;
  // Four decimal numbers of at most 255, the first 127.
  int parts = 0;
  size_t i = 0;
  int first = -1;
  while (i <= host.size()) {
    const size_t dot = std::min(host.find('.', i), host.size());
    const std::string part = host.substr(i, dot - i);
    if (part.empty() || part.size() > 3 ||
        part.find_first_not_of("0123456789") != std::string::npos || std::stoi(part) > 255) {
      return false;
    }
    if (parts == 0) first = std::stoi(part);
    ++parts;
    i = dot + 1;
  }
  return parts == 4 && first == 127;
}

uint64_t RunSampleSeed(uint64_t run_seed, int sample) {
  return core::DeriveSeed(run_seed, "llm.sample_seed", static_cast<uint64_t>(sample)) &
         0x7fffffffULL;
}

OpenAiProvider::OpenAiProvider(OpenAiOptions options)
    : options_(std::move(options)), jitter_(options_.seed) {
  while (!options_.base_url.empty() && options_.base_url.back() == '/')
    options_.base_url.pop_back();
  token_field_ = options_.token_limit_field == TokenLimitField::kMaxCompletionTokens
                     ? TokenLimitField::kMaxCompletionTokens
                     : TokenLimitField::kMaxTokens;
  const std::string& var = options_.api_key_env;
  if (!var.empty()) {
    if (const char* key = std::getenv(var.c_str())) api_key_ = key;
  }
  if (!api_key_.empty()) return;
  if (options_.key_required && !var.empty()) {
    throw core::ConfigError("llm.api_key_env: the environment variable '" + var +
                            "' is not set or empty (export " + var +
                            "=<your key> first; for a local server that needs no key, leave "
                            "llm.api_key_env out or set it to \"\")");
  }
  if (!IsLoopbackUrl(options_.base_url)) {
    throw core::ConfigError(
        var.empty() ? "llm.api_key_env: empty, but llm.base_url " + options_.base_url +
                          " is not a loopback address and needs a key (name the environment "
                          "variable that holds it)"
                    : "llm.api_key_env: the environment variable '" + var +
                          "' is not set (needed for llm.base_url " + options_.base_url +
                          "; export " + var + "=<your key>)");
  }
  spdlog::info("LLM server {}: no API key sent ({})", options_.base_url,
               var.empty() ? "llm.api_key_env is empty" : var + " is not set");
}

std::string OpenAiProvider::Identity(const ChatRequest& request) const {
  return "openai:" + request.model;
}

std::optional<uint64_t> OpenAiProvider::SampleSeed(int sample) const {
  return RunSampleSeed(options_.run_seed, sample);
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

std::string OpenAiProvider::FatalStatusMessage(long status, const std::string& body,
                                               const std::string& model) const {
  // The key is cut out of the whole body before its first 300 bytes are kept.
  const std::string said = fmt::format("HTTP {}: {}", status, WithoutKey(body).substr(0, 300));
  const std::string& var = options_.api_key_env;
  const std::string key_state =
      var.empty() ? "llm.api_key_env is empty, so no key was sent"
      : api_key_.empty()
          ? "llm.api_key_env names '" + var + "', which is not set, so no key was sent"
          : "the key was read from '" + var + "' (llm.api_key_env)";
  if (status == 404) {
    return fmt::format(
        "{} (the first question: llm.base_url {} does not serve llm.model '{}', or is not the "
        "server's OpenAI-compatible base, which usually ends in /v1; {})",
        said, options_.base_url, model, key_state);
  }
  return fmt::format(
      "{} (the first question: llm.base_url {} refuses the API key, or llm.model '{}' for it; "
      "{}; check llm.api_key_env, llm.base_url and llm.model)",
      said, options_.base_url, model, key_state);
}

std::optional<ChatResponse> OpenAiProvider::Complete(const ChatRequest& request,
                                                     ProviderError* error) {
  const auto start = std::chrono::steady_clock::now();
  const std::string url = options_.base_url + "/chat/completions";
  error->fatal = false;
  for (int attempt = 0;; ++attempt) {
    const bool want_logprobs = request.logprobs && !logprobs_refused_;
    const char* token_field = TokenLimitFieldName(token_field_);
    json body = {{"model", request.model},
                 {token_field, request.max_tokens},
                 {"n", options_.send_n ? request.n : 1},
                 {"seed", request.seed}};
    if (!temperature_refused_) body["temperature"] = request.temperature;
    json messages = json::array();
    for (const ChatMessage& m : request.messages) {
      messages.push_back({{"role", m.role}, {"content", m.content}});
    }
    body["messages"] = messages;
    if (want_logprobs) body["logprobs"] = true;
    ++http_requests_;
    const HttpResult r = Post(url, body.dump(), api_key_, options_);
    if (r.status != 0) reached_ = true;
    std::optional<ServerError> server_error;
    if (r.status != 0) server_error = ErrorIn(r.body);
    if (r.status == 200 && !server_error) {
      std::string why;
      std::optional<ChatResponse> response = ParseChatResponse(r.body, &why);
      if (!response) {
        error->message = "malformed response: " + WithoutKey(why);
        error->retryable = false;
        return std::nullopt;
      }
      answered_ = true;
      response->latency_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      return response;
    }

    // A parameter the model refuses: ask again without it (or with the other token field).
    if ((r.status == 400 || r.status == 403) && want_logprobs &&
        Refuses(r.body, server_error, "logprobs", /*any_mention=*/true)) {
      // This model has no log-probabilities: ask again without, and remember.
      logprobs_refused_ = true;
      spdlog::info("LLM server refuses logprobs ({}); screening falls back to k-sample agreement",
                   r.status);
      --attempt;
      continue;
    }
    if (r.status == 400 && Refuses(r.body, server_error, token_field, false)) {
      if (options_.token_limit_field == TokenLimitField::kAuto && !token_field_switched_) {
        token_field_switched_ = true;
        token_field_ = token_field_ == TokenLimitField::kMaxTokens
                           ? TokenLimitField::kMaxCompletionTokens
                           : TokenLimitField::kMaxTokens;
        spdlog::info("LLM server refuses '{}'; sending the token limit as '{}' from now on",
                     token_field, TokenLimitFieldName(token_field_));
        --attempt;
        continue;
      }
    }
    if (r.status == 400 && !temperature_refused_ &&
        Refuses(r.body, server_error, "temperature", false)) {
      temperature_refused_ = true;
      spdlog::warn(
          "LLM model '{}' refuses llm.temperature {} ({}); asking at the server's default "
          "temperature from now on (cache keys keep llm.temperature)",
          request.model, request.temperature,
          WithoutKey(server_error ? server_error->Describe() : r.body).substr(0, 200));
      --attempt;
      continue;
    }

    // Nothing can be asked: no server at the URL, or one that refuses the key or the model.
    const bool refused = r.status == 0 && (r.curl_code == CURLE_COULDNT_CONNECT ||
                                           r.curl_code == CURLE_COULDNT_RESOLVE_HOST);
    if (refused && !reached_) {
      error->message = fmt::format(
          "cannot reach llm.base_url {} ({}): nothing answers there; start the server or "
          "correct llm.base_url",
          options_.base_url, WithoutKey(r.transport_error));
      error->retryable = false;
      error->fatal = true;
      return std::nullopt;
    }
    if ((r.status == 401 || r.status == 403 || r.status == 404) && !answered_) {
      error->message = FatalStatusMessage(r.status, r.body, request.model);
      error->retryable = false;
      error->fatal = true;
      return std::nullopt;
    }

    const bool quota = r.status == 429 && r.body.find("insufficient_quota") != std::string::npos;
    // An HTTP 200 that carries an error: retried when the server says it was its own fault.
    const bool error_in_200 = r.status == 200;
    const bool server_fault = error_in_200 && (server_error->type == "server_error" ||
                                               server_error->code == "server_error");
    const bool retryable = !r.too_large && !quota &&
                           (error_in_200 ? server_fault : r.status == 0 || Retryable(r.status));
    // The key is cut out of the whole body before its first 300 bytes are kept.
    std::string what;
    if (r.status == 0) {
      what = fmt::format("POST {}: {}", url, WithoutKey(r.transport_error));
    } else if (error_in_200) {
      what = "HTTP 200 with an error: " + WithoutKey(server_error->Describe()).substr(0, 300);
    } else {
      what = fmt::format("HTTP {}: {}", r.status, WithoutKey(r.body).substr(0, 300));
    }
    if (r.status == 400 && Refuses(r.body, server_error, token_field, false)) {
      what += fmt::format(" (llm.token_limit_field sends '{}'; auto tries both)", token_field);
    }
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
    if (const std::optional<ServerError> e = ErrorIn(body)) {
      *why = "the server answered with an error: " + e->Describe();
      return std::nullopt;
    }
    ChatResponse out;
    // Nullable or missing in some servers' answers: "" then.
    out.served_model = Text(doc, "model");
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
      // The spec makes content nullable: null with a "refusal" when the model refused.
      if (const auto content = message.find("content");
          content != message.end() && !content->is_null()) {
        choice.text = content->get<std::string>();
      }
      if (const auto refusal = message.find("refusal");
          refusal != message.end() && refusal->is_string()) {
        choice.refusal = refusal->get<std::string>();
      }
      choice.finish_reason = Text(c, "finish_reason");
      if (const auto lp = c.find("logprobs"); lp != c.end() && lp->is_object()) {
        if (const auto content = lp->find("content"); content != lp->end() && content->is_array()) {
          for (const json& t : *content) {
            const std::optional<double> logprob = LogprobOf(t);
            if (!logprob || !t.contains("token") || !t["token"].is_string()) {
              // One entry without its log-probability: the answer has none, rather than
              // counting that token as certain.
              choice.tokens.clear();
              choice.logprobs.clear();
              break;
            }
            choice.tokens.push_back(t["token"].get<std::string>());
            choice.logprobs.push_back(*logprob);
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
