// The OpenAI-compatible provider against a real HTTP server on 127.0.0.1: answers with and
// without log-probs, retries (429 with Retry-After, 500, a hang past the timeout, a dropped
// connection, a server_error in an HTTP 200), the fallbacks for refused parameters (logprobs,
// max_tokens, temperature), errors that must not be retried, fatal ones at the first question
// (a refused connection, 401/403/404), refusals and cut answers screened out, the seed sent,
// and the API key kept out of every file.
#include "mira/llm/openai.h"

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "mira/core/error.h"
#include "mira/llm/cache.h"
#include "mira/llm/client.h"
#include "support/http_server.h"
#include "support/openai_options.h"
#include "support/process.h"

using mira::llm::ChatRequest;
using mira::llm::OpenAiOptions;
using mira::llm::OpenAiProvider;
using mira::llm::ProviderError;
using mira::test::ChatBody;
using mira::test::HttpReply;
using mira::test::HttpServer;

namespace {

OpenAiOptions FastOptions(const HttpServer& server) {
  return mira::test::FastOpenAiOptions(server.BaseUrl());
}

ChatRequest Ask(const std::string& text, bool logprobs = true) {
  ChatRequest r;
  r.model = "test-model";
  r.messages.push_back({"user", text});
  r.logprobs = logprobs;
  return r;
}

std::string BodyOf(const std::string& request) {
  const size_t at = request.find("\r\n\r\n");
  return at == std::string::npos ? "" : request.substr(at + 4);
}

nlohmann::json JsonBodyOf(const std::string& request) {
  return nlohmann::json::parse(BodyOf(request));
}

// ChatBody(content, with_logprobs) with `finish_reason` instead of "stop".
std::string WithFinish(const std::string& content, bool with_logprobs, const char* finish_reason) {
  nlohmann::json body = nlohmann::json::parse(ChatBody(content, with_logprobs));
  body["choices"][0]["finish_reason"] = finish_reason;
  return body.dump();
}

// Any answer is its own canonical form.
std::optional<std::string> AnyAnswer(const std::string& text, std::string*) { return text; }

// A client of the openai provider `o` (cache in `cache_dir` unless empty).
std::unique_ptr<mira::llm::Client> ClientOf(const OpenAiOptions& o,
                                            const std::filesystem::path& cache_dir = {},
                                            mira::llm::ClientOptions c = {}) {
  c.model = "test-model";
  std::optional<mira::llm::ResponseCache> cache;
  if (!cache_dir.empty()) cache.emplace(cache_dir, mira::llm::CacheMode::kReadWrite);
  return std::make_unique<mira::llm::Client>(std::make_unique<OpenAiProvider>(o), std::move(cache),
                                             c);
}

// What spdlog's default logger writes while this object lives.
class LogCapture {
 public:
  LogCapture() : previous_(spdlog::default_logger()) {
    auto logger = std::make_shared<spdlog::logger>(
        "capture", std::make_shared<spdlog::sinks::ostream_sink_mt>(out_));
    logger->set_level(spdlog::level::info);
    spdlog::set_default_logger(logger);
  }
  ~LogCapture() { spdlog::set_default_logger(previous_); }
  LogCapture(const LogCapture&) = delete;
  LogCapture& operator=(const LogCapture&) = delete;
  std::string Text() const { return out_.str(); }

 private:
  std::ostringstream out_;
  std::shared_ptr<spdlog::logger> previous_;
};

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("openai provider parses an answer with token log-probs", "[llm][openai]") {
  HttpServer server({{200, {}, ChatBody("hello there world", true, -0.1)}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  REQUIRE(r->choices.size() == 1);
  CHECK(r->choices[0].text == "hello there world");
  CHECK(r->choices[0].tokens.size() == 3);
  CHECK(r->choices[0].logprobs[1] == Approx(-0.1));
  CHECK(r->served_model == "served-model");
  CHECK(r->prompt_tokens == 11);
  const auto requests = server.Requests();
  REQUIRE(requests.size() == 1);
  CHECK(requests[0].rfind("POST /v1/chat/completions", 0) == 0);
  const auto body = nlohmann::json::parse(BodyOf(requests[0]));
  CHECK(body["model"] == "test-model");
  CHECK(body["n"] == 1);
  CHECK(body["logprobs"] == true);
  CHECK(body["messages"][0]["content"] == "hi");
}

TEST_CASE("openai provider accepts answers without log-probs", "[llm][openai]") {
  HttpServer server({{200, {}, ChatBody("plain", false)}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  CHECK(r->choices[0].text == "plain");
  CHECK(r->choices[0].logprobs.empty());
}

TEST_CASE("openai provider retries a 429 after its Retry-After and a 500", "[llm][openai]") {
  HttpServer server({{429, {"Retry-After: 0"}, R"({"error":{"type":"rate_limit"}})"},
                     {500, {}, "oops"},
                     {200, {}, ChatBody("ok", true)}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  CHECK(r->choices[0].text == "ok");
  CHECK(p.HttpRequests() == 3);
}

TEST_CASE("openai provider retries a hang past its timeout and a dropped connection",
          "[llm][openai]") {
  HttpReply hang{200, {}, ChatBody("late", true), 1500};
  HttpReply drop;
  drop.drop = true;
  HttpServer server({hang, drop, {200, {}, ChatBody("ok", true)}});
  OpenAiOptions o = FastOptions(server);
  o.total_timeout_s = 0.4;
  OpenAiProvider p(o);
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  CHECK(r->choices[0].text == "ok");
  CHECK(p.HttpRequests() == 3);
}

TEST_CASE("openai provider gives up after its retries and reports the last failure",
          "[llm][openai]") {
  HttpServer server({{503, {}, "busy"}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  CHECK_FALSE(p.Complete(Ask("hi"), &e));
  CHECK(p.HttpRequests() == 4);  // 1 + 3 retries
  CHECK(e.retryable);
  CHECK(e.message.find("503") != std::string::npos);
}

TEST_CASE("openai provider does not retry an exhausted quota or a malformed body",
          "[llm][openai]") {
  SECTION("quota") {
    HttpServer server({{429, {}, R"({"error":{"code":"insufficient_quota"}})"}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK_FALSE(e.retryable);
  }
  SECTION("malformed") {
    HttpServer server({{200, {}, "this is not json"}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK(e.message.find("malformed") != std::string::npos);
  }
  SECTION("oversized") {
    HttpServer server({{200, {}, ChatBody(std::string(50000, 'x'), false)}});
    OpenAiOptions o = FastOptions(server);
    o.max_response_bytes = 1000;
    OpenAiProvider p(o);
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK(e.message.find("larger") != std::string::npos);
  }
  SECTION("Retry-After beyond the cap") {
    HttpServer server({{429, {"Retry-After: 3600"}, "{}"}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK(e.message.find("cap") != std::string::npos);
  }
}

TEST_CASE("a response body whose token counts no integer can hold is malformed", "[llm][openai]") {
  // Reading 1e300 as an int64_t was undefined behaviour.
  std::string why;
  const auto ok = mira::llm::ParseChatResponse(
      R"({"choices": [{"message": {"content": "hi"}}], "usage": {"prompt_tokens": 12}})", &why);
  REQUIRE(ok);
  CHECK(ok->prompt_tokens == 12);
  for (const char* usage : {R"({"prompt_tokens": 1e300})", R"({"completion_tokens": -1e300})",
                            R"({"prompt_tokens": "12"})"}) {
    INFO(usage);
    why.clear();
    std::string body = R"({"choices": [{"message": {"content": "hi"}}], "usage": )";
    body += usage;
    body += "}";
    CHECK_FALSE(mira::llm::ParseChatResponse(body, &why));
    CHECK_THAT(why, Catch::Contains("tokens"));
  }
}

TEST_CASE("openai provider falls back when the model refuses logprobs", "[llm][openai]") {
  HttpServer server({{400, {}, R"({"error":{"message":"logprobs is not supported"}})"},
                     {200, {}, ChatBody("fine", false)},
                     {200, {}, ChatBody("again", false)}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  CHECK(p.LogprobsRefused());
  const auto second = p.Complete(Ask("hi"), &e);
  REQUIRE(second);
  const auto requests = server.Requests();
  REQUIRE(requests.size() == 3);
  CHECK(nlohmann::json::parse(BodyOf(requests[0])).contains("logprobs"));
  CHECK_FALSE(nlohmann::json::parse(BodyOf(requests[1])).contains("logprobs"));
  CHECK_FALSE(nlohmann::json::parse(BodyOf(requests[2])).contains("logprobs"));
}

TEST_CASE("openai provider sends the key from its variable and never writes it", "[llm][openai]") {
  const std::string key = "sk-test-8f3a9c1d-never-in-a-file";
  ::setenv("MIRA_TEST_API_KEY", key.c_str(), 1);
  HttpServer server({{200, {}, ChatBody(R"({"type": "plan", "actions": ["left"]})", true)}});
  OpenAiOptions o = FastOptions(server);
  o.api_key_env = "MIRA_TEST_API_KEY";
  mira::test::TempDir dir;
  {
    mira::llm::Client client(
        std::make_unique<OpenAiProvider>(o),
        mira::llm::ResponseCache(dir / "cache", mira::llm::CacheMode::kReadWrite),
        mira::llm::ClientOptions{});
    client.SetCallLog(dir / "calls.jsonl");
    const auto answer = client.Ask(
        "question", "hash", true,
        [](const std::string& t, std::string*) { return std::optional<std::string>(t); });
    CHECK(answer.accepted);
  }
  const auto requests = server.Requests();
  REQUIRE(requests.size() == 1);
  CHECK(requests[0].find("Authorization: Bearer " + key) != std::string::npos);
  int files = 0;
  for (const auto& f : std::filesystem::recursive_directory_iterator(dir.path())) {
    if (!f.is_regular_file()) continue;
    ++files;
    std::ifstream in(f.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(text.find(key) == std::string::npos);
  }
  CHECK(files >= 2);  // the cache entry and the call log
  ::unsetenv("MIRA_TEST_API_KEY");
}

TEST_CASE("openai provider cuts the key out of error bodies that repeat it", "[llm][openai]") {
  // The key sits past the 300 bytes an error message keeps, and across that cut.
  const std::string key = "sk-test-3c7e51aa-echoed-back";
  ::setenv("MIRA_TEST_API_KEY", key.c_str(), 1);
  const std::string echo =
      "Incorrect API key provided: " + key + "; " + std::string(260, '.') + key + " " + key;
  HttpServer server({{401, {}, echo}});
  OpenAiOptions o = FastOptions(server);
  o.api_key_env = "MIRA_TEST_API_KEY";
  OpenAiProvider provider(o);
  mira::llm::ChatRequest request;
  request.messages.push_back({"user", "question"});
  mira::llm::ProviderError error;
  CHECK_FALSE(provider.Complete(request, &error));
  CHECK_THAT(error.message, Catch::Contains("HTTP 401: Incorrect API key provided: [api key]"));
  CHECK(error.message.find(key.substr(0, 10)) == std::string::npos);
  ::unsetenv("MIRA_TEST_API_KEY");
}

TEST_CASE("openai provider cuts out a key that its own mark contains", "[llm][openai]") {
  // "[api key]" holds "api": the search must go on after each mark, not into it.
  ::setenv("MIRA_TEST_API_KEY", "api", 1);
  HttpServer server({{401, {}, "no api here, api"}});
  OpenAiOptions o = FastOptions(server);
  o.api_key_env = "MIRA_TEST_API_KEY";
  OpenAiProvider provider(o);
  mira::llm::ChatRequest request;
  request.messages.push_back({"user", "question"});
  mira::llm::ProviderError error;
  CHECK_FALSE(provider.Complete(request, &error));
  // (The guidance that follows names llm.api_key_env, whose text holds "api" too.)
  CHECK_THAT(error.message, Catch::StartsWith("HTTP 401: no [api key] here, [api key] ("));
  CHECK(error.message.find("no api") == std::string::npos);
  ::unsetenv("MIRA_TEST_API_KEY");
}

TEST_CASE("openai provider needs a key only for servers that are not loopback", "[llm][openai]") {
  CHECK(mira::llm::IsLoopbackUrl("http://127.0.0.1:8080/v1"));
  CHECK(mira::llm::IsLoopbackUrl("http://localhost/v1"));
  CHECK(mira::llm::IsLoopbackUrl("http://[::1]:11434/v1"));
  CHECK_FALSE(mira::llm::IsLoopbackUrl("https://api.example.com/v1"));
  ::unsetenv("MIRA_TEST_NO_SUCH_KEY");
  OpenAiOptions o;
  o.base_url = "https://api.example.com/v1";
  o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
  CHECK_THROWS_AS(OpenAiProvider(o), mira::core::ConfigError);
  o.base_url = "http://127.0.0.1:1/v1";
  CHECK_NOTHROW(OpenAiProvider(o));
}

TEST_CASE("IsLoopbackUrl parses the host and is not fooled by names that start like one",
          "[llm][openai]") {
  for (const char* url :
       {"http://127.0.0.1:8080/v1", "http://127.1.2.3/v1", "https://localhost:8443/v1",
        "http://LOCALHOST:11434/v1", "http://[::1]:11434/v1", "http://[::1]/v1",
        "http://user:secret@127.0.0.1:8000/v1", "HTTP://127.0.0.1", "http://localhost?x=1",
        "http://127.0.0.1#frag"}) {
    INFO(url);
    CHECK(mira::llm::IsLoopbackUrl(url));
  }
  for (const char* url : {"http://127.0.0.1.example.com/v1", "http://127.evil.example/v1",
                          "http://127.0.0.1@evil.example/v1", "http://localhost.example.com/v1",
                          "http://localhost@api.example.com/v1", "http://[::1].example.com/v1",
                          "http://[::1]x/v1", "http://128.0.0.1/v1", "http://127.0.0.256/v1",
                          "http://127.0.0/v1", "http://127.0.0.1.5/v1", "http://127.0.0.1:80x/v1",
                          "ftp://127.0.0.1/v1", "127.0.0.1:8000", "http://", ""}) {
    INFO(url);
    CHECK_FALSE(mira::llm::IsLoopbackUrl(url));
  }
  // A name that only starts like a loopback address needs a key like any other server.
  OpenAiOptions o;
  o.base_url = "http://127.0.0.1.example.com/v1";
  o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
  ::unsetenv("MIRA_TEST_NO_SUCH_KEY");
  CHECK_THROWS_AS(OpenAiProvider(o), mira::core::ConfigError);
}

TEST_CASE("an API key variable the user named but did not set is an error for a loopback URL too",
          "[llm][openai]") {
  ::unsetenv("MIRA_TEST_NAMED_KEY");
  OpenAiOptions o;
  o.base_url = "http://127.0.0.1:8000/v1";
  o.api_key_env = "MIRA_TEST_NAMED_KEY";
  o.key_required = true;
  CHECK_THROWS_AS(OpenAiProvider(o), mira::core::ConfigError);
  CHECK_THROWS_WITH(OpenAiProvider(o),
                    Catch::Contains("llm.api_key_env") && Catch::Contains("MIRA_TEST_NAMED_KEY"));
  ::setenv("MIRA_TEST_NAMED_KEY", "", 1);  // empty is unset
  CHECK_THROWS_AS(OpenAiProvider(o), mira::core::ConfigError);
  ::setenv("MIRA_TEST_NAMED_KEY", "sk-local", 1);
  CHECK_NOTHROW(OpenAiProvider(o));
  ::unsetenv("MIRA_TEST_NAMED_KEY");
  // Named as empty: no key wanted.
  o.api_key_env = "";
  CHECK_NOTHROW(OpenAiProvider(o));
  // The default variable, not named by the user: a loopback server needs none.
  o.api_key_env = "MIRA_TEST_NAMED_KEY";
  o.key_required = false;
  CHECK_NOTHROW(OpenAiProvider(o));
}

TEST_CASE("a refusal with null content is screened out as a refusal with its text and is no error",
          "[llm][openai]") {
  const nlohmann::json refusal = {
      {"id", "x"},
      {"model", "served-model"},
      {"choices",
       {{{"index", 0},
         {"message",
          {{"role", "assistant"}, {"content", nullptr}, {"refusal", "I can't help with that."}}},
         {"logprobs", nullptr},
         {"finish_reason", "stop"}}}},
      {"usage", {{"prompt_tokens", 5}, {"completion_tokens", 6}}}};
  HttpServer server({{200, {}, refusal.dump()}});
  mira::test::TempDir dir;
  auto client = ClientOf(FastOptions(server), dir / "cache");
  client->SetCallLog(dir / "calls.jsonl");
  const auto answer = client->Ask("question", "hash", false, AnyAnswer);
  CHECK_FALSE(answer.accepted);
  CHECK_THAT(answer.reason,
             Catch::Contains("refused") && Catch::Contains("I can't help with that."));
  CHECK(client->Counters().errors == 0);
  CHECK(client->Counters().screened_out == 1);
  CHECK(client->Counters().completions == 1);
  CHECK(server.Requests().size() == 1);  // a refusal ends the question: no more samples
  const auto line =
      nlohmann::json::parse(mira::test::Lines(mira::test::ReadText(dir / "calls.jsonl")).back());
  CHECK(line["result"] == "screened_out");
  CHECK_THAT(line["reason"].get<std::string>(), Catch::Contains("I can't help with that."));
  // Read back from the cache, it is the same refusal.
  auto again = ClientOf(FastOptions(server), dir / "cache");
  const auto cached = again->Ask("question", "hash", false, AnyAnswer);
  CHECK(again->Counters().cache_hits == 1);
  CHECK(server.Requests().size() == 1);
  CHECK_FALSE(cached.accepted);
  CHECK_THAT(cached.reason, Catch::Contains("I can't help with that."));
}

TEST_CASE("a null finish_reason model or logprobs does not make an answer malformed",
          "[llm][openai]") {
  const nlohmann::json body = {
      {"id", "x"},
      {"model", nullptr},
      {"system_fingerprint", nullptr},
      {"choices",
       {{{"index", 0},
         {"message", {{"role", "assistant"}, {"content", "fine"}, {"refusal", nullptr}}},
         {"logprobs", nullptr},
         {"finish_reason", nullptr}}}}};
  HttpServer server({{200, {}, body.dump()}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  INFO(e.message);
  REQUIRE(r);
  CHECK(r->choices[0].text == "fine");
  CHECK(r->choices[0].finish_reason.empty());
  CHECK(r->choices[0].refusal.empty());
  CHECK(r->served_model.empty());
}

TEST_CASE(
    "an answer cut at the token limit or withheld by a content filter is screened out also "
    "when read back from the cache",
    "[llm][openai]") {
  const std::string answer = R"({"type": "plan", "actions": ["left"]})";
  for (const auto& [finish, why] : std::vector<std::pair<const char*, const char*>>{
           {"length", "truncated"}, {"content_filter", "content filter"}}) {
    INFO(finish);
    // Confident log-probabilities: without the finish reason the answer would pass.
    HttpServer server({{200, {}, WithFinish(answer, true, finish)}});
    mira::test::TempDir dir;
    auto client = ClientOf(FastOptions(server), dir / "cache");
    const auto first = client->Ask("question", "hash", false, AnyAnswer);
    CHECK_FALSE(first.accepted);
    CHECK_THAT(first.reason, Catch::Contains(why) && Catch::Contains(finish));
    CHECK(client->Counters().errors == 0);
    CHECK(client->Counters().screened_out == 1);
    // Another run on the cache: no request, and still not a good answer.
    auto again = ClientOf(FastOptions(server), dir / "cache");
    const auto cached = again->Ask("question", "hash", false, AnyAnswer);
    CHECK(again->Counters().cache_hits == 1);
    CHECK(server.Requests().size() == 1);
    CHECK_FALSE(cached.accepted);
    CHECK_THAT(cached.reason, Catch::Contains(why));
  }
  // The same answer finished with "stop" passes (the test's answer is good otherwise).
  HttpServer good({{200, {}, WithFinish(answer, true, "stop")}});
  CHECK(ClientOf(FastOptions(good))->Ask("question", "hash", false, AnyAnswer).accepted);
}

TEST_CASE("a model that refuses max_tokens is sent max_completion_tokens from then on",
          "[llm][openai]") {
  // OpenAI's answer to max_tokens for its o-series models.
  const std::string refused =
      R"({"error": {"message": "Unsupported parameter: 'max_tokens' is not supported with this )"
      R"(model. Use 'max_completion_tokens' instead.", "type": "invalid_request_error", )"
      R"("param": "max_tokens", "code": "unsupported_parameter"}})";
  SECTION("auto: max_tokens first, then max_completion_tokens, remembered") {
    HttpServer server([&](size_t, const std::string& request) {
      return JsonBodyOf(request).contains("max_tokens") ? HttpReply{400, {}, refused}
                                                        : HttpReply{200, {}, ChatBody("ok", true)};
    });
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    ChatRequest request = Ask("hi");
    request.max_tokens = 321;
    REQUIRE(p.Complete(request, &e));
    REQUIRE(p.Complete(request, &e));
    const auto requests = server.Requests();
    REQUIRE(requests.size() == 3);
    CHECK(JsonBodyOf(requests[0])["max_tokens"] == 321);
    CHECK_FALSE(JsonBodyOf(requests[0]).contains("max_completion_tokens"));
    for (size_t i : {1, 2}) {
      CHECK(JsonBodyOf(requests[i])["max_completion_tokens"] == 321);
      CHECK_FALSE(JsonBodyOf(requests[i]).contains("max_tokens"));
    }
    CHECK(p.TokenField() == mira::llm::TokenLimitField::kMaxCompletionTokens);
  }
  SECTION("max_completion_tokens named: sent from the first request") {
    HttpServer server({{200, {}, ChatBody("ok", true)}});
    OpenAiOptions o = FastOptions(server);
    o.token_limit_field = mira::llm::TokenLimitField::kMaxCompletionTokens;
    OpenAiProvider p(o);
    ProviderError e;
    REQUIRE(p.Complete(Ask("hi"), &e));
    const auto body = JsonBodyOf(server.Requests().at(0));
    CHECK(body.contains("max_completion_tokens"));
    CHECK_FALSE(body.contains("max_tokens"));
  }
  SECTION("max_tokens named: no fallback, and the error says which key to change") {
    HttpServer server({{400, {}, refused}});
    OpenAiOptions o = FastOptions(server);
    o.token_limit_field = mira::llm::TokenLimitField::kMaxTokens;
    OpenAiProvider p(o);
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK_THAT(e.message, Catch::Contains("llm.token_limit_field"));
  }
  SECTION("another 400 that names max_tokens is no refusal of the field") {
    HttpServer server(
        {{400, {}, R"({"error": {"message": "max_tokens must be at least 1, got 0."}})"}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK(p.TokenField() == mira::llm::TokenLimitField::kMaxTokens);
  }
}

TEST_CASE("a model that refuses the temperature is asked at the server's default with a warning",
          "[llm][openai]") {
  const std::string refused =
      R"({"error": {"message": "Unsupported value: 'temperature' does not support 0.7 with this )"
      R"(model. Only the default (1) value is supported.", "type": "invalid_request_error", )"
      R"("param": "temperature", "code": "unsupported_value"}})";
  HttpServer server([&](size_t, const std::string& request) {
    return JsonBodyOf(request).contains("temperature") ? HttpReply{400, {}, refused}
                                                       : HttpReply{200, {}, ChatBody("ok", true)};
  });
  LogCapture log;
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  REQUIRE(p.Complete(Ask("hi"), &e));
  REQUIRE(p.Complete(Ask("again"), &e));
  CHECK(p.TemperatureRefused());
  const auto requests = server.Requests();
  REQUIRE(requests.size() == 3);
  CHECK(JsonBodyOf(requests[0]).contains("temperature"));
  CHECK_FALSE(JsonBodyOf(requests[1]).contains("temperature"));
  CHECK_FALSE(JsonBodyOf(requests[2]).contains("temperature"));
  CHECK(Count(log.Text(), "refuses llm.temperature") == 1);
  CHECK_THAT(log.Text(), Catch::Contains("warn"));
}

TEST_CASE("an error in an HTTP 200 answer shows the server's message and a server_error is retried",
          "[llm][openai]") {
  const std::string server_error =
      R"({"error": {"message": "The server had an error while processing your request.", )"
      R"("type": "server_error", "param": null, "code": null}})";
  SECTION("a server_error, then the answer") {
    HttpServer server({{200, {}, server_error}, {200, {}, ChatBody("ok", true)}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    const auto r = p.Complete(Ask("hi"), &e);
    REQUIRE(r);
    CHECK(r->choices[0].text == "ok");
    CHECK(p.HttpRequests() == 2);
  }
  SECTION("server_error every time: retried, then reported with its message") {
    HttpServer server({{200, {}, server_error}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 4);  // 1 + 3 retries
    CHECK(e.retryable);
    CHECK_THAT(e.message, Catch::Contains("The server had an error while processing") &&
                              Catch::Contains("server_error"));
    CHECK_THAT(e.message, !Catch::Contains("no choices"));
  }
  SECTION("another error type: not retried, its message and type shown") {
    HttpServer server(
        {{200,
          {},
          R"({"error": {"message": "context too long", "type": "invalid_request_error"}})"}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    CHECK_FALSE(p.Complete(Ask("hi"), &e));
    CHECK(p.HttpRequests() == 1);
    CHECK_FALSE(e.retryable);
    CHECK_THAT(e.message,
               Catch::Contains("context too long") && Catch::Contains("invalid_request_error"));
  }
}

TEST_CASE("a token entry without its logprob leaves the answer without log-probabilities",
          "[llm][openai]") {
  // The answer token "left" has no logprob: counted as certain, the answer would pass tau on
  // one sample; as missing, screening asks k samples for agreement instead.
  nlohmann::json body = nlohmann::json::parse(ChatBody("go left", true, -0.05));
  body["choices"][0]["logprobs"]["content"][1].erase("logprob");
  HttpServer server({{200, {}, body.dump()}});
  OpenAiProvider p(FastOptions(server));
  ProviderError e;
  const auto r = p.Complete(Ask("hi"), &e);
  REQUIRE(r);
  CHECK(r->choices[0].text == "go left");
  CHECK(r->choices[0].logprobs.empty());
  CHECK(r->choices[0].tokens.empty());
  // A null logprob is missing too.
  body["choices"][0]["logprobs"]["content"][1]["logprob"] = nullptr;
  HttpServer null_server({{200, {}, body.dump()}});
  OpenAiProvider q(FastOptions(null_server));
  const auto n = q.Complete(Ask("hi"), &e);
  REQUIRE(n);
  CHECK(n->choices[0].logprobs.empty());
  // Through the client: k = 3 samples, agreement.
  auto client = ClientOf(FastOptions(server));
  const auto answer = client->Ask("question", "hash", false, AnyAnswer);
  CHECK(answer.accepted);
  CHECK(client->Counters().completions == 3);
  CHECK(answer.confidence == Approx(1.0));  // the agreement of 3 of 3
}

TEST_CASE(
    "HTTP 401 403 or 404 at the first question stops the run naming llm.base_url llm.model "
    "and llm.api_key_env",
    "[llm][openai]") {
  SECTION("at the first question") {
    for (const int status : {401, 403, 404}) {
      INFO("HTTP " << status);
      HttpServer server({{status, {}, R"({"error": {"message": "no entry", "type": "auth"}})"}});
      auto client = ClientOf(FastOptions(server));
      try {
        client->Ask("question", "hash", false, AnyAnswer);
        FAIL_CHECK("no error");
      } catch (const mira::core::ConfigError& e) {
        const std::string what = e.what();
        CHECK_THAT(what, Catch::Contains("llm.base_url") && Catch::Contains(server.BaseUrl()) &&
                             Catch::Contains("llm.model") && Catch::Contains("test-model") &&
                             Catch::Contains("llm.api_key_env") &&
                             Catch::Contains("MIRA_TEST_NO_SUCH_KEY") &&
                             Catch::Contains(std::to_string(status)) &&
                             Catch::Contains("no entry"));
      }
      CHECK(server.Requests().size() == 1);  // not retried
    }
  }
  SECTION("after a first answer, a 401 is one failed question") {
    HttpServer server({{200, {}, ChatBody("ok", true)}, {401, {}, "{}"}});
    auto client = ClientOf(FastOptions(server));
    CHECK(client->Ask("one", "hash", false, AnyAnswer).accepted);
    mira::llm::Screened second;
    REQUIRE_NOTHROW(second = client->Ask("two", "hash", false, AnyAnswer));
    CHECK_FALSE(second.accepted);
    CHECK_THAT(second.reason, Catch::Contains("HTTP 401"));
    CHECK(client->Counters().errors == 1);
  }
  SECTION("a 403 about logprobs is the logprobs fallback, not a refused key") {
    HttpServer server({{403, {}, R"({"error": {"message": "logprobs are not allowed"}})"},
                       {200, {}, ChatBody("ok", false)}});
    OpenAiProvider p(FastOptions(server));
    ProviderError e;
    REQUIRE(p.Complete(Ask("hi"), &e));
    CHECK(p.LogprobsRefused());
  }
}

TEST_CASE(
    "a refused connection at the first question is fatal and names the URL while later ones "
    "are retried",
    "[llm][openai]") {
  SECTION("nothing listens there") {
    const mira::test::RefusingPort refusing;
    OpenAiOptions o;
    o.base_url = refusing.BaseUrl();
    o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
    o.backoff_base_s = 0.01;
    o.backoff_max_s = 0.02;
    o.max_retries = 3;
    auto provider = std::make_unique<OpenAiProvider>(o);
    const OpenAiProvider* seen = provider.get();
    mira::llm::ClientOptions c;
    c.model = "test-model";
    mira::llm::Client client(std::move(provider), std::nullopt, c);
    CHECK_THROWS_AS(client.Ask("question", "hash", false, AnyAnswer), mira::core::ConfigError);
    CHECK_THROWS_WITH(client.Ask("question", "hash", false, AnyAnswer),
                      Catch::Contains(o.base_url) && Catch::Contains("llm.base_url"));
    CHECK(seen->HttpRequests() == 2);  // one per question: no retries
  }
  SECTION("a server that answered before and then went away is retried") {
    auto server =
        std::make_unique<HttpServer>(std::vector<HttpReply>{{200, {}, ChatBody("ok", true)}});
    OpenAiProvider p(FastOptions(*server));
    ProviderError e;
    REQUIRE(p.Complete(Ask("hi"), &e));
    const int port = server->Port();
    server.reset();
    const mira::test::RefusingPort refusing(port);  // its port refuses now, and stays its
    CHECK_FALSE(p.Complete(Ask("again"), &e));
    CHECK_FALSE(e.fatal);
    CHECK(e.retryable);
    CHECK(p.HttpRequests() == 1 + 4);  // 1 + 3 retries
    CHECK_THAT(e.message, Catch::Contains("/v1/chat/completions"));
  }
}

TEST_CASE("the seed sent derives from the run's seed and runs of other seeds ask their own samples",
          "[llm][openai]") {
  HttpServer server({{200, {}, ChatBody("same answer", false)}});
  mira::test::TempDir dir;
  mira::llm::ClientOptions c;
  c.logprobs = mira::llm::LogprobsMode::kOff;  // k = 3 samples a question
  const auto seeds_sent = [&](size_t from) {
    std::vector<uint64_t> out;
    const auto requests = server.Requests();
    for (size_t i = from; i < requests.size(); ++i) {
      out.push_back(JsonBodyOf(requests[i])["seed"].get<uint64_t>());
    }
    return out;
  };
  const auto run = [&](uint64_t run_seed) {
    OpenAiOptions o = FastOptions(server);
    o.run_seed = run_seed;
    auto client = ClientOf(o, dir / "cache", c);
    CHECK(client->Ask("question", "hash", false, AnyAnswer).accepted);
    return client->Counters().cache_hits;
  };
  CHECK(run(1) == 0);
  const std::vector<uint64_t> first = seeds_sent(0);
  REQUIRE(first.size() == 3);
  CHECK(std::set<uint64_t>(first.begin(), first.end()).size() == 3);
  // Another run seed: its own three samples, none from the cache, with other seeds.
  CHECK(run(2) == 0);
  const std::vector<uint64_t> second = seeds_sent(3);
  REQUIRE(second.size() == 3);
  for (uint64_t s : second) CHECK(std::find(first.begin(), first.end(), s) == first.end());
  for (uint64_t s : first) CHECK(s < (uint64_t{1} << 31));
  // The first run seed again: all three from the cache.
  CHECK(run(1) == 3);
  CHECK(server.Requests().size() == 6);
  // The same seeds for the same run seed, in another process too.
  for (int k = 0; k < 3; ++k) CHECK(first[k] == mira::llm::RunSampleSeed(1, k));
}

TEST_CASE("agreement screening at temperature 0 warns once that identical samples agree",
          "[llm][openai]") {
  HttpServer server({{200, {}, ChatBody("same answer", false)}});
  for (const double temperature : {0.0, 0.7}) {
    INFO("temperature " << temperature);
    LogCapture log;
    mira::llm::ClientOptions c;
    c.temperature = temperature;
    auto client = ClientOf(FastOptions(server), {}, c);
    client->Ask("one", "hash", false, AnyAnswer);
    client->Ask("two", "hash", false, AnyAnswer);
    client->AskSamples("three", "hash", false, 3, AnyAnswer);
    CHECK(Count(log.Text(), "temperature 0") == (temperature == 0.0 ? 1 : 0));
  }
  // With log-probabilities there is no agreement, and no warning.
  HttpServer confident({{200, {}, ChatBody("same answer", true)}});
  LogCapture log;
  mira::llm::ClientOptions c;
  c.temperature = 0.0;
  ClientOf(FastOptions(confident), {}, c)->Ask("one", "hash", false, AnyAnswer);
  CHECK(Count(log.Text(), "temperature 0") == 0);
}
