// The OpenAI-compatible provider against a real HTTP server on 127.0.0.1: answers with and
// without log-probs, retries (429 with Retry-After, 500, a hang past the timeout, a dropped
// connection), the logprobs fallback, errors that must not be retried, and the API key kept out
// of every file.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "mira/core/error.h"
#include "mira/llm/cache.h"
#include "mira/llm/client.h"
#include "mira/llm/openai.h"
#include "support/http_server.h"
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
  OpenAiOptions o;
  o.base_url = server.BaseUrl();
  o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
  o.backoff_base_s = 0.01;
  o.backoff_max_s = 0.02;
  o.total_timeout_s = 2.0;
  o.connect_timeout_s = 1.0;
  o.max_retries = 3;
  return o;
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
    mira::llm::Client client(std::make_unique<OpenAiProvider>(o),
                             mira::llm::ResponseCache(dir / "cache", mira::llm::CacheMode::kReadWrite),
                             mira::llm::ClientOptions{});
    client.SetCallLog(dir / "calls.jsonl");
    const auto answer = client.Ask("question", "hash", true, [](const std::string& t, std::string*) {
      return std::optional<std::string>(t);
    });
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
  const std::string echo = "Incorrect API key provided: " + key + "; " + std::string(260, '.') +
                           key + " " + key;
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
  CHECK(error.message == "HTTP 401: no [api key] here, [api key]");
  ::unsetenv("MIRA_TEST_API_KEY");
}

TEST_CASE("openai provider needs a key only for servers that are not loopback", "[llm][openai]") {
  CHECK(mira::llm::IsLoopbackUrl("http://127.0.0.1:8080/v1"));
  CHECK(mira::llm::IsLoopbackUrl("http://localhost/v1"));
  CHECK(mira::llm::IsLoopbackUrl("http://[::1]:11434/v1"));
  CHECK_FALSE(mira::llm::IsLoopbackUrl("https://api.example.com/v1"));
  OpenAiOptions o;
  o.base_url = "https://api.example.com/v1";
  o.api_key_env = "MIRA_TEST_NO_SUCH_KEY";
  CHECK_THROWS_AS(OpenAiProvider(o), mira::core::ConfigError);
  o.base_url = "http://127.0.0.1:1/v1";
  CHECK_NOTHROW(OpenAiProvider(o));
}
