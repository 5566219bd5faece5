// mira llm probe against loopback servers that behave like OpenAI's o-series, vLLM, llama.cpp's
// server and Ollama (support/quirk_servers.h): each row says what that server does, and the
// verdict is "cannot serve" exactly when a run could not go as configured.
#include "mira/llm/probe.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "support/http_server.h"
#include "support/openai_options.h"
#include "support/process.h"
#include "support/quirk_servers.h"

using mira::llm::ClientOptions;
using mira::llm::LogprobsMode;
using mira::llm::OpenAiOptions;
using mira::llm::ProbeReport;
using mira::llm::ProbeServer;
using mira::test::Quirks;
using mira::test::QuirkServer;

namespace {

// The probe cuts the retries to one whatever these say.
OpenAiOptions Options(const std::string& url) {
  OpenAiOptions o = mira::test::FastOpenAiOptions(url);
  o.run_seed = 7;
  return o;
}

ClientOptions Settings() {
  ClientOptions s;
  s.model = "m";
  s.temperature = 0.7;
  return s;
}

const mira::llm::ProbeRow& Row(const ProbeReport& r, const std::string& capability) {
  for (const auto& row : r.rows) {
    if (row.capability == capability) return row;
  }
  FAIL("no row " << capability);
  throw std::logic_error("unreachable");
}

std::string NeverAsked(const std::string&) { return "unexpected"; }

}  // namespace

TEST_CASE("llm probe on a vLLM-like server: log-probs, n and seed honoured, token screening",
          "[llm][probe]") {
  QuirkServer server(Quirks::kVllm, NeverAsked);
  const ProbeReport r = ProbeServer(Options(server.BaseUrl()), Settings());
  CHECK(r.Servable());
  CHECK_THAT(Row(r, "reachable").result, Catch::StartsWith("yes, answered \"yes\""));
  CHECK(Row(r, "model").result == "'m'");
  CHECK(Row(r, "token limit").result == "max_tokens");
  CHECK_THAT(Row(r, "log-probs").result, Catch::StartsWith("yes, one per token"));
  CHECK_THAT(Row(r, "n").result, Catch::StartsWith("n = 2 gives 2 choices"));
  CHECK_THAT(Row(r, "seed").result, Catch::StartsWith("honoured"));
  CHECK_THAT(Row(r, "screening").result, Catch::StartsWith("token probability"));
  CHECK(Row(r, "screening").warning.empty());
  const std::string text = mira::llm::FormatProbe(r, server.BaseUrl());
  CHECK_THAT(text, Catch::Contains("| seed | honoured") &&
                       Catch::EndsWith("This server can serve the config as set.\n"));
  // llm.logprobs off: not asked, agreement screening.
  ClientOptions off = Settings();
  off.logprobs = LogprobsMode::kOff;
  const ProbeReport no = ProbeServer(Options(server.BaseUrl()), off);
  CHECK(Row(no, "log-probs").result == "not asked (llm.logprobs off)");
  CHECK_THAT(Row(no, "screening").result, Catch::StartsWith("3-sample agreement"));
}

TEST_CASE(
    "llm probe on an OpenAI reasoning model: max_completion_tokens, default temperature, "
    "no log-probs, seed not honoured",
    "[llm][probe]") {
  QuirkServer server(Quirks::kOpenAiReasoning, NeverAsked);
  const ProbeReport r = ProbeServer(Options(server.BaseUrl()), Settings());
  CHECK(r.Servable());
  CHECK_THAT(Row(r, "token limit").result, Catch::StartsWith("max_completion_tokens"));
  CHECK_THAT(Row(r, "temperature").result, Catch::Contains("refused"));
  CHECK_FALSE(Row(r, "temperature").warning.empty());
  CHECK(Row(r, "log-probs").result == "refused by the model (HTTP 400/403)");
  CHECK_THAT(Row(r, "model").result, Catch::Contains("served 'm-2025-04-16'"));
  CHECK_THAT(Row(r, "seed").result, Catch::StartsWith("not honoured"));
  CHECK_THAT(Row(r, "screening").result, Catch::StartsWith("3-sample agreement"));
  // Samples differ, so agreement means something: no warning.
  CHECK(Row(r, "screening").warning.empty());
  // A token-limit field the config fixes and the model refuses: the probe fails.
  OpenAiOptions fixed = Options(server.BaseUrl());
  fixed.token_limit_field = mira::llm::TokenLimitField::kMaxTokens;
  const ProbeReport refused = ProbeServer(fixed, Settings());
  CHECK_FALSE(refused.Servable());
  CHECK_THAT(Row(refused, "reachable").result, Catch::Contains("llm.token_limit_field"));
  // llm.logprobs on with a model that has none: cannot be served as set.
  ClientOptions on = Settings();
  on.logprobs = LogprobsMode::kOn;
  const ProbeReport lp = ProbeServer(Options(server.BaseUrl()), on);
  CHECK_FALSE(lp.Servable());
  CHECK_FALSE(Row(lp, "log-probs").ok);
  CHECK_THAT(mira::llm::FormatProbe(lp, server.BaseUrl()),
             Catch::Contains("| log-probs | FAILS: ") && Catch::Contains("cannot serve"));
}

TEST_CASE("llm probe on an older llama.cpp server: n > 1 refused, everything else served",
          "[llm][probe]") {
  QuirkServer server(Quirks::kLlamaCpp, NeverAsked);
  const ProbeReport r = ProbeServer(Options(server.BaseUrl()), Settings());
  CHECK(r.Servable());
  CHECK_THAT(Row(r, "n").result, Catch::StartsWith("n = 2 refused") &&
                                     Catch::Contains("mira asks one completion per request"));
  CHECK_THAT(Row(r, "log-probs").result, Catch::StartsWith("yes"));
  CHECK_THAT(Row(r, "seed").result, Catch::StartsWith("honoured"));
  // mira's own requests never ask for n > 1.
  size_t with_n2 = 0;
  for (const std::string& b : server.Bodies()) with_n2 += nlohmann::json::parse(b)["n"] == 2;
  CHECK(with_n2 >= 1);  // the probe's own question only
}

TEST_CASE(
    "llm probe on an older Ollama: n ignored, no log-probs, agreement screening, and a warning at "
    "temperature 0",
    "[llm][probe]") {
  QuirkServer server(Quirks::kOllama, NeverAsked);
  const ProbeReport r = ProbeServer(Options(server.BaseUrl()), Settings());
  CHECK(r.Servable());
  CHECK_THAT(Row(r, "n").result, Catch::StartsWith("n = 2 gives 1 choice(s): ignored"));
  CHECK(Row(r, "log-probs").result == "none in the answer");
  CHECK_THAT(Row(r, "screening").result, Catch::StartsWith("3-sample agreement"));
  ClientOptions cold = Settings();
  cold.temperature = 0.0;
  const ProbeReport c = ProbeServer(Options(server.BaseUrl()), cold);
  CHECK(c.Servable());
  CHECK_THAT(Row(c, "screening").warning, Catch::Contains("identical samples"));
}

TEST_CASE("llm probe fails on a closed port and on a refused key, naming what to check",
          "[llm][probe]") {
  const mira::test::RefusingPort refusing;
  const ProbeReport closed = ProbeServer(Options(refusing.BaseUrl()), Settings());
  CHECK_FALSE(closed.Servable());
  REQUIRE(closed.rows.size() == 1);
  CHECK_THAT(closed.rows[0].result, Catch::Contains("cannot reach llm.base_url"));
  mira::test::HttpServer denied(
      {{401, {}, R"({"error": {"message": "Incorrect API key provided"}})"}});
  const ProbeReport key = ProbeServer(Options(denied.BaseUrl()), Settings());
  CHECK_FALSE(key.Servable());
  CHECK_THAT(key.rows[0].result, Catch::Contains("llm.api_key_env"));
}

TEST_CASE("mira llm probe prints the table and exits 1 when the server cannot serve the config",
          "[llm][probe][e2e]") {
  mira::test::TempDir dir;
  mira::test::WriteText(
      dir / "c.yaml",
      "extends: " + (mira::test::SourceDir() / "configs/doorkey.yaml").string() + "\n");
  const auto simulated = mira::test::RunMira({"llm", "probe", "c.yaml"}, dir.path());
  CHECK(simulated.exit_code == 0);
  CHECK_THAT(simulated.out, Catch::Contains("no server to probe"));
  QuirkServer server(Quirks::kOllama, NeverAsked);
  const std::vector<std::string> to_server = {"--set", "llm.provider=openai",
                                              "--set", "llm.model=m",
                                              "--set", "llm.base_url=" + server.BaseUrl()};
  std::vector<std::string> args = {"llm", "probe", "c.yaml"};
  args.insert(args.end(), to_server.begin(), to_server.end());
  const auto ok = mira::test::RunMira(args, dir.path());
  CHECK(ok.exit_code == 0);
  CHECK_THAT(ok.out, Catch::Contains("| log-probs | none in the answer |") &&
                         Catch::Contains("can serve the config as set"));
  args.insert(args.end(), {"--set", "llm.logprobs=on"});
  const auto fails = mira::test::RunMira(args, dir.path());
  CHECK(fails.exit_code == 1);
  CHECK_THAT(fails.out, Catch::Contains("FAILS"));
  // A key variable the user named but did not set: a config error naming the key.
  const auto key = mira::test::RunMira({"llm", "probe", "c.yaml", "--set", "llm.provider=openai",
                                        "--set", "llm.api_key_env=MIRA_TEST_UNSET_KEY"},
                                       dir.path());
  CHECK(key.exit_code == 2);
  CHECK_THAT(key.err, Catch::Contains("llm.api_key_env") && Catch::Contains("MIRA_TEST_UNSET_KEY"));
}
