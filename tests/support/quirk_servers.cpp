#include "support/quirk_servers.h"

#include <nlohmann/json.hpp>
#include <sstream>

namespace mira::test {
namespace {

using nlohmann::json;

HttpReply Error(int status, const std::string& message, const std::string& param) {
  json e = {{"message", message}, {"type", "invalid_request_error"}};
  if (!param.empty()) e["param"] = param, e["code"] = "unsupported_parameter";
  return {status, {"Content-Type: application/json"}, json{{"error", e}}.dump()};
}

// Eight digits from a number, as a model's "random digits" would be.
std::string Digits(uint64_t v) {
  std::string out;
  v = v * 0x9E3779B97F4A7C15ull + 12345;
  for (int i = 0; i < 8; ++i) {
    v ^= v >> 29;
    v *= 0xBF58476D1CE4E5B9ull;
    out += static_cast<char>('0' + (v >> 60) % 10);
  }
  return out;
}

json Choice(int index, const std::string& content, bool logprobs) {
  json c = {{"index", index},
            {"message", {{"role", "assistant"}, {"content", content}}},
            {"finish_reason", "stop"}};
  if (logprobs) {
    json tokens = json::array();
    std::istringstream words(content);
    for (std::string w; words >> w;) {
      tokens.push_back({{"token", w},
                        {"logprob", -0.02},
                        {"bytes", json::array()},
                        {"top_logprobs", json::array({{{"token", w}, {"logprob", -0.02}}})}});
    }
    c["logprobs"] = {{"content", tokens}};
  } else {
    c["logprobs"] = nullptr;
  }
  return c;
}

}  // namespace

const char* QuirksName(Quirks q) {
  switch (q) {
    case Quirks::kOpenAiReasoning: return "openai-o-series";
    case Quirks::kVllm: return "vllm";
    case Quirks::kLlamaCpp: return "llama.cpp";
    case Quirks::kOllama: return "ollama";
  }
  return "?";
}

QuirkServer::QuirkServer(Quirks quirks, Answer answer)
    : quirks_(quirks),
      answer_(std::move(answer)),
      server_(std::make_unique<HttpServer>(
          [this](size_t, const std::string& request) { return Reply(request); })) {}

std::vector<std::string> QuirkServer::Bodies() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bodies_;
}

int QuirkServer::Answered() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return answered_;
}

HttpReply QuirkServer::Reply(const std::string& request) {
  const std::string text = RequestBody(request);
  json body;
  try {
    body = json::parse(text);
  } catch (const json::exception&) {
    return Error(400, "We could not parse the JSON body of your request.", "");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  bodies_.push_back(text);
  const std::string model = body.value("model", "");
  const int n = body.value("n", 1);
  const bool wants_logprobs = body.value("logprobs", false);
  bool seed_honoured = true;
  bool logprobs = wants_logprobs;
  int choices = n;
  std::string served = model;
  switch (quirks_) {
    case Quirks::kOpenAiReasoning:
      if (body.contains("max_tokens")) {
        return Error(400,
                     "Unsupported parameter: 'max_tokens' is not supported with this model. Use "
                     "'max_completion_tokens' instead.",
                     "max_tokens");
      }
      if (wants_logprobs) {
        return Error(400, "logprobs are not supported with reasoning models.", "logprobs");
      }
      if (body.contains("temperature") && body["temperature"].get<double>() != 1.0) {
        return Error(400,
                     "Unsupported value: 'temperature' does not support " +
                         body["temperature"].dump() +
                         " with this model. Only the default (1) value is supported.",
                     "temperature");
      }
      seed_honoured = false;
      served = model + "-2025-04-16";
      break;
    case Quirks::kVllm: break;
    case Quirks::kLlamaCpp:
      if (n > 1) {
        return {500,
                {"Content-Type: application/json"},
                json{{"error",
                      {{"code", 500},
                       {"message", "Only one completion choice is allowed"},
                       {"type", "server_error"}}}}
                    .dump()};
      }
      break;
    case Quirks::kOllama:
      choices = 1;
      logprobs = false;
      break;
  }
  std::string prompt;
  if (body.contains("messages") && !body["messages"].empty()) {
    prompt = body["messages"][0].value("content", "");
  }
  const uint64_t seed = body.value("seed", uint64_t{0});
  json out = json::array();
  for (int i = 0; i < choices; ++i) {
    std::string content;
    if (prompt.find("one word") != std::string::npos) {
      content = "yes";
    } else if (prompt.find("random digits") != std::string::npos) {
      content =
          Digits(seed_honoured ? seed * 31 + static_cast<uint64_t>(i) : 1000003u + unseeded_++);
    } else {
      content = answer_(prompt);
    }
    out.push_back(Choice(i, content, logprobs));
  }
  ++answered_;
  return {200,
          {"Content-Type: application/json"},
          json{{"id", "chatcmpl-1"},
               {"object", "chat.completion"},
               {"model", served},
               {"choices", out},
               {"usage", {{"prompt_tokens", 20}, {"completion_tokens", 4 * choices}}}}
              .dump()};
}

}  // namespace mira::test
